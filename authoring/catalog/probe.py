"""Probe a foreign stimulus' media without decoding: codec, stored frame size, rate and frame count.

A foreign catalog entry (a movie without a manifest) may leave its frame rate, frame count and eye
size out; `authoring catalog list` fills them in from the first stored stream, cheaply:

- a video: the container's stream header (codec, width, height, average rate) and, only when asked, the
  frame count from the header or else by counting the stream's packets (a demux pass, no decoding);
- an image folder: the number of frame files and the size of the first (the one image decoded); no rate.

`eye_geometry` turns a stored stream's size, sample aspect, rate and count into one eye's, by the layout
(side-by-side halves the width, frame-sequential halves the rate and the count, ...). The files are read by
the format's reader, `protocol.stimulus.media`.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from authoring.errors import CatalogError
from protocol.errors import StimulusFormatError
from protocol.stimulus import Layout, Media, StreamSource, probe_stream, stream_sources

__all__ = ["EyeGeometry", "MediaProbe", "eye_geometry", "probe_media"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MediaProbe:
    """What the first stored stream of a stimulus says about itself.

    `rate` is stored frames per second (None for image folders, or a file that does not say);
    `stream_frames` the stored frames of that stream (None when not counted).
    """

    codec: str
    stored_size: tuple[int, int]
    rate: Fraction | None
    stream_frames: int | None
    sample_aspect: Fraction = Fraction(1)  # a stored pixel's shown width / height (the container's, else the codec's)


@dataclass(frozen=True, slots=True, kw_only=True)
class EyeGeometry:
    """One eye's picture size, frame rate and frame count, as a layout makes them from a stored stream."""

    eye_size: tuple[int, int]
    frame_rate: Fraction | None
    frame_count: int | None
    display_aspect: Fraction | None = None


def probe_media(base_dir: Path, layout: Layout, media: Media, *, count_frames: bool) -> MediaProbe:
    """Probe the first stored stream of `layout` + `media` (paths relative to `base_dir`)."""
    return _probe(stream_sources(base_dir, layout, media)[0], count_frames=count_frames)


def eye_geometry(layout: Layout, probe: MediaProbe) -> EyeGeometry:
    """Per-eye size, rate and count of a probed stored stream (the inverse of the layout's packing)."""
    width, height = probe.stored_size
    rate, count = probe.rate, probe.stream_frames
    # a field-multiplexed frame's fields are each shown at the whole frame's aspect (the presenter's rule)
    shown = Fraction(width, height) * probe.sample_aspect
    if layout.kind == "side-by-side":
        width //= 2
    elif layout.kind in ("top-bottom", "row-interleaved"):
        height //= 2
    elif layout.kind == "frame-sequential":
        rate = None if rate is None else rate / 2
        count = None if count is None else count // 2
    if layout.kind != "row-interleaved":
        shown = Fraction(width, height) * probe.sample_aspect
    return EyeGeometry(eye_size=(width, height), frame_rate=rate, frame_count=count, display_aspect=shown)


def _probe(source: StreamSource, *, count_frames: bool) -> MediaProbe:
    try:
        facts = probe_stream(source, count_frames=count_frames and source.kind != "images")
    except StimulusFormatError as exc:
        raise CatalogError(f"probing {exc}") from exc
    if source.kind == "images":
        suffix = facts.images[0].suffix.lower().lstrip(".")
        return MediaProbe(
            codec=suffix, stored_size=(facts.width, facts.height), rate=None, stream_frames=len(facts.images)
        )
    frames = (facts.header_frames or facts.packets) if count_frames else None
    return MediaProbe(
        codec=facts.codec,
        stored_size=(facts.width, facts.height),
        rate=facts.rate,
        stream_frames=frames,
        sample_aspect=facts.sample_aspect,
    )
