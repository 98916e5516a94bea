"""Probe a foreign stimulus' media without decoding: codec, stored frame size, rate and frame count.

A foreign catalog entry (a movie without a manifest) may leave its frame rate, frame count and eye
size out; `authoring catalog list` fills them in from the first stored stream, cheaply:

- a video: the container's stream header (codec, width, height, average rate) and, only when asked, the
  frame count from the header or else by counting the stream's packets (a demux pass, no decoding);
- an image folder: the number of frame files and the size of the first (the one image decoded); no rate.

`eye_geometry` turns a stored stream's size, sample aspect, rate and count into one eye's, by the layout (side-by-side
halves the width, frame-sequential halves the rate and the count, ...). The files are opened by `authoring.export.planes`.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from authoring.errors import CatalogError
from authoring.export import image_rgb, open_video_stream
from protocol.stimulus import Layout, Media, StreamSource, list_image_frames, stream_sources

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
    source = stream_sources(base_dir, layout, media)[0]
    if source.kind == "images":
        return _probe_images(source)
    return _probe_video(source, count_frames=count_frames)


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


def _probe_video(source: StreamSource, *, count_frames: bool) -> MediaProbe:
    container, stream = open_video_stream(source)
    with container:
        context = stream.codec_context
        if not context.width or not context.height:
            raise CatalogError(
                f"probing '{source.path}': its {source.role} stream has no frame size (a truncated file?)"
            )
        rate = stream.average_rate or stream.guessed_rate
        frames: int | None = None
        if count_frames:
            frames = stream.frames or sum(1 for packet in container.demux(stream) if packet.size)
        return MediaProbe(
            codec=str(context.name),
            stored_size=(int(context.width), int(context.height)),
            rate=Fraction(rate) if rate else None,
            stream_frames=frames,
            sample_aspect=Fraction(stream.sample_aspect_ratio or 1),
        )


def _probe_images(source: StreamSource) -> MediaProbe:
    files = list_image_frames(source.path)
    if not files:
        raise CatalogError(f"probing image folder '{source.path}': it holds no image files")
    height, width = image_rgb(files[0]).shape[:2]
    suffix = files[0].suffix.lower().lstrip(".")
    return MediaProbe(codec=suffix, stored_size=(int(width), int(height)), rate=None, stream_frames=len(files))
