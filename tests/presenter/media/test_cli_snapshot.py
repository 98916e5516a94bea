"""`presenter snapshot`, run as a child process (it opens its own EGL context), read back from its PNGs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from presenter.gpu.settings import CompositorSettings
from presenter.rig import load_rig
from protocol.testpattern import Tag, decode_tag
from tests.presenter.gpu.calibration_reference import expected_buffers, shown, write_rig
from tests.presenter.media.conftest import Written


def snapshot(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "presenter", "snapshot", *args],
        capture_output=True, text=True, check=False, timeout=120, env={**os.environ, **(env or {})},
    )  # fmt: skip


def png(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert image is not None, path
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def test_quad_buffer_writes_left_and_right(written: Written, tmp_path: Path) -> None:
    done = snapshot(str(written.manifest("separate")), "--rig", "quad-buffer", "--size", "320x240",
                    "--frame", "3", "--out", str(tmp_path))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [str(tmp_path / "left.png"), str(tmp_path / "right.png")]
    for eye in ("left", "right"):
        image = png(tmp_path / f"{eye}.png")
        assert image.shape == (240, 320, 3)
        assert decode_tag(image) == Tag(eye=eye, index=3, mirrored_h=False, mirrored_v=False)


def test_several_frames_in_one_snapshot_each_in_its_folder(written: Written, tmp_path: Path) -> None:
    done = snapshot(str(written.manifest("separate")), "--rig", "quad-buffer", "--size", "320x240",
                    "--frame", "4,1,3", "--out", str(tmp_path))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [
        str(tmp_path / f"frame-0000{k}" / f"{eye}.png") for k in (1, 3, 4) for eye in ("left", "right")
    ]
    for k in (1, 3, 4):
        for eye in ("left", "right"):
            image = png(tmp_path / f"frame-0000{k}" / f"{eye}.png")
            tag = decode_tag(image)
            assert (tag.eye, tag.index) == (eye, k)


def test_mode_override_and_catalog_id(written: Written, tmp_path: Path) -> None:
    done = snapshot("foreign", "--catalog", str(written.folder), "--rig", "offscreen", "--mode", "top-bottom",
                    "--size", "320x240", "--frame", "4", "--out", str(tmp_path))  # fmt: skip
    assert done.returncode == 0, done.stderr
    screen = png(tmp_path / "screen.png")
    assert not (tmp_path / "left.png").exists()
    assert decode_tag(screen[:120]) == Tag(eye="left", index=4, mirrored_h=False, mirrored_v=False)
    assert decode_tag(screen[120:]) == Tag(eye="right", index=4, mirrored_h=False, mirrored_v=False)
    # the offscreen rig's photodiode patch (bottom-left, 40 px) is black on an odd frame... here frame 4: white
    assert np.all(screen[-10:, :10] == 255)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--frame", "9"], "presenter snapshot: stimulus 'separate': --frame 9: expected 0..4"),
        (["--frame", "0", "--rig", "nowhere"], "presenter snapshot: rig 'nowhere': no such file"),
        (["--frame", "0", "--size", "big"], "argument --size: size 'big': expected WIDTHxHEIGHT"),
        (["--frame", "1,x"], "argument --frame: frame '1,x': expected a frame number (0-based) or up to 64"),
        (["--frame", "1,9"], "presenter snapshot: stimulus 'separate': --frame 9: expected 0..4"),
    ],
)
def test_refusals_are_one_line(written: Written, tmp_path: Path, args: list[str], message: str) -> None:
    base = [str(written.manifest("separate")), "--out", str(tmp_path)]
    if "--rig" not in args:
        base += ["--rig", "offscreen"]
    done = snapshot(*base, *args)
    assert done.returncode == 1 and done.stderr.count("\n") == 1
    assert message in done.stderr
    assert not list(tmp_path.glob("*.png"))


def test_without_a_gl_driver_the_message_names_the_apt_command(written: Written, tmp_path: Path) -> None:
    done = snapshot(str(written.manifest("separate")), "--rig", "offscreen", "--frame", "0", "--out", str(tmp_path),
                    env={"LIBGL_DRIVERS_PATH": str(tmp_path / "no-drivers"), "EGL_LOG_LEVEL": "fatal"})  # fmt: skip
    assert done.returncode == 1
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("presenter snapshot: cannot open an offscreen EGL OpenGL context: EGL found no Mesa driver")
    assert "apt-get install -y --no-install-recommends libegl1 libgl1 libgl1-mesa-dri" in last


def test_a_calibrated_rig_shows_the_corrected_values(written: Written, tmp_path: Path) -> None:
    """The PNGs of a rig with colour and crosstalk keys are its uncalibrated twin's through the formula
    (tests/presenter/gpu/calibration_reference.py), to 1 code: what each buffer receives."""
    eyes = {"left": {"colour": {"gain_rgb": [0.8, 0.9, 0.7], "gamma": [2.0, 2.4, 2.2]}, "crosstalk": 0.03,
                     "crosstalk_floor": 0.04},
            "right": {"colour": {"response": "right.csv"}, "crosstalk": [0.02, 0.03, 0.04], "crosstalk_floor": 0.04}}  # fmt: skip
    calibrated = write_rig(tmp_path, "quad-buffer", (320, 240), eyes)
    (tmp_path / "plain").mkdir()
    plain = write_rig(tmp_path / "plain", "quad-buffer", (320, 240), {})
    pictures = {}
    for rig, out in ((plain, tmp_path / "plain-shots"), (calibrated, tmp_path / "shots")):
        done = snapshot(str(written.manifest("separate")), "--rig", str(rig), "--frame", "2", "--out", str(out))
        assert done.returncode == 0, done.stderr
        pictures[rig] = {eye: png(out / f"{eye}.png") for eye in ("left", "right")}
    v = {eye: image / 255.0 for eye, image in pictures[plain].items()}
    settings = CompositorSettings.from_rig(load_rig(calibrated))
    expected = expected_buffers(settings, shown(v, eyes, tmp_path, crosstalk=True))
    for eye in ("left", "right"):
        assert np.abs(pictures[calibrated][eye].astype(float) - expected[eye]).max() <= 1, eye
    assert np.abs(pictures[calibrated]["left"].astype(int) - pictures[plain]["left"]).max() > 20  # it did correct
