"""Probe a stimulus' media before decoding: streams, pixel format, sizes, counts -> a description.

`probe(spec)` opens every stored stream, picks the eye streams, checks what can be checked without
decoding (files exist and are videos, both eye streams present, sizes and pixel formats agree between
eyes and with the manifest, the pixel format is supported) and returns a `ProbedStimulus`: the
`StimulusDescription` the GPU allocates from plus what the decoder needs. Without a frame count from a
manifest or catalog the stored packets are counted (a demux pass, no decoding). The files are read by
the format's reader, `protocol.stimulus.media`; this module adds the presenter's checks, its words for
a refusal and the decode plan.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av

from presenter.errors import StimulusError
from presenter.media.frames import ColorMatrix, ColorRange, StimulusDescription
from presenter.media.layouts import SplitPlan, decode_format
from presenter.media.spec import StimulusSpec
from protocol.stimulus import (
    LAYOUT_OPTIONS,
    MediaError,
    StreamSource,
    default_color_matrix,
    open_stream,
    probe_stream,
)

__all__ = ["ProbedStimulus", "StreamProbe", "open_eye_stream", "probe"]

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


def open_eye_stream(source: StreamSource, where: str) -> tuple[av.container.InputContainer, av.VideoStream]:
    """`protocol.stimulus.open_stream` (the file, and the eye's stream in it), refusing as the presenter
    does: a `StimulusError` naming `where`. Close it with `with container:`."""
    try:
        return open_stream(source)
    except MediaError as exc:
        raise _refusal(exc, where) from exc


def _refusal(exc: MediaError, where: str) -> StimulusError:
    """The shared reader's refusal in the presenter's words: what is wrong first, then the file."""
    if exc.kind == "not a video" and isinstance(exc.__cause__, av.error.FFmpegError):
        return StimulusError(f"{where}: not a video: '{exc.path}' cannot be opened by FFmpeg ({exc.__cause__})")
    fix = (
        f"; if the file holds both eyes in one stream, pass {LAYOUT_OPTIONS}"
        if exc.kind == "missing eye stream"
        else ""
    )
    return StimulusError(f"{where}: {exc.kind}: {exc}{fix}")


def _probe(source: StreamSource, spec: StimulusSpec, count: bool) -> StreamProbe:
    where = spec.where
    try:
        facts = probe_stream(source, count_frames=count)
    except MediaError as exc:
        raise _refusal(exc, where) from exc
    if facts.timing is not None and facts.timing.variable:  # a foreign movie's rate must be constant
        raise StimulusError(f"{where}: {facts.timing.refusal(str(source.path), facts.rate)}")
    if source.kind == "images":
        pixels = "rgb24"
    else:
        pixels = decode_format(facts.pix_fmt, spec.layout, facts.width, facts.height, where=where, to_8bit=spec.to_8bit)
    return StreamProbe(
        source=source,
        codec=facts.codec,
        pix_fmt=facts.pix_fmt,
        decode_format=pixels,
        width=facts.width,
        height=facts.height,
        rate=facts.rate,
        declared_frames=facts.declared_frames,
        packets=facts.packets,
        colorspace=facts.colorspace,
        full_range=facts.full_range,
        display_aspect=facts.display_aspect,
        images=facts.images,
        stream_index=facts.stream_index,
        title=facts.title,
    )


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
    streams = tuple(_probe(source, spec, count) for source in spec.sources)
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
