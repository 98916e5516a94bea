"""The shared reader of a stimulus' media (`protocol.stimulus.media`), on files PyAV writes directly.

The presenter's and authoring's tests read the project's own stimuli through their programs; these
check the reader itself on files no writer of the project made: untitled and reverse-titled streams,
an audio-only file, a variable frame rate, non-square pixels, full- and limited-range YUV, 10-bit
planes, a Matroska StereoMode and image folders.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np
import pytest

from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    MediaError,
    StreamSource,
    movie_facts,
    native_planes,
    open_media,
    open_stream,
    pick_stream,
    probe_stream,
)
from protocol.stimulus.media import image_size

SIZE = (32, 24)  # width, height


def _video(
    path: Path,
    *,
    titles: Sequence[str | None] = (None,),
    codec: str = "ffv1",
    pix_fmt: str = "yuv420p",
    frames: int = 4,
    pts: Sequence[int] | None = None,
    metadata: dict[str, str] | None = None,
    sample_aspect: Fraction | None = None,
) -> Path:
    """A Matroska file with one video stream per title (grey levels 40, 80, ... tell them apart)."""
    width, height = SIZE
    with av.open(str(path), "w", format="matroska") as container:
        streams = []
        for title in titles:
            stream = container.add_stream(codec, rate=25)
            stream.width, stream.height, stream.pix_fmt = width, height, pix_fmt
            if sample_aspect is not None:
                stream.codec_context.sample_aspect_ratio = sample_aspect
            if title is not None:
                stream.metadata["title"] = title
            for key, value in (metadata or {}).items():
                stream.metadata[key] = value
            streams.append(stream)
        for level, stream in enumerate(streams, start=1):
            for k, stamp in enumerate(pts if pts is not None else range(frames)):
                rgb = np.full((height, width, 3), 40 * level + k, np.uint8)
                frame = av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(format=pix_fmt)
                frame.pts = stamp
                container.mux(stream.encode(frame))
            container.mux(stream.encode(None))
    return path


def _audio_only(path: Path) -> Path:
    with av.open(str(path), "w", format="matroska") as container:
        stream = container.add_stream("pcm_s16le", rate=8000)
        frame = av.AudioFrame.from_ndarray(np.zeros((1, 800), np.int16), format="s16", layout="mono")
        frame.sample_rate = 8000
        container.mux(stream.encode(frame))
        container.mux(stream.encode(None))
    return path


def _source(path: Path, title: str | None = None, kind: str = "video") -> StreamSource:
    return StreamSource(role=title or "frames", path=path, kind=kind, title=title)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("titles", "left", "right"),
    [((None, None), 0, 1), (("Right", "LEFT"), 1, 0), (("left", "right", "extra"), 0, 1)],
)
def test_eye_streams_are_picked_by_title_else_by_position(
    tmp_path: Path, titles: tuple[str | None, ...], left: int, right: int
) -> None:
    path = _video(tmp_path / "two.mkv", titles=titles, frames=1)
    with open_media(path) as container:
        assert pick_stream(container, "left", path).index == left
        assert pick_stream(container, "right", path).index == right
        assert pick_stream(container, None, path).index == 0


def test_a_missing_eye_stream_and_a_file_without_video_are_told_apart(tmp_path: Path) -> None:
    one = _video(tmp_path / "one.mkv", titles=("left",), frames=1)
    with pytest.raises(MediaError, match=r"'.*one\.mkv' has 1 video stream") as missing:
        open_stream(_source(one, "right"))
    assert missing.value.kind == "missing eye stream" and missing.value.path == one
    sound = _audio_only(tmp_path / "sound.mkv")
    with pytest.raises(MediaError, match="no video stream") as silent:
        open_stream(_source(sound, "left"))
    assert silent.value.kind == "not a video"
    with pytest.raises(MediaError, match=r"movie '.*sound\.mkv': not a video: it has no video stream"):
        movie_facts(sound)


def test_files_that_cannot_be_opened_are_refused_by_kind(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mkv"
    junk.write_bytes(b"not a movie at all" * 20)
    cases: list[tuple[Path, str, str]] = [
        (tmp_path / "nowhere.mkv", "file not found", r"'.*nowhere\.mkv' does not exist"),
        (tmp_path, "not a video", r"is a folder"),
        (junk, "not a video", r"'.*junk\.mkv' cannot be opened as a video \("),
    ]
    for path, kind, pattern in cases:
        with pytest.raises(MediaError, match=pattern) as refused:
            open_media(path)
        assert refused.value.kind == kind and isinstance(refused.value, StimulusFormatError)
    with pytest.raises(MediaError, match="FFmpeg cannot open it") as refused:
        movie_facts(junk)
    assert isinstance(refused.value.__cause__, av.error.FFmpegError)


def test_probe_reads_the_header_and_counts_packets_only_when_asked(tmp_path: Path) -> None:
    path = _video(tmp_path / "clip.mkv", titles=("left", "right"), frames=5)
    quick = probe_stream(_source(path, "right"), count_frames=False)
    assert (quick.width, quick.height, quick.pix_fmt, quick.codec) == (*SIZE, "yuv420p", "ffv1")
    assert quick.rate == 25 and quick.stream_index == 1 and quick.title == "right"
    assert quick.packets is None and quick.timing is None
    assert quick.declared_frames == 5 and not quick.full_range and quick.sample_aspect == 1
    counted = probe_stream(_source(path, "left"), count_frames=True)
    assert counted.packets == 5 and counted.timing is not None and not counted.timing.variable
    assert counted.stream_index == 0
    # what the file says it holds, and where (PyAV's Matroska muxer writes each stream's DURATION tag)
    assert counted.stated_frames is not None and counted.stated_frames[0] == 5
    assert counted.stated_frames[1].startswith("its DURATION tag") and counted.corrupt_packet is None


def test_a_variable_frame_rate_shows_in_the_timing(tmp_path: Path) -> None:
    path = _video(tmp_path / "phone.mkv", pts=[0, 1, 2, 4, 5, 8, 9], frames=7)
    facts = probe_stream(_source(path), count_frames=True)
    assert facts.packets == 7 and facts.timing is not None and facts.timing.variable
    assert "variable frame rate" in facts.timing.refusal(str(path))


def test_full_range_and_non_square_pixels(tmp_path: Path) -> None:
    mjpeg = _video(tmp_path / "mjpeg.mkv", codec="mjpeg", pix_fmt="yuvj420p", frames=2)
    assert probe_stream(_source(mjpeg), count_frames=False).full_range
    wide = _video(
        tmp_path / "anamorphic.mkv", codec="mjpeg", pix_fmt="yuvj420p", frames=2, sample_aspect=Fraction(4, 3)
    )
    facts = probe_stream(_source(wide), count_frames=False)
    assert facts.sample_aspect == Fraction(4, 3)
    assert facts.display_aspect == Fraction(32, 24) * Fraction(4, 3)
    assert movie_facts(wide).sample_aspect == Fraction(4, 3)


def test_movie_facts_read_the_stereo_mode_and_every_title(tmp_path: Path) -> None:
    path = _video(tmp_path / "film.mkv", titles=("Left", "right"), frames=1, metadata={"stereo_mode": "left_right"})
    facts = movie_facts(path)
    assert facts.name == "film.mkv" and facts.video_titles == ("Left", "right")
    assert facts.stereo_mode == "left_right" and (facts.width, facts.height) == SIZE


def test_image_folders_are_probed_with_their_first_pictures_size(tmp_path: Path) -> None:
    folder = tmp_path / "left"
    folder.mkdir()
    for k in range(3):
        cv2.imwrite(str(folder / f"{k:06d}.png"), np.full((10, 14, 3), k, np.uint8))
    (folder / ".hidden.png").write_bytes(b"")
    facts = probe_stream(_source(folder, "left", "images"), count_frames=True)
    assert (facts.width, facts.height, facts.pix_fmt, facts.rate) == (14, 10, "rgb24", None)
    assert facts.packets == facts.declared_frames == 3 and [p.name for p in facts.images][0] == "000000.png"
    empty = tmp_path / "empty"
    empty.mkdir()
    refusals = [
        (tmp_path / "gone", "file not found", "image folder '.*gone' does not exist"),
        (empty, "not a video", "holds no image files"),
    ]
    for path, kind, pattern in refusals:
        with pytest.raises(MediaError, match=pattern) as refused:
            probe_stream(_source(path, "left", "images"), count_frames=False)
        assert refused.value.kind == kind
    (empty / "000000.png").write_bytes(b"not a png")
    with pytest.raises(MediaError, match="is not an image FFmpeg can decode"):
        probe_stream(_source(empty, "left", "images"), count_frames=False)


def _with_exif_orientation(jpeg: bytes, orientation: int) -> bytes:
    """`jpeg` with an APP1 Exif segment that holds one tag, Orientation (0x0112), after its SOI marker."""
    tiff = b"II*\x00" + struct.pack("<I", 8) + struct.pack("<HHHIHH", 1, 0x0112, 3, 1, orientation, 0)
    tiff += struct.pack("<I", 0)  # no next IFD
    app1 = b"Exif\x00\x00" + tiff
    return jpeg[:2] + b"\xff\xe1" + struct.pack(">H", len(app1) + 2) + app1 + jpeg[2:]


def _pictures(folder: Path) -> list[Path]:
    """Pictures of every suffix an image folder takes, 8- and 16-bit, grey, colour and with alpha, and
    JPEGs whose EXIF orientation turns them (5 to 8: a quarter turn, width and height exchanged)."""
    rng = np.random.default_rng(7)
    colour = rng.integers(0, 256, (10, 30, 3), np.uint8)
    written = {
        "colour.png": colour,
        "grey.png": colour[..., 0],
        "alpha.png": np.dstack([colour, colour[..., :1]]),
        "deep.png": rng.integers(0, 65536, (10, 30, 3), np.uint16),
        "colour.jpg": colour,
        "grey.jpeg": colour[..., 0],
        "colour.bmp": colour,
        "colour.tif": colour,
        "deep.tiff": rng.integers(0, 65536, (10, 30), np.uint16),
    }
    paths = []
    for name, pixels in written.items():
        assert cv2.imwrite(str(folder / name), pixels)
        paths.append(folder / name)
    ok, jpeg = cv2.imencode(".jpg", colour)
    assert ok
    for orientation in range(1, 9):
        path = folder / f"turned-{orientation}.jpg"
        path.write_bytes(_with_exif_orientation(jpeg.tobytes(), orientation))
        paths.append(path)
    return paths


def test_a_pictures_size_is_the_one_opencv_decodes_it_at(tmp_path: Path) -> None:
    pictures = _pictures(tmp_path)
    sizes = {path.name: image_size(path) for path in pictures}
    decoded = {path.name: cv2.imread(str(path), cv2.IMREAD_COLOR).shape[1::-1] for path in pictures}
    assert sizes == decoded
    assert {sizes[f"turned-{k}.jpg"] for k in (5, 6, 7, 8)} == {(10, 30)} and sizes["turned-1.jpg"] == (30, 10)
    (tmp_path / "text.png").write_text("not a picture", encoding="utf-8")
    assert image_size(tmp_path / "text.png") is None and image_size(tmp_path / "gone.png") is None


def test_native_planes_of_ten_bit_frames_are_uint16_without_padding() -> None:
    frame = av.VideoFrame.from_ndarray(np.zeros((6, 10, 3), np.uint8), format="rgb24").reformat(format="yuv420p10le")
    y, u, v = native_planes(frame)
    assert y.dtype == np.uint16 and y.shape == (6, 10) and u.shape == v.shape == (3, 5)
    with pytest.raises(StimulusFormatError, match="pixel format 'nv12' has no checksum definition"):
        native_planes(av.VideoFrame(16, 16, "nv12"))
