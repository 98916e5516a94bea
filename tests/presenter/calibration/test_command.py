"""`presenter calibrate-display` as a user runs it: readings typed at the prompt or from a CSV, photos
of the dot grid; the rig copy read back with tomllib, the fit PNG with OpenCV; bad input is one line."""

from __future__ import annotations

import json
import os
import pty
import re
import subprocess
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from presenter.calibration.dot_grid import DotGrid
from presenter.calibration.readings import plan_patches, write_readings_csv
from presenter.rig import load_rig
from tests.presenter.calibration.simulated import SimulatedDisplay
from tests.presenter.calibration.test_photo_geometry import MIRRORED, expected_corners, photo_of

RIG = """# the lab's rig
schema_version = 1
[output]
mode = "dual-projector"   # two projectors
[display]
kind = "offscreen"
size_px = [512, 384]
[eyes.left]
mirror_h = true           # rear projection
"""
DISPLAY = SimulatedDisplay(gammas={"left": (2.1, 2.3, 2.5), "right": (1.9, 2.2, 2.4)}, noise=0.005,
                           crosstalk={"left": (0.02, 0.03, 0.05), "right": (0.01, 0.04, 0.0)})  # fmt: skip
CHANNELS = ("white", "red", "green", "blue")


def _run(*args: str, stdin: str = "") -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "presenter", "calibrate-display", *args], input=stdin,
                          capture_output=True, text=True, timeout=300, check=False)  # fmt: skip


def _rig(tmp_path: Path) -> Path:
    path = tmp_path / "lab.toml"
    path.write_text(RIG)
    return path


def test_typed_readings_give_the_keys_a_png_and_the_readings(tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    readings = DISPLAY.read(plan_patches(levels=9, channels=CHANNELS), seed=1)
    typed = "".join(f"{value:.6f}\n" for value in readings.values())
    done = _run("colour", "--rig", str(rig), "--levels", "9", "--json", stdin=typed)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    copy = tmp_path / "lab-calibrated.toml"
    assert result["output"] == str(copy) and rig.read_text() == RIG
    data = tomllib.loads(copy.read_text())
    for eye in ("left", "right"):
        assert np.abs(np.array(data["eyes"][eye]["colour"]["gamma"]) - DISPLAY.gammas[eye]).max() < 0.05
        assert np.abs(np.array(data["eyes"][eye]["crosstalk"]) - DISPLAY.crosstalk[eye]).max() < 0.005
    assert "# rear projection" in copy.read_text() and data["eyes"]["left"]["mirror_h"] is True
    picture = cv2.imread(str(tmp_path / "lab-calibrated-fits.png"))
    assert picture is not None and picture.shape[1] == 4 * 380 and picture.std() > 10  # four channels, drawn
    assert "patch 78 of 78 (left eye blue 1.000 (code 255) through the right filter): luminance?" in done.stderr
    assert (tmp_path / "lab-calibrated-readings.csv").is_file()


def test_a_csv_fits_a_lut_beside_an_output_named(tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    csv = tmp_path / "photometer.csv"
    write_readings_csv(csv, DISPLAY.read(plan_patches(levels=17, channels=("red", "green", "blue")), seed=2))
    out = tmp_path / "out" / "new.toml"
    out.parent.mkdir()
    done = _run("colour", "--rig", str(rig), "--readings", str(csv), "--channels", "red", "green", "blue",
                "--fit", "lut", "--output", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    data = tomllib.loads(out.read_text())
    assert data["eyes"]["left"]["colour"] == {"response": "new-left-response.csv"}
    table = np.loadtxt(out.parent / "new-left-response.csv", delimiter=",", skiprows=1)
    assert table.shape == (17, 4) and np.all(np.diff(table, axis=0) > 0)
    assert f"wrote {out}" in done.stdout


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda rows: rows[:-3], r"readings CSV '.*': 3 of 78 patches have no reading, the first: left eye red 1\.000"),
        (
            lambda rows: [rows[0], rows[1].replace(rows[1].split(",")[-1], "-2"), *rows[2:]],
            r"row 2 luminance: '-2': expected a finite luminance >= 0",
        ),
        (
            lambda rows: [rows[0], *[r.replace(",left,", ",leftt,", 1) for r in rows[1:2]], *rows[2:]],
            r"row 2 filter: 'leftt': expected one of left, right",
        ),
    ],
    ids=["missing", "negative", "bad-filter"],
)
def test_bad_readings_are_one_line_and_write_nothing(
    tmp_path: Path, edit: Callable[[list[str]], list[str]], message: str
) -> None:
    rig = _rig(tmp_path)
    csv = tmp_path / "photometer.csv"
    write_readings_csv(csv, DISPLAY.read(plan_patches(levels=9, channels=CHANNELS), seed=0))
    rows = csv.read_text().splitlines()
    csv.write_text("\n".join(edit(rows)) + "\n")
    done = _run("colour", "--rig", str(rig), "--levels", "9", "--readings", str(csv))
    assert done.returncode == 1 and done.stderr.count("\n") == 1, done.stderr
    assert re.search(message, done.stderr), done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lab.toml", "photometer.csv"]


def test_a_typed_word_is_refused_in_one_line(tmp_path: Path) -> None:
    done = _run("colour", "--rig", str(_rig(tmp_path)), "--levels", "3", stdin="1.5\nbright\n")
    assert done.returncode == 1
    assert done.stderr.splitlines()[-1].endswith("patch 2 of 30 (left eye white 0.502 (code 128) through the left "
                                                 "filter): 'bright' is not a number: expected a luminance >= 0")  # fmt: skip
    assert not (tmp_path / "lab-calibrated.toml").exists()


def test_photos_of_the_dot_grid_give_the_corners(tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    grid = DotGrid(size_px=(512, 384))
    # the synthetic photos' homographies are of a 1024x768 buffer: halve the buffer side for this one
    half = np.diag([2.0, 2.0, 1.0])
    truth = {eye: h @ half for eye, h in MIRRORED.items()}
    for eye, h in truth.items():
        cv2.imwrite(str(tmp_path / f"{eye}.png"), photo_of(grid, h, seed=5))
    done = _run("geometry", "--rig", str(rig), "--photo-left", str(tmp_path / "left.png"),
                "--photo-right", str(tmp_path / "right.png"), "--json")  # fmt: skip
    assert done.returncode == 0, done.stderr
    data = tomllib.loads((tmp_path / "lab-calibrated.toml").read_text())
    buffer = np.array([[0, 0], [512, 0], [512, 384], [0, 384]], float)
    for eye, expected in expected_corners(truth, 512 / 384, buffer).items():
        # a rear projection: the rig names the mirror, and its corners are the mirrored picture's
        assert data["eyes"][eye]["mirror_h"] is True
        mirrored = expected[[1, 0, 3, 2]]
        assert np.abs(np.array(data["eyes"][eye]["corners_px"]) - mirrored).max() < 0.5
    load_rig(tmp_path / "lab-calibrated.toml")  # the presenter takes the copy as written
    cv2.imwrite(str(tmp_path / "right.png"), np.full((600, 800), 20, np.uint8))
    bad = _run("geometry", "--rig", str(rig), "--photo-left", str(tmp_path / "left.png"),
               "--photo-right", str(tmp_path / "right.png"), "--output", str(tmp_path / "other.toml"))  # fmt: skip
    assert bad.returncode == 1 and bad.stderr.count("\n") == 1
    assert "the dot grid was not found: 0 dots seen of 54 (9 x 6)" in bad.stderr
    assert not (tmp_path / "other.toml").exists()


def test_held_patches_ask_nothing_and_write_nothing(tmp_path: Path) -> None:
    done = _run("colour", "--rig", str(_rig(tmp_path)), "--levels", "3", "--channels", "white", "--hold-s", "0",
                "--json")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == {"patches": 8, "readings": None}
    assert "patch 8 of 8: left eye white 1.000 (code 255) through the right filter" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lab.toml"]


def test_the_dot_grid_shown_is_written_as_pngs_of_each_eye_region(tmp_path: Path) -> None:
    rig = tmp_path / "sbs.toml"
    rig.write_text(RIG.replace('"dual-projector"', '"side-by-side"'))
    done = _run("dot-grid", "--rig", str(rig), "--hold-s", "0", "--png-dir", str(tmp_path / "grids"),
                "--cols", "7", "--rows", "5", "--json")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["written"] == [
        str(tmp_path / "grids" / f"dot-grid-{e}.png") for e in ("left", "right")
    ]
    left = cv2.imread(str(tmp_path / "grids" / "dot-grid-left.png"), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(left, DotGrid(size_px=(256, 384), cols=7, rows=5).image())  # half the side-by-side buffer


def test_readings_that_fall_refuse_a_gamma_in_one_line_and_a_lut_takes_them(tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    readings = DISPLAY.read(plan_patches(levels=9, channels=CHANNELS), seed=0)
    fallen = {p: (value * 0.5 if p.channel == "green" and p.eye == "left" and p.level == 1.0 and not p.crosstalk
                  else value) for p, value in readings.items()}  # fmt: skip
    csv = tmp_path / "photometer.csv"
    write_readings_csv(csv, fallen)
    done = _run("colour", "--rig", str(rig), "--levels", "9", "--readings", str(csv))
    assert done.returncode == 1 and done.stderr.count("\n") == 1
    assert "left eye green readings: the full level (" not in done.stderr  # it falls, it is not black
    assert re.search(r"left eye green readings: the reading at level 1\.000 falls \d+\.\d% of the range", done.stderr)
    assert not (tmp_path / "lab-calibrated.toml").exists()
    lut = _run("colour", "--rig", str(rig), "--levels", "9", "--readings", str(csv), "--fit", "lut", "--json")
    assert lut.returncode == 0, lut.stderr
    assert json.loads(lut.stdout)["fell"] == {"left green": 1}


def test_geometry_on_the_colour_copy_keeps_its_colour_keys(tmp_path: Path) -> None:
    """The workflow: colour writes the copy, geometry reads it (its calibration keys off while measuring)
    and, asked with --output naming it, writes the corners into it."""
    rig = _rig(tmp_path)
    csv = tmp_path / "photometer.csv"
    write_readings_csv(csv, DISPLAY.read(plan_patches(levels=9, channels=CHANNELS), seed=0))
    assert _run("colour", "--rig", str(rig), "--levels", "9", "--readings", str(csv)).returncode == 0
    copy = tmp_path / "lab-calibrated.toml"
    grid = DotGrid(size_px=(512, 384))
    for eye, h in MIRRORED.items():
        cv2.imwrite(str(tmp_path / f"{eye}.png"), photo_of(grid, h @ np.diag([2.0, 2.0, 1.0]), seed=7))
    done = _run("geometry", "--rig", str(copy), "--photo-left", str(tmp_path / "left.png"),
                "--photo-right", str(tmp_path / "right.png"), "--output", str(copy))  # fmt: skip
    assert done.returncode == 0, done.stderr
    data = tomllib.loads(copy.read_text())
    for eye in ("left", "right"):
        assert set(data["eyes"][eye]) == {"mirror_h", "mirror_v", "offset_px", "scale", "crosstalk", "corners_px",
                                          "colour"}  # fmt: skip
        assert len(data["eyes"][eye]["colour"]["gamma"]) == 3
    assert "# two projectors" in copy.read_text() and rig.read_text() == RIG  # (mirror_h's line and comment replaced)


def test_at_a_terminal_a_mistyped_reading_is_asked_again(tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    readings = DISPLAY.read(plan_patches(levels=3, channels=("white",)), seed=0)
    typed = "bright\n" + "".join(f"{value:.5f}\n" for value in readings.values())
    leader, follower = pty.openpty()
    try:
        process = subprocess.Popen(
            [sys.executable, "-m", "presenter", "calibrate-display", "colour", "--rig", str(rig), "--levels", "3",
             "--channels", "white"], stdin=follower, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        os.write(leader, typed.encode())
        out, err = process.communicate(timeout=300)
    finally:
        os.close(leader)
        os.close(follower)
    assert process.returncode == 0, err
    assert "'bright' is not a number: expected a luminance >= 0: type it again" in err
    assert "left white: gamma" in out and (tmp_path / "lab-calibrated.toml").is_file()
