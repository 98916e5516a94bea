"""Foreign stereo movies as other tools write them, shown by `presenter snapshot` with each eye checked.

Nothing tells the presenter the layout but the file: its Matroska StereoMode, its eye streams' titles
(in either order, or none), a name hint, the frame's aspect for half-width side-by-side. Files it
cannot show right (a variable frame rate, eyes titled twice) are refused with what to do.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from presenter.gpu.residency import stimulus_gpu_bytes
from presenter.media import probe, spec_from_path
from protocol.testpattern import decode_tag
from tests.presenter.media.foreign import (
    STEREO_MODES,
    half_side_by_side,
    plain_side_by_side,
    stereo_mode_movie,
    two_streams,
    variable_rate,
)

pytestmark = pytest.mark.gl


def _snapshot(movie: Path, out: Path, size: str, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "presenter", "snapshot", str(movie), "--rig", "quad-buffer", "--size", size,
         "--frame", "2", "--out", str(out), *extra],
        capture_output=True, text=True, check=False, timeout=180,
    )  # fmt: skip


def _eyes_are_right(out: Path) -> None:
    for eye in ("left", "right"):
        image = cv2.cvtColor(cv2.imread(str(out / f"{eye}.png")), cv2.COLOR_BGR2RGB)
        tag = decode_tag(image)
        assert (tag.eye, tag.index, tag.mirrored_h, tag.mirrored_v) == (eye, 2, False, False)


@pytest.mark.parametrize("mode", list(STEREO_MODES))
def test_every_stereo_mode_is_read_from_the_file(gl_ctx: object, tmp_path: Path, mode: str) -> None:
    movie = stereo_mode_movie(tmp_path / "recording.mkv", mode)  # no hint in the name: the mode decides
    done = _snapshot(movie, tmp_path / "shots", "192x144")
    assert done.returncode == 0, done.stderr
    _eyes_are_right(tmp_path / "shots")


MOVIES: dict[str, tuple[Callable[[Path], Path], str]] = {
    "titled right first": (lambda p: two_streams(p / "a.mkv", ("Right eye", "Left eye"), right_first=True), "192x144"),
    "titled L and R": (lambda p: two_streams(p / "b.mkv", ("L", "R"), right_first=False), "192x144"),
    "one title only": (lambda p: two_streams(p / "c.mkv", ("", "left"), right_first=True), "192x144"),
    "untitled": (lambda p: two_streams(p / "d.mkv", ("", ""), right_first=False), "192x144"),
    "half-width side-by-side": (lambda p: half_side_by_side(p / "e.mkv"), "320x180"),
    "half-width by name": (lambda p: half_side_by_side(p / "e-hsbs.mkv", stereo_mode=None), "320x180"),
    "10-bit": (
        lambda p: two_streams(p / "f.mkv", ("left", "right"), right_first=False, codec="ffv1", pix_fmt="yuv420p10le"),
        "192x144",
    ),  # fmt: skip
    "odd sizes": (lambda p: two_streams(p / "g.mkv", ("left", "right"), right_first=False, size=(161, 121)), "161x121"),
}


@pytest.mark.parametrize("case", list(MOVIES))
def test_foreign_movies_show_each_eye_its_own_frames(gl_ctx: object, tmp_path: Path, case: str) -> None:
    make, size = MOVIES[case]
    movie = make(tmp_path)
    done = _snapshot(movie, tmp_path / "shots", size)
    assert done.returncode == 0, done.stderr
    _eyes_are_right(tmp_path / "shots")
    if case.startswith("half"):  # a squeezed eye is shown at the frame's 16:9, so the tag is round again
        shown = cv2.imread(str(tmp_path / "shots" / "left.png"))
        lit = np.argwhere(shown.max(axis=2) > 8)
        assert lit[:, 1].max() - lit[:, 1].min() > 300  # the eye fills the 320 px buffer, not 160


def test_inspect_says_which_stream_became_which_eye(tmp_path: Path) -> None:
    movie = two_streams(tmp_path / "t.mkv", ("Right eye", "Left eye"), right_first=True)
    done = subprocess.run([sys.executable, "-m", "presenter", "inspect", str(movie)], capture_output=True, text=True,
                          check=False, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "left: video stream 1 of 't.mkv' (titled 'Left eye')" in done.stdout
    assert "stream 1 is titled 'Left eye', stream 0 'Right eye'" in done.stdout


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: variable_rate(p / "phone.mkv"), "has a variable frame rate (frame intervals from 30.0 to 45.0 ms)"),
        (
            lambda p: two_streams(p / "twice.mkv", ("left", "Left eye"), right_first=False),
            "2 video streams are titled for the left eye",
        ),  # fmt: skip
        (lambda p: plain_side_by_side(p / "plain.mkv"), "cannot tell the stereo layout of 'plain.mkv'"),
    ],
    ids=["variable rate", "ambiguous titles", "undetectable"],
)
def test_what_cannot_be_shown_right_is_refused_with_what_to_do(
    tmp_path: Path, make: Callable[[Path], Path], message: str
) -> None:
    movie = make(tmp_path)
    args = ["--layout", "side-by-side"] if "phone" in str(movie) else []
    done = subprocess.run([sys.executable, "-m", "presenter", "inspect", str(movie), *args], capture_output=True,
                          text=True, check=False, timeout=120)  # fmt: skip
    assert done.returncode == 1 and message in done.stderr and "Traceback" not in done.stderr
    assert "ffmpeg -i" in done.stderr or "pass --layout" in done.stderr or "retitle" in done.stderr


def test_deep_samples_stay_16_bit_on_the_gpu_unless_asked(tmp_path: Path) -> None:
    movie = two_streams(
        tmp_path / "deep.mkv", ("left", "right"), right_first=False, codec="ffv1", pix_fmt="yuv420p10le"
    )
    kept = probe(spec_from_path(movie, layout="separate")).description
    halved = probe(replace(spec_from_path(movie, layout="separate"), to_8bit=True)).description
    assert (kept.pixels.bits, halved.pixels.bits) == (10, 8)
    assert stimulus_gpu_bytes(kept) == 2 * stimulus_gpu_bytes(halved)  # 16-bit planes: twice the memory
    done = subprocess.run([sys.executable, "-m", "presenter", "inspect", str(movie)], capture_output=True, text=True,
                          check=False, timeout=120)  # fmt: skip
    assert "Y/U/V R16 (10-bit samples) planes, 4:2:0" in done.stdout


def test_a_deep_movie_converted_to_8_bits_still_shows_each_eye(gl_ctx: object, tmp_path: Path) -> None:
    movie = two_streams(
        tmp_path / "deep.mkv", ("left", "right"), right_first=False, codec="ffv1", pix_fmt="yuv422p10le"
    )
    done = _snapshot(movie, tmp_path / "shots", "192x144", "--8-bit")
    assert done.returncode == 0, done.stderr
    _eyes_are_right(tmp_path / "shots")
