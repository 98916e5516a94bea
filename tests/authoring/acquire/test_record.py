"""`authoring record` from two movie files: the right one starts three frames later and dropped a
frame; the stimulus shows each pair's eyes from the same instant (tags decoded) and the summary and
the manifest report the offset and the drop."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import av
import pytest

from authoring.cli import main
from authoring.media import open_movie
from protocol.stimulus import read_catalog, read_entry_manifest
from protocol.testpattern import decode_tag, make_frame

WIDTH, HEIGHT, FRAMES, FPS = 192, 144, 20, 25


def _camera(path: Path, eye: str, indices: list[int]) -> None:
    """A camera's recording: frame k of the test pattern at presentation time k / 25 s."""
    with av.open(str(path), "w") as container:
        stream = container.add_stream("mjpeg", rate=FPS)
        stream.width, stream.height, stream.pix_fmt = WIDTH, HEIGHT, "yuvj420p"
        stream.codec_context.time_base = Fraction(1, FPS)
        for k in indices:
            frame = av.VideoFrame.from_ndarray(make_frame(eye=eye, index=k, width=WIDTH, height=HEIGHT), format="rgb24")
            frame.pts, frame.time_base = k, Fraction(1, FPS)
            container.mux(stream.encode(frame.reformat(format="yuvj420p")))
        container.mux(stream.encode(None))


@pytest.fixture
def cameras(tmp_path: Path) -> tuple[Path, Path]:
    left, right = tmp_path / "left.mkv", tmp_path / "right.mkv"
    _camera(left, "left", list(range(FRAMES)))
    _camera(right, "right", [k for k in range(3, FRAMES) if k != 10])  # 3 frames late; frame 10 dropped
    return left, right


def test_two_files_are_paired_by_time_with_the_offset_and_the_drop_reported(
    cameras: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    catalog = tmp_path / "stimuli"
    assert main(["record", str(cameras[0]), str(cameras[1]), "--catalog", str(catalog), "--id", "take1", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    pairing = summary["pairing"]
    assert summary["frames"] == FRAMES - 3 and summary["fps"] == "25" and summary["eye_size"] == [WIDTH, HEIGHT]
    assert pairing["offset_s"] == pytest.approx(0.12) and pairing["offset_frames"] == pytest.approx(3.0)
    assert pairing["before_overlap"] == {"left": 3, "right": 0}
    assert [(d["eye"], d["pair"]) for d in pairing["dropped"]] == [("right", 7)]  # pair 7 is left frame 10
    assert pairing["duplicated"] == [] and pairing["frames"] == {"left": FRAMES, "right": FRAMES - 4}
    manifest = read_entry_manifest(catalog, read_catalog(catalog).lookup("take1"))  # type: ignore[arg-type]
    assert manifest.codec == "mjpeg" and manifest.layout.kind == "separate"
    assert manifest.provenance["pairing.dropped"] == 1 and manifest.provenance["pairing.offset_s"] == pytest.approx(
        0.12
    )
    assert json.loads(str(manifest.provenance["pairing.report"]))["dropped"][0]["pair"] == 7
    for k, (left, right) in enumerate(open_movie("take1", catalog=catalog).pairs()):
        expected_right = 9 if k + 3 == 10 else k + 3  # the drop shows the right camera's frame 9 again
        assert (decode_tag(left).eye, decode_tag(left).index) == ("left", k + 3)
        assert (decode_tag(right).eye, decode_tag(right).index) == ("right", expected_right)
    assert main(["catalog", "verify", str(catalog)]) == 0


def test_frames_limit_and_bad_input(
    cameras: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    catalog = tmp_path / "stimuli"
    assert (
        main(
            [
                "record",
                str(cameras[0]),
                str(cameras[1]),
                "--catalog",
                str(catalog),
                "--id",
                "t",
                "--pairs",
                "5",
                "--json",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["frames"] == 5
    for argv, message in [
        ([str(tmp_path / "nope.mkv"), str(cameras[1])], "nope.mkv': no such file"),
        ([str(cameras[0]), str(cameras[1]), "--fps", "x"], "--fps 'x': expected a positive rate"),
        ([str(cameras[0]), "7", "--clock", "media"], "a device has no media clock"),
    ]:
        assert main(["record", *argv, "--catalog", str(catalog), "--id", "u"]) == 1
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
    with pytest.raises(SystemExit, match="1"):  # a bad option value: refused by the parser, one line too
        main(["record", str(cameras[0]), str(cameras[1]), "--pairs", "0", "--catalog", str(catalog), "--id", "u"])
    err = capsys.readouterr().err
    assert "argument --pairs: '0': expected a whole number >= 1" in err and len(err.strip().splitlines()) == 1, err
    assert read_catalog(catalog).ids == ("t",)


def test_a_url_source_is_read_by_pyav_and_can_keep_the_streams_clock(
    cameras: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    urls = [f"file://{path}" for path in cameras]
    catalog = tmp_path / "stimuli"
    assert main(["record", *urls, "--catalog", str(catalog), "--id", "take1", "--clock", "media", "--json"]) == 0
    pairing = json.loads(capsys.readouterr().out)["pairing"]
    assert pairing["offset_s"] == pytest.approx(0.12) and [d["pair"] for d in pairing["dropped"]] == [7]
    assert (
        read_entry_manifest(catalog, read_catalog(catalog).lookup("take1")).provenance["source.left.clock"] == "media"
    )  # type: ignore[arg-type]
