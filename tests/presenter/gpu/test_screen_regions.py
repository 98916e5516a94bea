"""Regions, letterboxing and eye transforms of every output mode, without GL."""

from __future__ import annotations

import re

import pytest

from presenter.errors import RigError
from presenter.gpu.overlays import FixationSpot, PhotodiodePatch
from presenter.gpu.screen_regions import (
    Rect,
    eye_regions,
    fixation_rect,
    image_rect,
    mirror_rect,
    photodiode_rect,
    tag_rect,
)
from presenter.gpu.settings import OUTPUT_MODES, CompositorSettings, EyeTransform


def regions(mode: str, size: tuple[int, int] = (321, 241), **kwargs: object) -> list[tuple[str, str, tuple]]:
    settings = CompositorSettings(mode=mode, size_px=size, **kwargs)
    return [(r.display_eye, r.surface, r.rect.pixels()) for r in eye_regions(settings)]


def test_regions_of_every_mode() -> None:
    full = (0, 0, 321, 241)
    assert regions("quad-buffer") == [("left", "left", full), ("right", "right", full)]
    assert regions("dual-projector") == [("left", "left", full), ("right", "right", full)]
    halves = [("left", "screen", (0, 0, 160, 241)), ("right", "screen", (160, 0, 161, 241))]
    assert regions("dual-projector", dual_projector="spanning") == halves
    assert regions("side-by-side") == halves
    assert regions("top-bottom") == [("left", "screen", (0, 0, 321, 120)), ("right", "screen", (0, 120, 321, 121))]
    assert regions("row-interleaved") == [("left", "screen", full), ("right", "screen", full)]
    assert regions("anaglyph") == [("left", "screen", full), ("right", "screen", full)]
    assert regions("mono-left") == [("left", "screen", full)]
    assert regions("mono-right") == [("right", "screen", full)]


@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_surface_names_match_regions(mode: str) -> None:
    settings = CompositorSettings(mode=mode, size_px=(64, 48))
    assert {r.surface for r in eye_regions(settings)} == set(settings.surface_names)


@pytest.mark.parametrize(
    ("region", "expected"),
    [
        ((1024, 768), (0, 0, 1024, 768)),  # 768x288 fields at 4:3 fill a 4:3 screen
        ((1280, 720), (160, 0, 960, 720)),  # pillarbox on 16:9
        ((800, 800), (0, 100, 800, 600)),  # letterbox on a square
    ],
)
def test_letterbox_keeps_the_display_aspect(region: tuple[int, int], expected: tuple[int, int, int, int]) -> None:
    rect = image_rect(Rect(x=0, y=0, width=region[0], height=region[1]), 4 / 3, EyeTransform())
    assert rect.pixels() == expected


def test_scale_about_the_region_centre_and_offset_up_is_negative_y() -> None:
    region = Rect(x=100, y=0, width=400, height=300)
    rect = image_rect(region, 4 / 3, EyeTransform(scale=0.5, offset_px=(10.0, 20.0)))
    # fitted (100, 0, 400, 300) -> half size about (300, 150) -> +10 right, +20 up
    assert rect.pixels() == (210, 55, 200, 150)


def test_mirror_flips_within_the_region() -> None:
    region = Rect(x=100, y=0, width=400, height=300)
    shifted = Rect(x=150, y=10, width=100, height=50)  # 50 px right of the region's left edge
    both = mirror_rect(shifted, region, EyeTransform(mirror_h=True, mirror_v=True))
    assert both.pixels() == (350, 240, 100, 50)
    assert mirror_rect(shifted, region, EyeTransform()).pixels() == shifted.pixels()


def test_fixation_in_normalised_view_coordinates() -> None:
    region = Rect(x=0, y=0, width=400, height=300)
    centre = fixation_rect(region, FixationSpot(radius=0.1), EyeTransform())
    assert centre.pixels() == (170, 120, 60, 60)
    corner = fixation_rect(region, FixationSpot(x=1.0, y=1.0, radius=0.1), EyeTransform())
    assert corner.centre == (400.0, 0.0)  # x = 1 is the right edge, y = 1 the top


@pytest.mark.parametrize(
    ("corner", "expected"),
    [("top-left", (0, 0)), ("top-right", (290, 0)), ("bottom-left", (0, 190)), ("bottom-right", (290, 190))],
)
def test_photodiode_corners(corner: str, expected: tuple[int, int]) -> None:
    rect = photodiode_rect((300, 200), PhotodiodePatch(corner=corner, size_px=10))
    assert rect.pixels() == (*expected, 10, 10)


def test_tag_box_sits_top_left_and_is_at_least_the_pattern_minimum() -> None:
    assert tag_rect(Rect(x=10, y=20, width=160, height=120)).pixels() == (10, 20, 64, 48)
    assert tag_rect(Rect(x=0, y=0, width=400, height=300)).pixels() == (0, 0, 160, 120)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mode": "quadbuffer"}, "output mode 'quadbuffer': expected one of quad-buffer, dual-projector"),
        ({"left_row_parity": "first"}, "left-eye row parity 'first': expected one of even, odd"),
        ({"anaglyph": "blue-yellow"}, "anaglyph 'blue-yellow': expected one of dubois, red-cyan, green-magenta"),
        ({"size_px": (1, 100)}, "buffer size 1x100: expected at least 2x2"),
        ({"background_rgb": (0.0, 2.0, 0.0)}, "background (0.0, 2.0, 0.0): expected three numbers in [0, 1]"),
    ],
)
def test_settings_refuse_bad_values(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(RigError, match=re.escape(message)):
        CompositorSettings(**kwargs)


def test_eye_transform_and_patch_refuse_bad_values() -> None:
    with pytest.raises(RigError, match="eye scale 0.0: expected a positive number"):
        EyeTransform(scale=0.0)
    with pytest.raises(RigError, match="photodiode corner 'middle': expected one of top-left"):
        PhotodiodePatch(corner="middle")
