"""Reading what each displayed eye shows from a presented image, per output mode."""

from __future__ import annotations

import numpy as np
import pytest

from presenter.gpu.colour import ANAGLYPH_MODES, anaglyph_matrices
from presenter.gpu.screen_regions import eye_regions
from presenter.gpu.settings import CompositorSettings
from presenter.service.readback import TagSample, eye_image, read_tags
from protocol.testpattern import make_frame


def _frame(eye: str, index: int, width: int = 320, height: int = 240) -> np.ndarray:
    return make_frame(eye=eye, index=index, width=width, height=height)  # type: ignore[arg-type]


def test_row_interleaved_eyes_are_their_rows() -> None:
    settings = CompositorSettings(mode="row-interleaved", size_px=(320, 240), left_row_parity="odd")
    screen = np.empty((240, 320, 3), np.uint8)
    screen[1::2] = _frame("left", 3)[1::2]
    screen[0::2] = _frame("right", 3)[0::2]
    left, right = eye_regions(settings)
    assert np.array_equal(eye_image(settings, left, screen), screen[1::2])
    readings = read_tags(TagSample(vsync=1, trial_id=1, frame=3, images={"screen": screen}, settings=settings))
    assert [(r.display_eye, r.tag_eye, r.tag_index, r.ok) for r in readings] == [
        ("left", "left", 3, True), ("right", "right", 3, True)]  # fmt: skip


@pytest.mark.parametrize("kind", ANAGLYPH_MODES)
def test_anaglyph_eyes_are_read_from_their_filters_channels(kind: str) -> None:
    settings = CompositorSettings(mode="anaglyph", size_px=(320, 240), anaglyph=kind)  # type: ignore[arg-type]
    to_left, to_right = anaglyph_matrices(settings.anaglyph)  # out = L @ left + R @ right, as the shader
    left, right = (_frame(eye, 6).astype(np.float32) / 255.0 for eye in ("left", "right"))
    mixed = np.clip(left @ to_left.T + right @ to_right.T, 0.0, 1.0)
    screen = np.round(mixed * 255.0).astype(np.uint8)
    readings = read_tags(TagSample(vsync=1, trial_id=1, frame=6, images={"screen": screen}, settings=settings))
    assert [(r.display_eye, r.tag_eye, r.tag_index, r.ok) for r in readings] == [
        ("left", "left", 6, True), ("right", "right", 6, True)]  # fmt: skip
    swapped = CompositorSettings(mode="anaglyph", size_px=(320, 240), anaglyph=kind, swap_eyes=True)  # type: ignore[arg-type]
    wrong = read_tags(TagSample(vsync=1, trial_id=1, frame=6, images={"screen": screen}, settings=swapped))
    assert [(r.tag_eye, r.expected_eye, r.ok) for r in wrong] == [("left", "right", False), ("right", "left", False)]


def test_swap_eyes_expects_the_other_eye_and_a_wrong_frame_or_no_tag_is_not_ok() -> None:
    settings = CompositorSettings(mode="quad-buffer", size_px=(320, 240), swap_eyes=True)
    images = {"left": _frame("right", 8), "right": np.zeros((240, 320, 3), np.uint8)}
    left, right = read_tags(TagSample(vsync=4, trial_id="x", frame=8, images=images, settings=settings))
    assert (left.surface, left.expected_eye, left.tag_eye, left.ok, left.error) == ("left", "right", "right", True, "")
    assert right.expected_eye == "left" and right.tag_eye is None and not right.ok
    assert "no test-pattern tag" in right.error
    wrong = read_tags(TagSample(vsync=4, trial_id="x", frame=9, images=images, settings=settings))[0]
    assert wrong.tag_index == 8 and not wrong.ok
