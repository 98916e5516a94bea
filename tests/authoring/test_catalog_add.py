"""`authoring catalog add`: foreign movies into a catalog with manifests and checksums, then served as they are."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from authoring.cli import main
from protocol.stimulus import read_catalog, read_entry_manifest
from protocol.testpattern import decode_tag
from tests.presenter.media.foreign import (
    half_side_by_side,
    plain_side_by_side,
    stereo_mode_movie,
    two_streams,
    variable_rate,
)


def _add(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(["catalog", "add", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_movies_are_added_with_what_was_detected_and_verify(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    movies = tmp_path / "movies"
    movies.mkdir()
    half = half_side_by_side(movies / "reach.mkv")
    titled = two_streams(movies / "grasp.mkv", ("Right eye", "Left eye"), right_first=True)
    catalog = tmp_path / "catalog"
    status, out, err = _add(capsys, str(half), str(titled), "--catalog", str(catalog))
    assert status == 0, err
    assert "added reach: side-by-side" in out and "Matroska StereoMode is 'left_right'" in out
    assert "display aspect 16:9 (1.778)" in out and "half width" in out
    assert "left = video stream 1, right = video stream 0" in out
    entries = read_catalog(catalog)
    assert entries.ids == ("reach", "grasp")
    manifest = read_entry_manifest(catalog, entries.lookup("reach"))  # type: ignore[arg-type]
    assert manifest.checksums is not None and manifest.checksums.algorithm == "xxh3-planes-v1"
    assert manifest.media.file == str(half.resolve())  # outside the catalog: referenced where it is, absolutely
    assert str(manifest.display_aspect) == "16/9" and manifest.eye_size == (160, 180)
    assert main(["catalog", "verify", str(catalog)]) == 0


@pytest.mark.gl
def test_an_added_movie_is_served_each_eye_its_own_frames(
    gl_ctx: object, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    movie = two_streams(tmp_path / "grasp.mkv", ("Right eye", "Left eye"), right_first=True)
    catalog = tmp_path / "catalog"
    status, _, err = _add(capsys, str(movie), "--catalog", str(catalog), "--id", "grasp-02", "--copy")
    assert status == 0, err
    assert (catalog / "grasp.mkv").is_file() and read_entry_manifest(
        catalog, read_catalog(catalog).lookup("grasp-02")
    ).media.file == "grasp.mkv"  # type: ignore[arg-type]
    done = subprocess.run(
        [sys.executable, "-m", "presenter", "snapshot", "grasp-02", "--catalog", str(catalog), "--rig", "quad-buffer",
         "--size", "192x144", "--frame", "1", "--out", str(tmp_path / "shots")],
        capture_output=True, text=True, check=False, timeout=180,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    for eye in ("left", "right"):
        tag = decode_tag(cv2.cvtColor(cv2.imread(str(tmp_path / "shots" / f"{eye}.png")), cv2.COLOR_BGR2RGB))
        assert (tag.eye, tag.index) == (eye, 1)


def test_options_say_what_the_file_does_not(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plain = plain_side_by_side(tmp_path / "plain.mkv")
    catalog = tmp_path / "catalog"
    status, _, err = _add(capsys, str(plain), "--catalog", str(catalog))
    assert status == 1 and "cannot tell the stereo layout of 'plain.mkv'" in err and "pass --layout" in err
    assert not catalog.exists()
    status, out, err = _add(capsys, str(plain), "--catalog", str(catalog), "--layout", "side-by-side", "--aspect", "4:3",
                            "--color-matrix", "bt709", "--range", "pc")  # fmt: skip
    assert status == 0, err
    manifest = read_entry_manifest(catalog, read_catalog(catalog).lookup("plain"))  # type: ignore[arg-type]
    assert (str(manifest.display_aspect), manifest.color_matrix, manifest.color_range) == ("4/3", "bt709", "full")
    assert "layout as given on the command line" in out


@pytest.mark.parametrize(
    ("make", "argv", "message"),
    [
        (lambda p: variable_rate(p / "phone.mkv"), ["--layout", "side-by-side"], "variable frame rate"),
        (lambda p: stereo_mode_movie(p / "x.mkv", "left_right"), ["--id", "a"], "--id 'a' with 2 movies"),
        (lambda p: p / "missing.mkv", ["--layout", "side-by-side"], "no such file"),
        (lambda p: stereo_mode_movie(p / "x.mkv", "left_right"), ["--aspect", "wide"], "aspect 'wide': expected W:H"),
    ],
    ids=["variable rate", "id for two movies", "missing file", "bad aspect"],
)
def test_bad_input_is_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], make, argv, message
) -> None:  # type: ignore[no-untyped-def]
    movie = make(tmp_path)
    catalog = tmp_path / "catalog"
    movies = [str(movie), str(movie)] if "--id" in argv else [str(movie)]
    try:
        status, _, err = _add(capsys, *movies, "--catalog", str(catalog), *argv)
    except SystemExit as exit_:  # argparse refuses a bad option value with its own usage message
        status, err = int(exit_.code or 0), capsys.readouterr().err
    assert status in (1, 2) and message in err and "Traceback" not in err
    assert not catalog.exists()


def test_an_id_listed_already_needs_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    movie = stereo_mode_movie(tmp_path / "x.mkv", "top_bottom")
    catalog = tmp_path / "catalog"
    assert _add(capsys, str(movie), "--catalog", str(catalog))[0] == 0
    status, _, err = _add(capsys, str(movie), "--catalog", str(catalog))
    assert status == 1 and "lists 'x' already: pass --overwrite" in err
    assert _add(capsys, str(movie), "--catalog", str(catalog), "--overwrite")[0] == 0
    assert read_catalog(catalog).ids == ("x",)
