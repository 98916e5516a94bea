"""Reading a stimulus' media with PyAV: open a stored stream, probe it, take a decoded frame's planes.

The one reader of the format's media that the presenter and authoring share (the rules it follows are
this package's docstring; the decoding loops are each program's own):

    container, stream = open_stream(source)         # the file, and the eye's video stream in it
    facts = probe_stream(source, count_frames=True)  # size, pixel format, rate, frame count, aspect
    planes = native_planes(frame)                    # a decoded frame's planes, as the checksum takes them
    movie_facts(path)                                # what a foreign movie says about its layout

Refusals are `MediaError`s (a `StimulusFormatError`) whose `kind` says what is wrong with the media
("file not found", "not a video", "missing eye stream", "truncated") and whose message names the file.
Image folders are probed here too: `image_size` reads a picture's size with FFmpeg as OpenCV's
IMREAD_COLOR, which decodes the pictures (the format's definition; each program decodes them itself),
gives it, EXIF orientation applied.

This is the only module of `protocol` that imports PyAV (`tests/test_import_boundaries.py`).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Literal

import av
import numpy as np
import numpy.typing as npt

from protocol.errors import StimulusFormatError
from protocol.stimulus.checksum import tight_planes
from protocol.stimulus.detect import FrameTiming, MovieFacts, frame_timing
from protocol.stimulus.model import Eye, StreamSource, list_image_frames
from protocol.stimulus.split import pick_eye_stream

__all__ = [
    "MediaError",
    "MediaProblem",
    "StreamFacts",
    "movie_facts",
    "native_planes",
    "open_media",
    "open_stream",
    "pick_stream",
    "image_size",
    "probe_stream",
]

MediaProblem = Literal["file not found", "not a video", "missing eye stream", "truncated"]


class MediaError(StimulusFormatError):
    """Media that cannot be read as the format says: `kind` classifies it, `path` is the file or folder
    (the message names it too)."""

    def __init__(self, kind: MediaProblem, path: Path, message: str) -> None:
        super().__init__(message)
        self.kind: MediaProblem = kind
        self.path = path


@dataclass(frozen=True, slots=True, kw_only=True)
class StreamFacts:
    """One stored stream as its file (or image folder) says, read without decoding it.

    `rate` is stored frames per second (None for image folders, or a file that does not say);
    `declared_frames` what the container's duration holds at that rate (None when it does not say),
    `header_frames` the stream header's own count (None when absent); `packets` the stored packets
    counted by a demux pass and `timing` their intervals, both only when asked (`count_frames`), with
    `corrupt_packet` the first of them FFmpeg flags corrupt (None: none). `stated_frames` is what the file
    says the stream holds and where it says it: the header's count (AVI, MP4), else its duration
    (Matroska's DURATION tag, the stream's or the file's) times its rate; None when it says neither.
    """

    source: StreamSource
    codec: str
    pix_fmt: str
    width: int
    height: int
    rate: Fraction | None
    declared_frames: int | None
    header_frames: int | None
    packets: int | None
    timing: FrameTiming | None
    colorspace: int | None  # the stream's AVColorSpace tag (see `protocol.stimulus.detect.default_color_matrix`)
    full_range: bool
    sample_aspect: Fraction  # the stored pixels' width / height as shown
    images: tuple[Path, ...] = ()
    stream_index: int | None = None  # which video stream of the file (None: an image folder)
    title: str = ""
    stated_frames: tuple[int, str] | None = None
    corrupt_packet: int | None = None

    @property
    def display_aspect(self) -> Fraction:
        """Width / height of the stored frame as shown."""
        return Fraction(self.width, self.height) * self.sample_aspect


def open_media(path: Path) -> av.container.InputContainer:
    """Open a stimulus' media file; close it with `with container:`."""
    if not path.exists():
        raise MediaError("file not found", path, f"'{path}' does not exist")
    if path.is_dir():
        raise MediaError("not a video", path, f"'{path}' is a folder")
    try:
        return av.open(str(path))
    except av.error.FFmpegError as exc:
        raise MediaError("not a video", path, f"'{path}' cannot be opened as a video ({exc})") from exc


def pick_stream(container: av.container.InputContainer, title: Eye | None, path: Path) -> av.VideoStream:
    """The video stream titled `title` ("left"/"right", case-insensitive), else by position (see the format)."""
    videos = list(container.streams.video)
    try:
        return videos[pick_eye_stream([str(stream.metadata.get("title", "")) for stream in videos], title)]
    except StimulusFormatError as exc:
        raise MediaError("missing eye stream" if videos else "not a video", path, f"'{path}' has {exc}") from exc


def open_stream(source: StreamSource) -> tuple[av.container.InputContainer, av.VideoStream]:
    """Open a video source's file and pick its stream (`pick_stream`); close it with `with container:`."""
    container = open_media(source.path)
    try:
        return container, pick_stream(container, source.title, source.path)
    except MediaError:
        container.close()
        raise


def probe_stream(source: StreamSource, *, count_frames: bool) -> StreamFacts:
    """The facts of one stored stream (see `StreamFacts`); counting its packets only when `count_frames`
    (an image folder's are its files). An image folder's size is its first picture's (`image_size`)."""
    if source.kind == "images":
        return _probe_images(source)
    container, stream = open_stream(source)
    with container:
        context = stream.codec_context
        pix_fmt = context.pix_fmt
        if pix_fmt is None or not context.width or not context.height:
            raise MediaError(
                "truncated", source.path, f"'{source.path}' holds no decodable frame of its {source.role} stream"
            )
        rate = stream.average_rate or stream.guessed_rate
        declared = round(container.duration / 1_000_000 * rate) if container.duration and rate else None
        packets, timing, corrupt = None, None, None
        if count_frames:
            packets, timing, corrupt = _count_packets(container, stream)
        sar = stream.sample_aspect_ratio or context.sample_aspect_ratio
        return StreamFacts(
            source=source,
            codec=str(context.name),
            pix_fmt=pix_fmt,
            width=int(context.width),
            height=int(context.height),
            rate=Fraction(rate) if rate else None,
            declared_frames=declared,
            header_frames=int(stream.frames) or None,
            packets=packets,
            timing=timing,
            colorspace=int(context.colorspace) if context.colorspace is not None else None,
            full_range=pix_fmt.startswith("yuvj") or context.color_range == 2,
            sample_aspect=Fraction(sar) if sar else Fraction(1),
            stream_index=list(container.streams.video).index(stream),
            title=str(stream.metadata.get("title", "")),
            stated_frames=_stated_frames(container, stream),
            corrupt_packet=corrupt,
        )


def _count_packets(
    container: av.container.InputContainer, stream: av.VideoStream
) -> tuple[int, FrameTiming, int | None]:
    """The stream's stored packets (a demux pass, no decoding), the intervals of their timestamps, and
    the first packet FFmpeg flags corrupt (None: none)."""
    count = 0
    corrupt: int | None = None
    stamps: list[int] = []
    for packet in container.demux(stream):
        if packet.size:
            if packet.is_corrupt and corrupt is None:
                corrupt = count
            count += 1
            if packet.pts is not None:
                stamps.append(packet.pts)
    return count, frame_timing(stamps, Fraction(stream.time_base or Fraction(1, 1000))), corrupt


def _stated_frames(container: av.container.InputContainer, stream: av.VideoStream) -> tuple[int, str] | None:
    """The frames `stream` should hold by what its file says, and where it says it (`StreamFacts`)."""
    if stream.frames:
        return int(stream.frames), "its header"
    rate = stream.average_rate or stream.guessed_rate
    if not rate:
        return None
    tag = next((str(v) for k, v in stream.metadata.items() if k.upper().startswith("DURATION")), None)
    if tag is not None:
        hours, _, rest = tag.partition(":")
        minutes, _, seconds = rest.partition(":")
        try:
            duration = (int(hours) * 60 + int(minutes)) * 60 + Fraction(seconds)
        except ValueError:
            duration = None
        if duration is not None:
            return round(duration * Fraction(rate)), f"its DURATION tag ({tag})"
    if container.duration and len(container.streams) == 1:
        return round(Fraction(container.duration, 1_000_000) * Fraction(rate)), "its duration"
    return None


def image_size(path: Path) -> tuple[int, int] | None:
    """The (width, height) of the picture in the image file `path` as OpenCV's IMREAD_COLOR decodes it:
    its first frame's, turned a quarter by an EXIF orientation that says so (FFmpeg reads it as the
    frame's rotation); None when FFmpeg cannot decode the file as a picture."""
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                return None
            frame = next(container.decode(video=0), None)
    except av.error.FFmpegError:
        return None
    if frame is None:
        return None
    quarter_turn = round(frame.rotation) % 180 == 90
    return (frame.height, frame.width) if quarter_turn else (frame.width, frame.height)


def _probe_images(source: StreamSource) -> StreamFacts:
    if not source.path.is_dir():
        raise MediaError("file not found", source.path, f"image folder '{source.path}' does not exist")
    files = tuple(list_image_frames(source.path))
    if not files:
        raise MediaError("not a video", source.path, f"image folder '{source.path}' holds no image files")
    size = image_size(files[0])
    if size is None:
        raise MediaError("not a video", files[0], f"'{files[0]}' is not an image FFmpeg can decode")
    width, height = size
    return StreamFacts(
        source=source, codec="images", pix_fmt="rgb24", width=width, height=height, rate=None,
        declared_frames=len(files), header_frames=len(files), packets=len(files), timing=None, colorspace=None,
        full_range=True, sample_aspect=Fraction(1), images=files,
    )  # fmt: skip


def movie_facts(path: Path) -> MovieFacts:
    """What `path` says about its stereo layout (`protocol.stimulus.detect`), read without decoding:
    its first video stream's StereoMode, size and sample aspect, and every video stream's title."""
    try:
        with av.open(str(path)) as container:
            videos = list(container.streams.video)
            if not videos:
                raise MediaError("not a video", path, f"movie '{path}': not a video: it has no video stream")
            first = videos[0]
            context = first.codec_context
            return MovieFacts(
                name=path.name,
                video_titles=tuple(str(stream.metadata.get("title", "")) for stream in videos),
                stereo_mode=first.metadata.get("stereo_mode"),
                width=int(context.width or 0) or 1,
                height=int(context.height or 0) or 1,
                sample_aspect=Fraction(first.sample_aspect_ratio or 1),
            )
    except av.error.FFmpegError as exc:
        raise MediaError("not a video", path, f"movie '{path}': not a video: FFmpeg cannot open it ({exc})") from exc


def native_planes(frame: av.VideoFrame) -> list[npt.NDArray[np.generic]]:
    """A decoded frame's planes in its native pixel format without line padding (views where unpadded).

    yuv4xxp: [Y (H, W), U (CH, CW), V (CH, CW)] (uint16 for the 10- and 12-bit forms); gray: [(H, W)];
    rgb24/bgr24: [(H, W, 3)] (rgb48le: uint16) (`protocol.stimulus.checksum.tight_planes`). Other pixel formats have no
    checksum definition: `StimulusFormatError`.
    """
    buffers = [(memoryview(plane), plane.line_size) for plane in frame.planes]
    return tight_planes(frame.format.name, frame.width, frame.height, buffers)
