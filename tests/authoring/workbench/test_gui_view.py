"""Playback and the stereo view in the window (under Xvfb): playing reports the frames it showed and
skipped (a scripted session steps one frame a window frame: none skipped), and the anaglyph view
puts the left eye in red and the right in green and blue over both eye views."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.authoring.workbench.scripted import cli_project, launch, layout

pytestmark = pytest.mark.window

POSE = {"root": {"position": [0.0, 0.3, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "dofs": {}}  # out of view


@pytest.fixture(scope="module")
def viewed(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("view")
    cli_project(folder, take, [], POSE)
    steps = [  # in the features mode (no marks): nothing is drawn over the take
        {"frames": 2}, {"key": "f2"}, {"click": "Play"}, {"frames": 12}, {"screenshot": "played.png"},
        {"click": "stereo"}, {"click": "stereo anaglyph"}, {"frames": 2}, {"screenshot": "anaglyph.png"},
        {"click": "stereo"}, {"click": "stereo eyes"}, {"frames": 2}, {"screenshot": "eyes.png"},
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, [], "grasp.project.json")
    return folder


def test_playing_reports_the_frames_shown_and_skipped(viewed: Path) -> None:
    played = layout(viewed, "played")
    assert played["frame"] == 5 and played["status"] == "played frames 0..5 at 25 fps: 6 shown, 0 skipped"


def _view(viewed: Path, shot: str, eye: str) -> np.ndarray:
    """The same part of each eye view (in from its panel's corner, over the image)."""
    x0, y0 = (round(c) for c in layout(viewed, shot)["panels"][eye][:2])
    return cv2.imread(str(viewed / "shots" / f"{shot}.png"))[y0 + 100 : y0 + 320, x0 + 20 : x0 + 320].astype(int)


def test_the_anaglyph_view_colours_the_eyes_apart(viewed: Path) -> None:
    def coloured(shot: str, eye: str) -> float:
        bgr = _view(viewed, shot, eye)
        return float((bgr[..., 2] - bgr[..., 1] > 60).mean())  # red far above green

    for eye in ("left", "right"):
        assert coloured("eyes", eye) == 0.0  # the grey take: red and green together everywhere
        assert coloured("anaglyph", eye) > 1e-3  # the eyes' dots apart: red where only the left eye has one
    # each view shows the pair's anaglyph: in the left view the left eye's red as it showed it before, in the
    # right view the right eye's green and blue
    red = np.abs(_view(viewed, "anaglyph", "left")[..., 2] - _view(viewed, "eyes", "left")[..., 2]).mean()
    cyan = np.abs(_view(viewed, "anaglyph", "right")[..., :2] - _view(viewed, "eyes", "right")[..., :2]).mean()
    assert red < 0.5 and cyan < 0.5
