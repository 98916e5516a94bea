"""FFV1 files carry slice CRCs, so overwritten bytes are refused naming the frame.

The project's writer (`authoring testpattern --codec ffv1`) must write FFV1 version 3 with a CRC per
slice: FFmpeg's own decoder (through PyAV) must report a slice CRC mismatch for bytes overwritten in the
middle of a frame of such a file, which `catalog verify` and `catalog add` then refuse, naming that
frame (found from FFmpeg's packet positions, not from the code under test). A foreign version 1 file
(no CRCs) with the same damage decodes silently, as docs/quickstart.md says.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import av
import av.logging
import numpy as np
import pytest

from authoring.cli import main

SIZE = (96, 64)


def _damage(path: Path, stream_index: int, frame: int) -> None:
    """Overwrite 32 bytes in the middle of one frame's packet (FFmpeg's demuxer says where it lies)."""
    with av.open(str(path)) as container:
        stream = container.streams.video[stream_index]
        packet = [p for p in container.demux(stream) if p.size][frame]
        start = int(packet.pos) + packet.size // 2
    data = bytearray(path.read_bytes())
    data[start : start + 32] = bytes(b ^ 0xA5 for b in data[start : start + 32])
    path.write_bytes(bytes(data))


def _ffmpeg_errors(path: Path, stream_index: int) -> list[tuple[int, str]]:
    """(frame, message) of every error FFmpeg's decoder logs, decoding one frame at a time."""
    previous = av.logging.get_level()
    av.logging.set_level(av.logging.ERROR)
    found = []
    try:
        with av.open(str(path)) as container, av.logging.Capture(local=False) as logs:
            stream = container.streams.video[stream_index]
            stream.thread_type = "SLICE"
            stream.codec_context.options = {"err_detect": "crccheck"}
            for k, _ in enumerate(container.decode(stream)):
                found += [(k, message) for _, _, message in logs]
                logs.clear()
    finally:
        av.logging.set_level(previous)
    return found


@pytest.fixture
def catalog(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    cat = tmp_path / "cat"
    argv = ["testpattern", "--catalog", str(cat), "--id", "tp", "--codec", "ffv1", "--frames", "6", "--fps", "50",
            "--size", f"{SIZE[0]}x{SIZE[1]}"]  # fmt: skip
    assert main(argv) == 0
    capsys.readouterr()
    return cat


def test_the_project_writes_ffv1_version_3_with_slice_crcs(catalog: Path) -> None:
    movie = catalog / "tp.mkv"
    with av.open(str(movie)) as container:
        streams = list(container.streams.video)
        assert [s.codec_context.name for s in streams] == ["ffv1", "ffv1"]
        assert all(s.codec_context.extradata for s in streams)  # version 1 has no configuration record
    assert _ffmpeg_errors(movie, 1) == []
    _damage(movie, 1, 3)
    errors = _ffmpeg_errors(movie, 1)
    assert errors and {k for k, _ in errors} == {3} and "slice CRC mismatch" in errors[0][1]


def test_catalog_verify_and_add_refuse_overwritten_bytes_naming_the_frame(
    catalog: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _damage(catalog / "tp.mkv", 1, 3)
    assert main(["catalog", "verify", str(catalog)]) == 1
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    assert "stream 'right': frame 3 does not decode, a corrupt packet (FFmpeg: slice CRC mismatch" in out
    assert "frames 0..2 decode" in out
    foreign = tmp_path / "lab-movie.mkv"
    shutil.copy(catalog / "tp.mkv", foreign)
    assert main(["catalog", "add", str(foreign), "--catalog", str(tmp_path / "other")]) == 1
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "stream 'right': frame 3 does not decode, a corrupt packet (FFmpeg: slice CRC mismatch" in err


def _version_1_movie(path: Path) -> np.ndarray:
    rng = np.random.default_rng(5)
    frames = rng.integers(0, 256, (6, SIZE[1], SIZE[0], 3), dtype=np.uint8)
    with av.open(str(path), "w") as container:
        videos = [container.add_stream("ffv1", rate=50, options={"level": "1"}) for _ in range(2)]
        for title, stream in zip(("left", "right"), videos, strict=True):
            stream.width, stream.height, stream.pix_fmt = SIZE[0], SIZE[1], "yuv444p"
            stream.metadata["title"] = title
        for k, rgb in enumerate(frames):
            for stream in videos:
                frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
                frame.pts = k
                container.mux(stream.encode(frame))
        for stream in videos:
            container.mux(stream.encode(None))
    return frames


def test_a_foreign_version_1_file_cannot_be_checked_for_overwritten_bytes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    movie = tmp_path / "old-ffv1.mkv"
    _version_1_movie(movie)
    with av.open(str(movie)) as container:
        assert container.streams.video[1].codec_context.extradata is None  # no configuration record: version 1
        before = [f.to_ndarray(format="rgb24") for f in container.decode(video=1)]
    _damage(movie, 1, 3)
    with av.open(str(movie)) as container:
        after = [f.to_ndarray(format="rgb24") for f in container.decode(video=1)]
    assert len(after) == len(before) and not np.array_equal(after[3], before[3])  # other pixels, silently
    assert _ffmpeg_errors(movie, 1) == []
    assert main(["catalog", "add", str(movie), "--catalog", str(tmp_path / "cat")]) == 0
