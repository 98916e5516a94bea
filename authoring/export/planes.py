"""Decode side of the frame checksum: tight plane arrays of decoded frames, and per-stream digests.

`frame_planes` and `pick_video_stream` are the shared reader's (`protocol.stimulus.media`) planes and
stream choice with authoring's `ExportError`; `image_rgb` reads an image-folder frame as the definition
says. `stream_digests` / `stimulus_digests` decode a written stimulus back and return the digests its
manifest lists, opening the files as the presenter does (`protocol.stimulus.open_stream`).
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
    native_planes,
    open_stream,
    pick_stream,
    stream_sources,
)

STRICT_DECODING = "crccheck+explode"

__all__ = [
    "frame_planes",
    "image_rgb",
    "pick_video_stream",
    "stimulus_digests",
    "stream_digests",
]


def frame_planes(frame: av.VideoFrame) -> list[npt.NDArray[np.generic]]:
    """`protocol.stimulus.native_planes` (the planes the checksum is defined over), refusing with `ExportError`.

    yuv4xxp: [Y (H, W), U (CH, CW), V (CH, CW)] (uint16 for the 10- and 12-bit forms); gray: [(H, W)];
    rgb24/bgr24: [(H, W, 3)]. Other pixel formats have no checksum definition.
    """
    try:
        return native_planes(frame)
    except StimulusFormatError as exc:
        raise ExportError(str(exc)) from exc


def image_rgb(path: Path) -> npt.NDArray[np.uint8]:
    """An image file decoded as the checksum definition says: 8-bit (H, W, 3) in R, G, B order."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ExportError(f"image '{path}' cannot be decoded by OpenCV")
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def pick_video_stream(container: av.container.InputContainer, title: Eye | None, path: Path) -> av.VideoStream:
    """`protocol.stimulus.pick_stream` (titled `title`, else by position), refusing with `ExportError`."""
    try:
        return pick_stream(container, title, path)
    except StimulusFormatError as exc:
        raise ExportError(str(exc)) from exc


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
    try:
        container, stream = open_stream(source)
    except StimulusFormatError as exc:
        raise ExportError(str(exc)) from exc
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
