"""`authoring catalog add` tells the truth about a damaged file: movies made by PyAV directly (not by
the project's writer), then cut short or overwritten in the middle, are refused in one line naming the
frame and the real cause (truncated, corrupt packet), never a frame-rate guess. A variable-rate
file's advice keeps the file's own rate. The frame a corruption hits is found from the damaged file's
packet positions (FFmpeg's demuxer), not from the code under test."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pytest

from authoring.catalog.add import AddOptions, add_movie
from authoring.cli import main
from protocol.stimulus import catalog_path, frame_timing


def _movie(path: Path, fmt: str, *, frames: int, rate: int, streams: int = 1, codec: str = "mjpeg") -> Path:
    rng = np.random.default_rng(7)
    with av.open(str(path), "w", format=fmt) as container:
        videos = [container.add_stream(codec, rate=rate) for _ in range(streams)]
        for index, stream in enumerate(videos):
            stream.width, stream.height, stream.pix_fmt = 160, 64, "yuvj420p"
            if streams == 2:
                stream.metadata["title"] = ("left", "right")[index]
        for k in range(frames):
            for stream in videos:
                frame = av.VideoFrame.from_ndarray(rng.integers(0, 256, (64, 160, 3), dtype=np.uint8), format="rgb24")
                frame.pts = k
                container.mux(stream.encode(frame))
        for stream in videos:
            container.mux(stream.encode(None))
    return path


def _cut(path: Path, share: float) -> Path:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * share)])
    return path


def _add(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    status = main(["catalog", "add", *argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return status, err


def test_a_truncated_avi_is_refused_as_truncated_not_added_short(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    movie = _cut(_movie(tmp_path / "reach-sbs.avi", "avi", frames=30, rate=30), 0.8)
    with av.open(str(movie)) as container:
        assert container.streams.video[0].frames == 30  # the header survives the cut
    status, err = _add(capsys, str(movie), "--catalog", str(tmp_path / "catalog"))
    assert status == 1 and err.count("\n") == 1
    assert "truncated" in err and "its header says 30 frames" in err and "reach-sbs.avi" in err
    assert "frame 2" in err  # it names where the file ends (frame 2x of 30)
    assert not catalog_path(tmp_path / "catalog").exists()


def test_a_truncated_60_fps_matroska_file_is_refused_as_truncated_not_variable_rate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    movie = _cut(_movie(tmp_path / "reach-sbs.mkv", "matroska", frames=60, rate=60), 0.7)
    with av.open(str(movie)) as container:
        whole = sum(1 for packet in container.demux(container.streams.video[0]) if packet.size)
    status, err = _add(capsys, str(movie), "--catalog", str(tmp_path / "catalog"))
    assert status == 1 and err.count("\n") == 1
    assert "truncated" in err and "says 60 frames" in err and f"it holds {whole}" in err
    assert "variable frame rate" not in err and "fps=" not in err


def _frame_at(path: Path, stream_index: int, offset: int) -> int:
    """The frame of a stream whose packet holds byte `offset` of the file (FFmpeg's packet positions)."""
    with av.open(str(path)) as container:
        stream = container.streams.video[stream_index]
        packets = [packet for packet in container.demux(stream) if packet.size]
    return next(k for k, packet in enumerate(packets) if packet.pos <= offset < packet.pos + packet.size)


def test_a_corrupt_packet_in_the_middle_is_refused_naming_its_frame(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    movie = _movie(tmp_path / "grasp.mkv", "matroska", frames=40, rate=25, streams=2)
    data = bytearray(movie.read_bytes())
    middle = len(data) * 3 // 4
    with av.open(str(movie)) as container:
        hit = next(p for p in container.demux() if p.size and p.pos is not None and p.pos > middle)
        start, index = hit.pos + hit.size // 2, hit.stream.index  # inside one packet's entropy-coded data
    data[start : start + 64] = bytes(64)
    movie.write_bytes(bytes(data))
    eye = ("left", "right")[index]
    frame = _frame_at(movie, index, start)
    status, err = _add(capsys, str(movie), "--catalog", str(tmp_path / "catalog"))
    assert status == 1 and err.count("\n") == 1
    assert f"stream '{eye}': frame {frame} does not decode, a corrupt packet" in err
    assert not catalog_path(tmp_path / "catalog").exists()


def test_the_progress_counts_every_frame_of_both_eyes(tmp_path: Path) -> None:
    movie = _movie(tmp_path / "grasp.mkv", "matroska", frames=12, rate=25, streams=2)
    seen: list[tuple[int, int]] = []
    add_movie(movie, tmp_path / "catalog", AddOptions(), on_frame=lambda done, total: seen.append((done, total)))
    assert seen == [(k, 24) for k in range(1, 25)]


def test_variable_rate_advice_keeps_the_files_rate() -> None:
    # Matroska's millisecond stamps at 60 fps step 16, 17, 17 ms; one long gap makes the rate variable
    stamps = [round(k * 1000 / 60) for k in range(120)]
    stamps = stamps[:50] + [stamp + 40 for stamp in stamps[50:]]
    timing = frame_timing(stamps, Fraction(1, 1000))
    assert timing.variable and round(1 / timing.median_interval_s) == 59  # the median would say 59
    assert "-vf fps=60 " in timing.refusal("reach.mkv", Fraction(60))
    assert "-vf fps=30000/1001 " in timing.refusal("reach.mkv", Fraction(30000, 1001))
    assert "fps=59 " not in timing.refusal("reach.mkv")
