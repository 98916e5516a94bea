"""Proving what each eye got: read back a presented image and decode the test-pattern tag of every eye.

The service reads back the buffers of sampled refreshes on the GL thread (`--verify-tags N`: every N-th
refresh of a trial) and hands a `TagSample` to the event-log writer thread, which decodes it with
`read_tags` and writes one row per displayed eye to `<session>_tags.tsv`. For each eye region of the
output mode (`presenter.gpu.screen_regions.eye_regions`) it crops the region, or for row-interleaved takes
that eye's rows, decodes the tag and compares it with what the plan said: the stimulus eye meant for
that displayed eye (the other one with `swap_eyes`) and the stimulus frame. Anaglyph mixes both eyes
in every pixel, but each eye's filter passes its own channels: the tag of the eye behind the red filter
is read from the red channel, the other from the green one (for red-cyan and Dubois alike, the other
eye's share of a channel is small, or negative and clamped, so black and white cells stay apart).
An eye with a geometry (`corners_px`, a mesh) is unwarped first: its region resampled to the picture
the geometry placed, as if it filled the region (`presenter.gpu.warp.picture_positions`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from presenter.gpu.colour import anaglyph_channels
from presenter.gpu.screen_regions import EyeRegion, eye_regions
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.warp import picture_positions
from presenter.media.frames import Eye
from protocol.errors import TagError
from protocol.testpattern import Tag, decode_tag

__all__ = ["TAG_COLUMNS", "TagReading", "TagSample", "read_tags"]

_OTHER: dict[Eye, Eye] = {"left": "right", "right": "left"}

TAG_COLUMNS = (
    "vsync",
    "trial_id",
    "frame",
    "surface",
    "display_eye",
    "expected_eye",
    "tag_eye",
    "tag_index",
    "mirrored_h",
    "mirrored_v",
    "ok",
    "error",
)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TagSample:
    """The buffers of one presented refresh, as planned: trial, stimulus frame (both eyes), vsync."""

    vsync: int
    trial_id: int | str | None
    frame: int
    images: Mapping[str, np.ndarray]
    settings: CompositorSettings


@dataclass(frozen=True, slots=True, kw_only=True)
class TagReading:
    """What one displayed eye showed, against what it should have shown."""

    vsync: int
    trial_id: int | str | None
    frame: int
    surface: str
    display_eye: Eye
    expected_eye: Eye
    tag_eye: Eye | None
    tag_index: int | None
    mirrored_h: bool | None
    mirrored_v: bool | None
    error: str

    @property
    def ok(self) -> bool:
        return self.tag_eye == self.expected_eye and self.tag_index == self.frame

    def row(self) -> tuple[object, ...]:
        return (
            self.vsync,
            self.trial_id,
            self.frame,
            self.surface,
            self.display_eye,
            self.expected_eye,
            self.tag_eye,
            self.tag_index,
            self.mirrored_h,
            self.mirrored_v,
            self.ok,
            self.error,
        )


def eye_image(settings: CompositorSettings, region: EyeRegion, image: np.ndarray) -> np.ndarray | str:
    """The pixels of one displayed eye in its surface's image, or why there are none to decode."""
    if settings.mode == "anaglyph":
        left_channel, right_channel = anaglyph_channels(settings.anaglyph)
        return np.ascontiguousarray(image[..., left_channel if region.display_eye == "left" else right_channel])
    if settings.mode == "row-interleaved":
        left_parity = 0 if settings.left_row_parity == "even" else 1
        parity = left_parity if region.display_eye == "left" else 1 - left_parity
        return image[parity::2]
    if settings.mode == "column-interleaved":
        left_parity = 0 if settings.left_column_parity == "even" else 1
        parity = left_parity if region.display_eye == "left" else 1 - left_parity
        return image[:, parity::2]
    if settings.mode == "checkerboard":  # each row's cells of the eye, rows shifted by one column in turn
        left_parity = 0 if settings.left_cell_parity == "even" else 1
        parity = left_parity if region.display_eye == "left" else 1 - left_parity
        width = image.shape[1] // 2
        return np.stack([image[row, (parity + row) % 2 :: 2][:width] for row in range(image.shape[0])])
    x, y, width, height = region.rect.pixels()
    crop = image[y : y + height, x : x + width]
    transform = settings.transform(region.display_eye)
    if transform.corners_px is None and transform.mesh is None:
        return crop
    map_x, map_y = picture_positions(transform.corners_px, transform.mesh, (width, height))
    return cv2.remap(crop, map_x - 0.5, map_y - 0.5, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def read_tags(sample: TagSample) -> list[TagReading]:
    """Decode every displayed eye of a sample (slow: numpy over whole images; run off the GL thread)."""
    readings = []
    for region in eye_regions(sample.settings):
        pixels = eye_image(sample.settings, region, sample.images[region.surface])
        if isinstance(pixels, str):
            readings.append(_reading(sample, region, error=pixels))
            continue
        try:
            readings.append(_reading(sample, region, tag=decode_tag(pixels)))
        except TagError as exc:
            readings.append(_reading(sample, region, error=str(exc)))
    return readings


def _reading(sample: TagSample, region: EyeRegion, *, tag: Tag | None = None, error: str = "") -> TagReading:
    expected = _OTHER[region.display_eye] if sample.settings.swap_eyes else region.display_eye
    return TagReading(
        vsync=sample.vsync,
        trial_id=sample.trial_id,
        frame=sample.frame,
        surface=region.surface,
        display_eye=region.display_eye,
        expected_eye=expected,
        tag_eye=None if tag is None else tag.eye,
        tag_index=None if tag is None else tag.index,
        mirrored_h=None if tag is None else tag.mirrored_h,
        mirrored_v=None if tag is None else tag.mirrored_v,
        error=error,
    )
