"""Decode side of the frame checksum: tight plane arrays of decoded frames, and per-stream digests.

`frame_planes` turns a decoded `av.VideoFrame` into the planes that `protocol.stimulus` defines the
checksum over (native pixel format, line padding removed); `image_rgb` reads an image-folder frame as
the definition says. `stream_digests` / `stimulus_digests` decode a written stimulus back and return
the digests its manifest lists. The presenter has its own reader, written against the definition.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import av
import av.logging
import cv2
import numpy as np
import numpy.typing as npt

from authoring.export.errors import ExportError
from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    CHECKSUM_ALGORITHM,
    Eye,
    Layout,
    Media,
    StreamSource,
    frame_digest,
    image_digest,
    list_image_frames,
    pick_eye_stream,
    stream_sources,
    tight_planes,
)

STRICT_DECODING = "crccheck+explode"

__all__ = [
    "frame_planes",
    "image_rgb",
    "open_video_stream",
    "pick_video_stream",
    "stimulus_digests",
    "stream_digests",
]


def frame_planes(frame: av.VideoFrame) -> list[npt.NDArray[np.generic]]:
    """The frame's planes in native order as arrays without line padding (`protocol.stimulus.tight_planes`).

    yuv4xxp: [Y (H, W), U (CH, CW), V (CH, CW)] (uint16 for the 10- and 12-bit forms); gray: [(H, W)];
    rgb24/bgr24: [(H, W, 3)]. Other pixel formats have no checksum definition: `ExportError`.
    """
    try:
        buffers = [(memoryview(plane), plane.line_size) for plane in frame.planes]
        return tight_planes(frame.format.name, frame.width, frame.height, buffers)
    except StimulusFormatError as exc:
        raise ExportError(str(exc)) from exc


def image_rgb(path: Path) -> npt.NDArray[np.uint8]:
    """An image file decoded as the checksum definition says: 8-bit (H, W, 3) in R, G, B order."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ExportError(f"image '{path}' cannot be decoded by OpenCV")
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def pick_video_stream(container: av.container.InputContainer, title: Eye | None, path: Path) -> av.VideoStream:
    """The video stream titled `title` ("left"/"right"; case-insensitive), else by position (see the format)."""
    videos = list(container.streams.video)
    try:
        return videos[pick_eye_stream([str(stream.metadata.get("title", "")) for stream in videos], title)]
    except StimulusFormatError as exc:
        raise ExportError(f"'{path}' has {exc}") from exc


def open_video_stream(source: StreamSource) -> tuple[av.container.InputContainer, av.VideoStream]:
    """Open a video source's file and pick its stream (`pick_video_stream`); close it with `with container:`.

    A file FFmpeg cannot open (missing, not a video) is an `ExportError` naming it.
    """
    try:
        container = av.open(str(source.path))
    except av.error.FFmpegError as exc:
        raise ExportError(f"'{source.path}' cannot be opened as a video ({exc})") from exc
    try:
        return container, pick_video_stream(container, source.title, source.path)
    except ExportError:
        container.close()
        raise


def stream_digests(
    source: StreamSource, *, algorithm: str = CHECKSUM_ALGORITHM, on_frame: Callable[[], None] | None = None
) -> list[str]:
    """Decode one stored stream (video or image folder) and return one digest per frame, in order.

    `algorithm` is the checksum's (`protocol.stimulus`: the default for new manifests, or a manifest's).
    `on_frame` is called after each frame (a progress bar's update). The decoder stops at the first error
    it detects (FFmpeg's `err_detect` crccheck+explode: a damaged M-JPEG or H.264 packet is an error,
    not a frame drawn from garbage, and so is an FFV1 slice whose CRC fails, which FFmpeg only logs; an
    FFV1 version 1 file has no CRCs, so bytes overwritten in it decode unnoticed): a file FFmpeg cannot open or decode is an `ExportError` naming the
    file, the stream and the frame that failed; a file cut short decodes fewer frames without an error,
    which the caller sees in the count.
    """
    tick = on_frame or _no_progress
    if source.kind == "images":
        digests = []
        for path in list_image_frames(source.path):
            digests.append(image_digest(image_rgb(path), algorithm))
            tick()
        return digests
    container, stream = open_video_stream(source)
    with container, _decoder_errors(stream.codec_context.name) as errors:
        # FFV1 is decoded a frame at a time, so that the error lines while decoding one are that frame's.
        stream.thread_type = "SLICE" if errors is not None else "AUTO"
        stream.codec_context.options = {"err_detect": STRICT_DECODING}
        digests = []
        try:
            for frame in container.decode(stream):
                if errors:
                    raise ExportError(_corrupt(source, len(digests), " ".join(m.strip() for _, _, m in errors)))
                digests.append(frame_digest(frame_planes(frame), algorithm))
                tick()
        except av.error.FFmpegError as exc:
            raise ExportError(_corrupt(source, len(digests), str(exc))) from exc
        return digests


def _corrupt(source: StreamSource, frame: int, said: str) -> str:
    return (
        f"'{source.path}' stream {source.role!r}: frame {frame} does not decode, a corrupt packet "
        f"(FFmpeg: {said}); " + (f"frames 0..{frame - 1} decode" if frame else "no frame decodes")
    )


@contextmanager
def _decoder_errors(codec: str) -> Iterator[list[tuple[int, str, str]] | None]:
    """FFmpeg's error lines while an FFV1 stream decodes (None for other codecs, whose errors raise).

    FFV1 version 3 checks each slice's CRC under err_detect crccheck, but a mismatch is only logged
    ("slice CRC mismatch"): the decoder hides the slice behind the previous frame's and returns the frame,
    explode or not. So the log is captured (PyAV's level raised to ERROR for the decode, then put back).
    """
    if codec != "ffv1":
        yield None
        return
    previous = av.logging.get_level()
    av.logging.set_level(av.logging.ERROR)
    try:
        with av.logging.Capture(local=False) as logs:
            yield logs
    finally:
        av.logging.set_level(previous)


def stimulus_digests(
    base_dir: Path,
    layout: Layout,
    media: Media,
    *,
    algorithm: str = CHECKSUM_ALGORITHM,
    on_frame: Callable[[], None] | None = None,
) -> dict[str, list[str]]:
    """Role -> digests of every stored stream of a stimulus whose media paths are relative to `base_dir`.

    `on_frame` is called after every decoded frame of every stream (see `stream_digests`).
    """
    return {
        source.role: stream_digests(source, algorithm=algorithm, on_frame=on_frame)
        for source in stream_sources(base_dir, layout, media)
    }


def _no_progress() -> None:
    pass
