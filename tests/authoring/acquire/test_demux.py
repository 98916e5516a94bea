"""`authoring demux` on a synthetic field-multiplexed recording: every eye of every frame is the
right one (tags decoded), and the eye size, frame rate and display aspect are those of fields."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest

from authoring.cli import main
from authoring.export import Encoding, write_stimulus
from authoring.media import open_movie
from protocol.stimulus import Layout, read_catalog, read_entry_manifest
from protocol.testpattern import decode_tag, iter_stereo_frames

WIDTH, FIELD_ROWS, FRAMES = 192, 96, 8


def _pal_like(folder: Path) -> Path:
    """A 192x192 interlaced movie at 25 fps with square pixels: the left eye in the odd rows."""
    pairs = list(iter_stereo_frames(FRAMES, WIDTH, FIELD_ROWS))
    write_stimulus(
        folder,
        "capture",
        [p[0] for p in pairs],
        [p[1] for p in pairs],
        fps=25,
        layout=Layout(kind="row-interleaved", left_rows="odd"),
        encoding=Encoding(codec="ffv1", pix_fmt="yuv444p"),
        display_aspect=Fraction(WIDTH, 2 * FIELD_ROWS),
        manifest=False,
    )  # fmt: skip  (4:4:4 keeps the fields' colours apart; the display aspect makes the stored pixels square)
    return folder / "capture.mkv"


def test_each_field_becomes_its_eye_at_the_field_size_rate_and_aspect(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    movie = _pal_like(tmp_path)
    catalog = tmp_path / "stimuli"
    assert (
        main(["demux", str(movie), "--catalog", str(catalog), "--id", "rec", "--left-field", "bottom", "--json"]) == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["eye_size"] == [WIDTH, FIELD_ROWS] and summary["frames"] == FRAMES and summary["fps"] == "25"
    assert summary["display_aspect"] == "1"  # the 192x192 square-pixel frame's aspect, for each field
    manifest = read_entry_manifest(catalog, read_catalog(catalog).lookup("rec"))  # type: ignore[arg-type]
    assert manifest.layout.kind == "separate" and manifest.codec == "mjpeg"
    assert manifest.pixel_aspect == Fraction(1, 2)  # a field's pixel is twice as tall as wide
    assert manifest.provenance["field_rate"] == "50" and manifest.provenance["field_offset_s"] == 0.02
    assert manifest.provenance["left_field"] == "bottom" and manifest.provenance["source"] == "capture.mkv"
    pairs = list(open_movie("rec", catalog=catalog).pairs())
    assert len(pairs) == FRAMES
    for k, (left, right) in enumerate(pairs):
        assert left.shape == (FIELD_ROWS, WIDTH, 3)
        assert (decode_tag(left).eye, decode_tag(left).index) == ("left", k)
        assert (decode_tag(right).eye, decode_tag(right).index) == ("right", k)
    assert main(["catalog", "verify", str(catalog)]) == 0


def test_the_wrong_field_shows_each_eye_the_other(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    movie = _pal_like(tmp_path)
    catalog = tmp_path / "stimuli"
    assert main(["demux", str(movie), "--catalog", str(catalog), "--id", "rec", "--fps", "50",
                 "--aspect", "4/3", "--json"]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    assert (summary["fps"], summary["display_aspect"]) == ("50", "4/3")
    ((left, right),) = list(
        open_movie("rec", catalog=catalog).pairs(3, 4)
    )  # read to the end: the reader thread is done
    assert (decode_tag(left).eye, decode_tag(left).index, decode_tag(right).eye) == ("right", 3, "left")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["missing.avi"], "missing.avi"),
        (["capture.mkv", "--fps", "fast"], "--fps 'fast': expected a positive rate"),
        (["capture.mkv", "--aspect", "0"], "argument --aspect: aspect '0': expected W:H or W/H"),
        (["capture.mkv", "--id", "bad id"], "bad id"),
    ],
)
def test_bad_input_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    _pal_like(tmp_path)
    argv = [str(tmp_path / argv[0]), *argv[1:]]
    full = ["demux", *argv, "--catalog", str(tmp_path / "c")] + ([] if "--id" in argv else ["--id", "rec"])
    try:
        status = main(full)
    except SystemExit as exited:  # a bad option value is refused by the parser, with the same status
        status = int(str(exited.code))
    assert status == 1
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "c" / "rec.mkv").exists()
