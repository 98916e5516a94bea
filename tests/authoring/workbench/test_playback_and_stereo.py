"""Playback by the clock and its report of skipped frames; the anaglyph of a stereo pair (no window)."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.workbench.playback import Playback
from authoring.workbench.stereo import anaglyph, compose


def test_playback_shows_the_frame_due_and_reports_the_frames_it_passed_over() -> None:
    playback = Playback(started_s=100.0, first=3, fps=25.0)
    playback.show(3)
    assert [playback.due(100.0 + t) for t in (0.0, 0.039, 0.04, 0.2)] == [3, 3, 4, 8]
    for frame in (4, 5, 8, 9):  # a slow draw: 6 and 7 were due and never shown
        playback.show(frame)
    assert playback.skipped == [6, 7]
    assert playback.report() == "played frames 3..9 at 25 fps: 5 shown, 2 skipped (6, 7)"
    steady = Playback(started_s=0.0, first=0, fps=50.0)
    for frame in range(10):
        steady.show(frame)
    assert steady.report().endswith("10 shown, 0 skipped")


def test_the_anaglyph_takes_red_from_the_left_eye_and_green_blue_from_the_right() -> None:
    rng = np.random.default_rng(1)
    left, right = (rng.integers(0, 256, size=(6, 8, 3), dtype=np.uint8) for _ in range(2))
    both = anaglyph(left, right)
    np.testing.assert_array_equal(both[..., 0], left[..., 0])
    np.testing.assert_array_equal(both[..., 1:], right[..., 1:])
    assert compose("eyes", (left, right)) == (left, right)
    shown = compose("anaglyph", (left, right))
    assert shown[0] is shown[1]
    with pytest.raises(ValueError, match="one size"):
        anaglyph(left, right[:3])
