"""What calibrate-display shows, read back from the rig's buffers: patches fill one eye at their codes,
the dot grid lands texel for texel, and the rig's transforms, overlays and calibration keys are off."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from presenter.calibration.dot_grid import DotGrid
from presenter.calibration.readings import Patch
from presenter.calibration.screen import CalibrationScreen, measurement_rig
from presenter.errors import CalibrationError
from tests.presenter.output.conftest import needs_display, run_python

ROOT = Path(__file__).resolve().parents[3]

RIG = """schema_version = 1
[output]
mode = "{mode}"
[display]
kind = "offscreen"
size_px = [{width}, {height}]
[eyes.left]
mirror_h = true
offset_px = [12.0, 3.0]
crosstalk = 0.03
[eyes.left.colour]
gamma = 2.4
[eyes.right]
scale = 0.8
corners_px = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
[overlays]
tag = true
[overlays.photodiode]
enabled = true
corner = "br"
[overlays.fixation]
visible = true
"""


def _rig(tmp_path: Path, mode: str, size: tuple[int, int]) -> Path:
    path = tmp_path / "lab.toml"
    path.write_text(RIG.format(mode=mode, width=size[0], height=size[1]))
    return path


def _in_child(check: str, *args: str) -> None:
    """Run one of this module's checks in a child interpreter, on a context of its own (as
    calibrate-display has), so that no other test's GL state reaches it and it leaves none behind."""
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
            f"from tests.presenter.calibration.test_screen import {check}; {check}(*sys.argv[1:])")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=600,
                          check=False, cwd=ROOT)  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]


def check_patch(folder: str, mode: str) -> None:
    rig = measurement_rig(_rig(Path(folder), mode, (320, 240)))
    with CalibrationScreen(rig) as screen:
        for patch in (Patch(eye="left", channel="red", level=128 / 255, filter="left"),
                      Patch(eye="right", channel="white", level=64 / 255, filter="left")):  # fmt: skip
            screen.show_patch(patch)
            images = screen.read_back()
            assert images is not None
            if mode == "dual-projector":
                shown, dark = images[patch.eye], images["right" if patch.eye == "left" else "left"]
            else:  # one buffer, the left eye's half first
                halves = {"left": images["screen"][:, :160], "right": images["screen"][:, 160:]}
                shown, dark = halves[patch.eye], halves["right" if patch.eye == "left" else "left"]
            expected = np.array([round(v * 255) for v in patch.rgb], np.uint8)
            assert np.all(shown == expected), np.unique(shown.reshape(-1, 3), axis=0)  # no photodiode, tag, spot
            assert not dark.any()


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["dual-projector", "side-by-side"])
def test_a_patch_fills_its_eye_at_its_code_and_the_other_eye_is_black(tmp_path: Path, mode: str) -> None:
    _in_child("check_patch", str(tmp_path), mode)


@pytest.mark.gl
def test_the_dot_grid_lands_texel_for_texel_whatever_the_rig_mirrors(tmp_path: Path) -> None:
    _in_child("check_grid", str(tmp_path))


def check_grid(folder: str) -> None:
    rig = measurement_rig(_rig(Path(folder), "dual-projector", (320, 240)))
    with CalibrationScreen(rig) as screen:
        grid = DotGrid(size_px=screen.region_size("left"), cols=7, rows=5)
        screen.show_grid("left", grid)
        images = screen.read_back()
    assert images is not None
    assert np.abs(images["left"].astype(int) - grid.image()[..., None]).max() <= 1
    assert not images["right"].any()


def test_a_frame_sequential_rig_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CalibrationError, match=r"mode = 'frame-sequential': calibrate-display shows both buffers"):
        measurement_rig(_rig(tmp_path, "frame-sequential", (320, 240)))


@pytest.mark.window
def test_two_projector_windows_show_the_patch_and_the_grid(tmp_path: Path) -> None:
    """In a child process (a GLX window beside the suite's EGL context would end this one)."""
    needs_display()
    path = tmp_path / "windows.toml"
    path.write_text(RIG.format(mode="dual-projector", width=320, height=180).replace('"offscreen"', '"window"'))
    done = run_python("-m", "tests.presenter.calibration.window_probe", str(path))
    assert done.returncode == 0, done.stderr
    shown = json.loads(done.stdout)
    assert shown["patch"] == {"left": [[0, 0, 0]], "right": [[0, 100, 0]]}
    assert shown["grid_error"] <= 1 and shown["grid_other_eye_max"] == 0
