"""What the buffer pass draws of each eye (pure rectangles), its variants, and per-eye overlays in the
combined modes read back."""

from __future__ import annotations

import numpy as np
import pytest

from presenter.gpu.eye_slots import EMPTY, eye_slot, intersection, union
from presenter.gpu.overlays import FixationSpot, OverlayState
from presenter.gpu.programs import Programs
from presenter.gpu.screen_regions import eye_regions
from presenter.gpu.settings import CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import StereoPlan
from presenter.output.offscreen import OffscreenOutput


def test_rectangles_union_and_intersection() -> None:
    assert union(EMPTY, (2, 3, 4, 5)) == (2, 3, 4, 5)
    assert union((0, 0, 2, 2), (5, 5, 1, 1)) == (0, 0, 6, 6)
    assert union(EMPTY, EMPTY) == EMPTY
    assert intersection((0, 0, 10, 10), (5, 5, 10, 10)) == (5, 5, 5, 5)
    assert intersection((0, 0, 2, 2), (3, 3, 1, 1)) == EMPTY


def test_side_by_side_slots_letterbox_into_their_halves() -> None:
    settings = CompositorSettings(mode="side-by-side", size_px=(400, 200), right=EyeTransform(mirror_h=True))
    left, right = (eye_slot(settings, r, StereoPlan.of("s", 3), lambda _: 2.0) for r in eye_regions(settings))
    assert (left.region, right.region) == ((0, 0, 200, 200), (200, 0, 200, 200))
    assert (left.image, right.image) == ((0, 50, 200, 100), (200, 50, 200, 100))  # 2:1 in a square: letterboxed
    assert (left.content, right.mirror, right.layer) == (left.image, (True, False), StereoPlan.of("s", 3).right)


def test_a_blank_plan_has_no_image_and_a_spot_beyond_the_image_widens_the_content() -> None:
    settings = CompositorSettings(mode="mono-left", size_px=(400, 200))
    (region,) = eye_regions(settings)
    blank = eye_slot(settings, region, StereoPlan(), lambda _: pytest.fail("no stimulus to ask about"))
    assert (blank.image, blank.layer, blank.content) == (EMPTY, None, EMPTY)
    spot = OverlayState(fixation=FixationSpot(x=-0.9, y=0.0, radius=0.1), fixation_dimmed=True)
    slot = eye_slot(settings, region, StereoPlan.of("s", 0, spot), lambda _: 1.0)
    assert slot.image == (100, 0, 200, 200) and slot.fixation == (0, 80, 40, 40)
    assert slot.content == (0, 0, 300, 200) and slot.fixation_level == 0.3


@pytest.mark.gl
def test_the_calibration_hook_compiles_with_the_other_eye_sampled(gl_ctx: object) -> None:
    programs = Programs(gl_ctx)
    try:
        # OTHER_EYE samples the other eye's picture for `calibrated`, which today keeps the eye's own
        program = programs.pass_variant(("SPLIT", "OTHER_EYE", "SLOT0_YUV", "SLOT1_YUV", "TAG"))
        assert "slot0_plane2" in program and "slot0_tag" in program
    finally:
        programs.release()


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["row-interleaved", "column-interleaved", "checkerboard"])
def test_each_eyes_fixation_spot_is_on_that_eyes_pixels_only(gl_ctx: object, mode: str) -> None:
    # the left eye's view moved 60 px right: its spot is drawn there, the right eye's at the centre
    settings = CompositorSettings(mode=mode, size_px=(240, 120), left=EyeTransform(offset_px=(60.0, 0.0)))
    spot = OverlayState(fixation=FixationSpot(radius=0.2, luminance=1.0))
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.render(StereoPlan(overlays=spot))
        screen = output.read("screen")[..., 0]
    rows, cols = np.indices(screen.shape)
    left = {"row-interleaved": rows % 2 == 0, "column-interleaved": cols % 2 == 0}.get(mode, (rows + cols) % 2 == 0)
    near_left_spot, near_right_spot = np.hypot(rows - 60, cols - 180) < 20, np.hypot(rows - 60, cols - 120) < 20
    assert np.all(screen[near_left_spot & left] == 255) and np.all(screen[near_left_spot & ~left] == 0)
    assert np.all(screen[near_right_spot & ~left] == 255) and np.all(screen[near_right_spot & left] == 0)
