"""The values that describe a stimulus wherever it is named: in the manifest, the catalog and the
wire's messages (`load`'s eye layout, `stimulus.loaded`, `status`).

Which eyes there are (`Eye`, `EYES`), how a stimulus stores them (`LayoutKind`, `LAYOUTS`; the rows
of a row-interleaved one, `RowParity`), the stimulus id's spec (`STIMULUS_ID`: usable as a file name
stem) and the format's limits on frame rate, frame count and an eye's picture. They sit on the schema
layer so that `protocol.wire` and `protocol.stimulus` both build on them without the wire depending
on the file model; `protocol.stimulus` (its docstring) defines what they mean.
"""

from __future__ import annotations

from typing import Literal

from protocol.schema.specs import Text

__all__ = [
    "EYES",
    "LAYOUTS",
    "MAX_EYE_SIDE",
    "MAX_FPS",
    "MAX_FRAME_COUNT",
    "ROW_PARITIES",
    "STIMULUS_ID",
    "Eye",
    "LayoutKind",
    "RowParity",
]

LayoutKind = Literal["separate", "side-by-side", "top-bottom", "row-interleaved", "frame-sequential", "image-folders"]
LAYOUTS: tuple[LayoutKind, ...] = (
    "separate",
    "side-by-side",
    "top-bottom",
    "row-interleaved",
    "frame-sequential",
    "image-folders",
)
RowParity = Literal["even", "odd"]
ROW_PARITIES: tuple[RowParity, ...] = ("even", "odd")
Eye = Literal["left", "right"]
EYES: tuple[Eye, Eye] = ("left", "right")

MAX_FPS = 1000
MAX_FRAME_COUNT = 10_000_000
MAX_EYE_SIDE = 16384  # one eye's picture must fit one GPU texture
ID_ALLOWED = "an id of 1-128 letters, digits, '.', '_' or '-' starting with a letter or digit"
STIMULUS_ID = Text(1, 128, pattern=r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}", rule=ID_ALLOWED)
