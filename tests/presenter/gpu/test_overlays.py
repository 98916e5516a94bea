"""Overlays: fixation spot (position, size, luminance, dimming), photodiode patch, eye/frame tag."""

from __future__ import annotations

import numpy as np
import pytest

from presenter.errors import PresenterError
from presenter.gpu.overlays import FixationSpot, OverlayState, PhotodiodePatch
from presenter.gpu.settings import CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import StereoPlan
from presenter.output.offscreen import OffscreenOutput
from protocol.testpattern import Tag, decode_tag
from tests.presenter.gpu.eyes import tagged_source


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"radius": 0.0}, "fixation radius 0.0: expected 0 < radius <= 0.5"),
        ({"luminance": 1.5}, r"fixation luminance 1.5: expected a grey level in \[0, 1\]"),
        ({"x": float("nan")}, "expected finite numbers"),
    ],
)
def test_fixation_spot_refuses_bad_values(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(PresenterError, match=message):
        FixationSpot(**kwargs)


def _grey(image: np.ndarray, y: int, x: int) -> int:
    pixel = image[y, x]
    assert pixel[0] == pixel[1] == pixel[2], pixel
    return int(pixel[0])


@pytest.mark.gl
def test_fixation_spot_position_size_luminance_and_dimming(gl_ctx: object) -> None:
    settings = CompositorSettings(mode="side-by-side", size_px=(400, 200), right=EyeTransform(mirror_h=True))
    spot = FixationSpot(x=0.5, y=0.5, radius=0.1, luminance=0.8, dim_luminance=0.2)
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.render(StereoPlan(overlays=OverlayState(fixation=spot)))  # shown before any stimulus
        screen = output.read("screen")
        # left view (0..199): x = 0.5 -> 150, y = +0.5 (up) -> 50; radius 0.1 x 200 = 20 px
        assert _grey(screen, 50, 150) == 204 and _grey(screen, 50, 150 + 17) == 204
        assert _grey(screen, 50, 150 + 23) == 0 and _grey(screen, 50 + 23, 150) == 0
        # the right view is mirrored left-right: its spot is drawn at 200 + 50, to appear at 200 + 150
        assert _grey(screen, 50, 250) == 204 and _grey(screen, 50, 350) == 0
        output.render(StereoPlan(overlays=OverlayState(fixation=spot, fixation_dimmed=True)))
        assert _grey(output.read("screen"), 50, 150) == 51
        output.render(StereoPlan())
        assert np.all(output.read("screen") == 0)


@pytest.mark.gl
def test_fixation_spot_sits_over_the_stimulus(gl_ctx: object) -> None:
    with OffscreenOutput(CompositorSettings(mode="mono-left", size_px=(160, 120)), ctx=gl_ctx) as output:
        output.preload(tagged_source(1, stimulus_id="t"))
        output.render(StereoPlan.of("t", 0, OverlayState(fixation=FixationSpot(radius=0.05, luminance=0.0))))
        assert _grey(output.read("screen"), 60, 80) == 0


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["quad-buffer", "side-by-side", "anaglyph"])
def test_photodiode_patch_in_every_buffer(gl_ctx: object, mode: str) -> None:
    settings = CompositorSettings(
        mode=mode,
        size_px=(320, 240),
        background_rgb=(0.5, 0.5, 0.5),
        photodiode=PhotodiodePatch(corner="top-right", size_px=16),
    )
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(tagged_source(3, stimulus_id="t"))
        for k in range(3):
            output.render(StereoPlan.of("t", k, OverlayState(photodiode_white=k % 2 == 0)))
            for image in output.read_all().values():
                level = 255 if k % 2 == 0 else 0
                assert np.all(image[:16, 320 - 16 :] == level), (mode, k)
                # exactly 16 x 16: the pixels just below and just left of it are not the patch
                assert not np.all(image[16, 320 - 8] == level) and not np.all(image[8, 320 - 17] == level)


@pytest.mark.gl
def test_tag_overlay_names_the_displayed_eye_and_frame(gl_ctx: object) -> None:
    settings = CompositorSettings(mode="quad-buffer", size_px=(320, 240), swap_eyes=True, tag_overlay=True)
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(tagged_source(4, stimulus_id="t"))
        output.render(StereoPlan.of("t", 3))
        images = output.read_all()
    for eye in ("left", "right"):
        box = images[eye][:96, :128]  # the overlay: 0.4 of the image height, 4:3, at its top-left
        assert decode_tag(box) == Tag(eye=eye, index=3, mirrored_h=False, mirrored_v=False)
