"""Probe a stimulus' media before decoding: streams, pixel format, sizes, counts -> a description.

`probe(spec)` opens every stored stream, picks the eye streams, checks what can be checked without
decoding (files exist and are videos, both eye streams present, sizes and pixel formats agree between
eyes and with the manifest, the pixel format is supported) and returns a `ProbedStimulus`: the
`StimulusDescription` the GPU allocates from plus what the decoder needs. Without a frame count from a
manifest or catalog the stored packets are counted (a demux pass, no decoding).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import cv2

from presenter.errors import StimulusError
from presenter.media.frames import ColorMatrix, ColorRange, StimulusDescription
from presenter.media.layouts import SplitPlan, decode_format
from presenter.media.spec import StimulusSpec
from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    LAYOUT_OPTIONS,
    StreamSource,
    default_color_matrix,
    frame_timing,
    list_image_frames,
    pick_eye_stream,
)

__all__ = ["ProbedStimulus", "StreamProbe", "open_container", "pick_stream", "probe"]

log = logging.getLogger(__name__)

_DEFAULT_IMAGE_FPS = Fraction(25)


@dataclass(frozen=True, slots=True, kw_only=True)
class StreamProbe:
    """One stored stream as found in its file (or image folder)."""

    source: StreamSource
    codec: str
    pix_fmt: str
    decode_format: str
    width: int
    height: int
    rate: Fraction | None
    declared_frames: int | None  # from the container's duration: what an untruncated file holds
    packets: int | None
    colorspace: int | None  # the stream's AVColorSpace tag (protocol.stimulus.detect.default_color_matrix)
    full_range: bool
    display_aspect: Fraction
    images: tuple[Path, ...] = ()
    stream_index: int | None = None  # which video stream of the file (None: an image folder)
    title: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class ProbedStimulus:
    """A spec with its media probed: the description to allocate, and the plan to decode it."""

    spec: StimulusSpec
    description: StimulusDescription
    streams: tuple[StreamProbe, ...]
    split: SplitPlan
    stream_frames: int  # stored frames expected in each stream


def open_container(path: Path, where: str) -> av.container.InputContainer:
    if not path.exists():
        raise StimulusError(f"{where}: file not found: '{path}'")
    if path.is_dir():
        raise StimulusError(f"{where}: not a video: '{path}' is a folder")
    try:
        return av.open(str(path))
    except av.error.FFmpegError as exc:
        raise StimulusError(f"{where}: not a video: '{path}' cannot be opened by FFmpeg ({exc})") from exc


def pick_stream(container: av.container.InputContainer, source: StreamSource, where: str) -> av.VideoStream:
    """The eye's stream: titled like the eye, else (no titles) the first/second video stream."""
    videos = list(container.streams.video)
    try:
        return videos[pick_eye_stream([str(stream.metadata.get("title", "")) for stream in videos], source.title)]
    except StimulusFormatError as exc:
        problem = "not a video" if not videos else "missing eye stream"
        fix = "" if not videos else f"; if the file holds both eyes in one stream, pass {LAYOUT_OPTIONS}"
        raise StimulusError(f"{where}: {problem}: '{source.path}' has {exc}{fix}") from exc


def _probe_video(source: StreamSource, spec: StimulusSpec, count: bool) -> StreamProbe:
    where = spec.where
    with open_container(source.path, where) as container:
        stream = pick_stream(container, source, where)
        context = stream.codec_context
        pix_fmt = context.pix_fmt
        if pix_fmt is None or not context.width or not context.height:
            raise StimulusError(
                f"{where}: truncated: '{source.path}' holds no decodable frame of its {source.role} stream"
            )
        rate = stream.average_rate or stream.guessed_rate
        declared = None
        if container.duration and rate:
            declared = round(container.duration / 1_000_000 * rate)
        packets = None
        if count:  # a foreign movie: count its frames and check that their rate is constant
            stamps = [packet.pts for packet in container.demux(stream) if packet.size and packet.pts is not None]
            packets = len(stamps)
            timing = frame_timing(stamps, Fraction(stream.time_base or Fraction(1, 1000)))
            if timing.variable:
                raise StimulusError(f"{where}: {timing.refusal(str(source.path), Fraction(rate) if rate else None)}")
        sar = stream.sample_aspect_ratio or Fraction(1)
        return StreamProbe(
            source=source,
            codec=context.name,
            pix_fmt=pix_fmt,
            decode_format=decode_format(
                pix_fmt, spec.layout, context.width, context.height, where=where, to_8bit=spec.to_8bit
            ),
            width=context.width,
            height=context.height,
            rate=Fraction(rate) if rate else None,
            declared_frames=declared,
            packets=packets,
            colorspace=int(context.colorspace) if context.colorspace is not None else None,
            full_range=pix_fmt.startswith("yuvj") or context.color_range == 2,
            display_aspect=Fraction(context.width, context.height) * Fraction(sar),
            stream_index=list(container.streams.video).index(stream),
            title=str(stream.metadata.get("title", "")),
        )


def _probe_images(source: StreamSource, spec: StimulusSpec) -> StreamProbe:
    where = spec.where
    if not source.path.is_dir():
        raise StimulusError(f"{where}: file not found: image folder '{source.path}' does not exist")
    files = tuple(list_image_frames(source.path))
    if not files:
        raise StimulusError(f"{where}: not a video: image folder '{source.path}' holds no image files")
    first = cv2.imread(str(files[0]), cv2.IMREAD_COLOR)
    if first is None:
        raise StimulusError(f"{where}: not a video: '{files[0]}' is not an image OpenCV can read")
    height, width = first.shape[:2]
    return StreamProbe(
        source=source, codec="images", pix_fmt="rgb24", decode_format="rgb24", width=width, height=height,
        rate=None, declared_frames=len(files), packets=len(files), colorspace=None, full_range=True,
        display_aspect=Fraction(width, height), images=files,
    )  # fmt: skip


def _same_geometry(streams: tuple[StreamProbe, ...], where: str) -> None:
    if len(streams) < 2:
        return
    left, right = streams
    if (left.width, left.height) != (right.width, right.height):
        raise StimulusError(
            f"{where}: size mismatch between eyes: left {left.width}x{left.height}, right {right.width}x{right.height}"
        )
    if left.decode_format != right.decode_format:
        raise StimulusError(f"{where}: pixel format mismatch between eyes: left {left.pix_fmt}, right {right.pix_fmt}")


def _stream_frames(spec: StimulusSpec, streams: tuple[StreamProbe, ...]) -> int:
    per_stream = 2 if spec.layout.kind == "frame-sequential" else 1
    if spec.frame_count is not None:
        return spec.frame_count * per_stream
    counts = {stream.source.role: stream.packets or 0 for stream in streams}
    if len(set(counts.values())) > 1:
        shown = ", ".join(f"{role} {count}" for role, count in counts.items())
        raise StimulusError(f"{spec.where}: frame count mismatch between eyes: {shown} frames")
    count = next(iter(counts.values()))
    if count == 0 or count % per_stream:
        raise StimulusError(f"{spec.where}: frame count mismatch: {count} stored frames for layout {spec.layout.kind} "
                            f"(frame-sequential stores pairs of frames); if that is not its layout, pass {LAYOUT_OPTIONS}")  # fmt: skip
    return count


def probe(spec: StimulusSpec) -> ProbedStimulus:
    """Probe `spec`'s media (see the module docstring); StimulusError names the file and the problem."""
    count = spec.frame_count is None
    streams = tuple(
        _probe_images(source, spec) if source.kind == "images" else _probe_video(source, spec, count)
        for source in spec.sources
    )
    where = spec.where
    _same_geometry(streams, where)
    first = streams[0]
    split = SplitPlan(layout=spec.layout, pix_fmt=first.decode_format, swap_eyes=spec.swap_eyes)
    split.check_stored_size(first.width, first.height, where=where)
    eye_height = split.eye_format(first.width, first.height).height
    matrix: ColorMatrix = spec.color_matrix or default_color_matrix(first.colorspace, eye_height)
    color_range: ColorRange = spec.color_range or ("full" if first.full_range else "limited")
    if split.kind == "rgb":
        color_range = "full"
    pixels = split.eye_format(first.width, first.height, matrix=matrix, color_range=color_range)
    if spec.eye_size is not None and spec.eye_size != (pixels.width, pixels.height):
        raise StimulusError(
            f"{where}: size mismatch: the media holds {pixels.width}x{pixels.height} per eye, "
            f"{spec.origin or 'the manifest'} says {spec.eye_size[0]}x{spec.eye_size[1]}"
        )
    stream_frames = _stream_frames(spec, streams)
    frame_sequential = spec.layout.kind == "frame-sequential"
    fps = spec.fps or (first.rate / 2 if frame_sequential and first.rate else first.rate)
    if fps is None:
        log.warning("%s: no frame rate in the manifest or media: assuming %s fps", where, _DEFAULT_IMAGE_FPS)
        fps = _DEFAULT_IMAGE_FPS
    if spec.display_aspect is not None:
        aspect = spec.display_aspect
    elif spec.layout.kind == "row-interleaved":
        aspect = first.display_aspect  # a field-multiplexed frame: each field is shown at the frame's aspect
    else:
        aspect = first.display_aspect * Fraction(pixels.width * first.height, first.width * pixels.height)
    description = StimulusDescription(
        stimulus_id=spec.stimulus_id,
        sources=tuple(dict.fromkeys(stream.source.path for stream in streams)),
        layout=spec.layout.kind,
        frame_count=stream_frames // 2 if frame_sequential else stream_frames,
        fps=float(fps),
        pixels=pixels,
        display_aspect=float(aspect),
        codec=spec.codec or first.codec,
        pixel_format=first.pix_fmt,
        swap_eyes=spec.swap_eyes,
        checksums=spec.checksums is not None,
    )
    return ProbedStimulus(spec=spec, description=description, streams=streams, split=split, stream_frames=stream_frames)
