"""Reading the stimulus format's layouts: which stored stream is which eye, and how stored frames split.

The one place the stimulus format's reading rules (`protocol.stimulus`) are code, shared by every
reader: the presenter's decoder (native planes for the GPU) and authoring's movie reader (RGB for
tracking and render backgrounds). Pure numpy; decoding the media is each reader's own business.

    index = pick_eye_stream(titles, "left")            # which video stream of a two-stream file
    for eye, eye_index, planes in split_stored(layout, swap_eyes=False, role="frames",
                                               stored_index=k, planes=(y, u, v)):
        ...

Planes are the decoded frame's planes, row 0 at the top: one (H, W, 3) RGB plane, or Y (H, W) with
U and V (CH, CW). Splitting keeps chroma planes whole where the layout's cut falls between chroma
samples; a row-interleaved 4:2:0 frame's chroma rows each cover one row of both eyes, so both eyes get
that same chroma plane at their own height (4:2:2 per eye): exactly what is stored.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from protocol.errors import StimulusFormatError
from protocol.stimulus.detect import eye_streams
from protocol.stimulus.model import Eye, Layout

__all__ = ["EyePlanes", "other_eye", "pick_eye_stream", "split_stored"]

Planes = tuple[npt.NDArray[np.uint8], ...]
EyePlanes = tuple[Eye, int, Planes]  # (eye, eye frame index, planes)
_OTHER: dict[Eye, Eye] = {"left": "right", "right": "left"}


def other_eye(eye: Eye) -> Eye:
    return _OTHER[eye]


def pick_eye_stream(titles: Sequence[str], eye: Eye | None) -> int:
    """The index (among the file's video streams) of `eye`'s stream, as the format reads it.

    `titles` are the video streams' `title` tags in index order ("" where a stream has none). `eye`
    None means the file's first video stream. Eye titles decide ("left", "Left eye", "L", ...; see
    `protocol.stimulus.detect.eye_streams`), else the first two video streams are left and right;
    an ambiguous pair raises `StimulusFormatError` listing the titles.
    """
    if not titles:
        raise StimulusFormatError("no video stream")
    if eye is None:
        return 0
    if eye not in ("left", "right"):
        raise StimulusFormatError(f"no video stream for {eye!r}: a stream is the 'left' or the 'right' eye's")
    left, right, _ = eye_streams(list(titles))
    return left if eye == "left" else right


def split_stored(layout: Layout, *, swap_eyes: bool, role: str, stored_index: int, planes: Planes) -> list[EyePlanes]:
    """The eye frames in stored frame `stored_index` of stream `role`, `swap_eyes` applied after splitting.

    separate / image-folders: the stream's own eye, same index; frame-sequential: `first_eye` on even
    stored frames, the other on odd ones, index `stored_index // 2`; side-by-side, top-bottom and
    row-interleaved: both eyes, same index (halves or alternate rows).
    """
    kind = layout.kind
    if kind in ("separate", "image-folders"):
        if role not in ("left", "right"):
            raise StimulusFormatError(f"layout {kind!r} has streams 'left' and 'right', not {role!r}")
        own: Eye = "left" if role == "left" else "right"
        pieces: list[EyePlanes] = [(own, stored_index, planes)]
    elif kind == "frame-sequential":
        first: Eye = layout.first_eye or "left"
        eye = first if stored_index % 2 == 0 else _OTHER[first]
        pieces = [(eye, stored_index // 2, planes)]
    else:
        left, right = _halves(layout, planes)
        pieces = [("left", stored_index, left), ("right", stored_index, right)]
    if swap_eyes:
        return [(_OTHER[eye], index, eye_planes) for eye, index, eye_planes in pieces]
    return pieces


def _halves(layout: Layout, planes: Planes) -> tuple[Planes, Planes]:
    kind = layout.kind
    if kind == "side-by-side":
        cut = [plane.shape[1] // 2 for plane in planes]
        return (
            tuple(np.ascontiguousarray(p[:, :c]) for p, c in zip(planes, cut, strict=True)),
            tuple(np.ascontiguousarray(p[:, c:]) for p, c in zip(planes, cut, strict=True)),
        )
    if kind == "top-bottom":
        cut = [plane.shape[0] // 2 for plane in planes]
        top = tuple(p[:c] for p, c in zip(planes, cut, strict=True))
        return top, tuple(p[c:] for p, c in zip(planes, cut, strict=True))
    if kind != "row-interleaved":
        raise StimulusFormatError(f"layout {kind!r} does not store both eyes in one frame")
    parity = 0 if layout.left_rows in (None, "even") else 1  # stored row r is the left eye's when r % 2 == parity
    luma_rows = planes[0].shape[0]

    def rows(plane: npt.NDArray[np.uint8], start: int) -> npt.NDArray[np.uint8]:
        if plane.shape[0] == luma_rows:
            return np.ascontiguousarray(plane[start::2])
        return plane  # 4:2:0 chroma: one row per row pair, shared by both eyes

    return tuple(rows(p, parity) for p in planes), tuple(rows(p, 1 - parity) for p in planes)
