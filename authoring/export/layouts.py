"""Composing per-eye RGB frames into the stored frames of each single-stream layout (pure numpy).

The inverse of the splitting that `protocol.stimulus` defines: side-by-side puts the left eye in the
left half, top-bottom in the top half, row-interleaved puts the left eye's rows on the even (or odd)
stored rows, frame-sequential emits two stored frames per pair, `first_eye` first. Arrays are
(H, W, 3) uint8, row 0 at the top.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from authoring.export.errors import ExportError
from protocol.stimulus import Layout

__all__ = ["compose", "matroska_stereo_mode"]

Frame = npt.NDArray[np.uint8]


def compose(layout: Layout, left: Frame, right: Frame) -> list[Frame]:
    """The stored frame(s) of one stereo pair: one frame, or two for frame-sequential."""
    if layout.kind == "side-by-side":
        return [np.concatenate([left, right], axis=1)]
    if layout.kind == "top-bottom":
        return [np.concatenate([left, right], axis=0)]
    if layout.kind == "row-interleaved":
        height, width, channels = left.shape
        stored = np.empty((2 * height, width, channels), dtype=left.dtype)
        left_start = 0 if layout.left_rows == "even" else 1
        stored[left_start::2] = left
        stored[1 - left_start :: 2] = right
        return [stored]
    if layout.kind == "frame-sequential":
        return [left, right] if layout.first_eye == "left" else [right, left]
    raise ExportError(f"layout {layout.kind!r} stores the eyes in separate streams: nothing to compose")


def matroska_stereo_mode(layout: Layout, swap_eyes: bool) -> str | None:
    """The Matroska StereoMode (FFmpeg's `stereo_mode` tag) of a single-stream layout, eyes as shown."""
    if layout.kind == "side-by-side":
        return "right_left" if swap_eyes else "left_right"
    if layout.kind == "top-bottom":
        return "bottom_top" if swap_eyes else "top_bottom"
    if layout.kind == "row-interleaved":
        left_first = (layout.left_rows == "even") != swap_eyes
        return "row_interleaved_lr" if left_first else "row_interleaved_rl"
    if layout.kind == "frame-sequential":
        left_first = (layout.first_eye == "left") != swap_eyes
        return "block_lr" if left_first else "block_rl"
    return None
