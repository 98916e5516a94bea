"""The values a rig key takes: the option names (as `Literal`s and their tuples), and the specs of
numbers, sizes, colours, monitors, endpoints and key files that `presenter.rig.schema` declares its
keys with (the schema layer's `protocol.schema.specs`, with the rig's wording of what is allowed).
"""

from __future__ import annotations

from typing import Literal, get_args

from protocol.schema import Bool, Check, Choice, Float, Int, IntOrText, Maybe, Text, TupleOf

__all__ = [
    "ANAGLYPHS",
    "BOOL",
    "CLOCK_KINDS",
    "CORNERS",
    "CURVE_MODES",
    "DISPLAY_KINDS",
    "DUAL_PROJECTOR_KINDS",
    "ENDPOINT",
    "KEY_FILE",
    "MONITORS",
    "OFFSET_PX",
    "OUTPUT_MODES",
    "QUAD_BUFFER_KINDS",
    "RGB",
    "ROW_PARITIES",
    "SIZE_PX",
    "SYNC_KINDS",
    "AnaglyphKind",
    "ClockKind",
    "Corner",
    "CurveMode",
    "DisplayKind",
    "DualProjectorKind",
    "Monitor",
    "OutputMode",
    "QuadBufferKind",
    "RowParity",
    "SyncKind",
    "number",
    "one_of",
    "whole",
]

OutputMode = Literal[
    "quad-buffer",
    "dual-projector",
    "side-by-side",
    "top-bottom",
    "row-interleaved",
    "column-interleaved",
    "checkerboard",
    "anaglyph",
    "frame-sequential",
    "mono-left",
    "mono-right",
]
QuadBufferKind = Literal["native", "emulated"]  # a real stereo visual, or two framebuffers
DualProjectorKind = Literal["two-windows", "spanning"]  # one window per projector, or one split in halves
RowParity = Literal["even", "odd"]  # which screen rows (0 = top) carry the left eye
AnaglyphKind = Literal[  # the glasses' filters (left first); "-dubois": Dubois' least-squares matrices
    "dubois", "red-cyan", "green-magenta", "green-magenta-dubois", "amber-blue", "amber-blue-dubois"
]  # fmt: skip
DisplayKind = Literal["offscreen", "window", "fullscreen"]
# frame-sequential: what tells the shutter glasses' emitter which eye a refresh is for. line: the
# bottom sync_size_px rows, white for the left eye's refreshes and black for the right's; patch: a
# square of sync_size_px in sync_corner, the same (for an emitter driven by a photodiode)
SyncKind = Literal["none", "line", "patch"]
Corner = Literal["tl", "tr", "bl", "br"]
ClockKind = Literal["virtual", "paced", "swap"]
CurveMode = Literal["auto", "on", "off"]  # auto: on when an endpoint binds anything but loopback
Monitor = int | str  # an index into the monitor list, or a monitor's name

OUTPUT_MODES: tuple[OutputMode, ...] = get_args(OutputMode)
QUAD_BUFFER_KINDS: tuple[QuadBufferKind, ...] = get_args(QuadBufferKind)
DUAL_PROJECTOR_KINDS: tuple[DualProjectorKind, ...] = get_args(DualProjectorKind)
ROW_PARITIES: tuple[RowParity, ...] = get_args(RowParity)
ANAGLYPHS: tuple[AnaglyphKind, ...] = get_args(AnaglyphKind)
DISPLAY_KINDS: tuple[DisplayKind, ...] = get_args(DisplayKind)
CORNERS: tuple[Corner, ...] = get_args(Corner)
CLOCK_KINDS: tuple[ClockKind, ...] = get_args(ClockKind)
CURVE_MODES: tuple[CurveMode, ...] = get_args(CurveMode)
SYNC_KINDS: tuple[SyncKind, ...] = get_args(SyncKind)

_MAX_PX = 16384  # the largest framebuffer GL drivers give (llvmpipe: 16384)


def number(lo: float, hi: float, *, lo_open: bool = False) -> Float:
    """A number key from `lo` (excluded where `lo_open`) to `hi`."""
    bound = "<" if lo_open else "<="
    return Float(lo, hi, lo_open=lo_open, rule=f"a number, {lo:g} {bound} {{key}} <= {hi:g}")


def whole(lo: int, hi: int) -> Int:
    """A whole-number key from `lo` to `hi`."""
    return Int(lo, hi, rule=f"a whole number, {lo} <= {{key}} <= {hi}")


def one_of(options: tuple[str, ...]) -> Choice:
    """A key naming one of `options`."""
    return Choice(options, quoted=False)


def _is_endpoint(value: str) -> bool:
    scheme, sep, rest = value.partition("://")
    if not sep or scheme not in ("tcp", "ipc", "inproc") or not rest:
        return False
    if scheme == "tcp":
        host, colon, port = rest.rpartition(":")
        return bool(colon and host and port.isdigit() and 1 <= int(port) <= 65535)
    return True


BOOL = Bool()
RGB = TupleOf(Float(0.0, 1.0), 3, min_items=3, rule="[red, green, blue], each 0..1")
SIZE_PX = Maybe(
    TupleOf(Int(1, _MAX_PX), 2, min_items=2, rule=f"[width, height], whole pixels 1..{_MAX_PX}"), says_null=False
)
OFFSET_PX = TupleOf(
    Float(-_MAX_PX, _MAX_PX), 2, min_items=2, rule=f"[x, y] in pixels (+x right, +y up), each within +-{_MAX_PX}"
)
MONITORS = TupleOf(
    IntOrText(Int(0, 1024), Text(1, 256)), 2,
    rule="a list of one or two monitors, each a name (string) or an index (0, 1, ...)",
)  # fmt: skip
ENDPOINT = Check(Text(1, 1024), _is_endpoint, "tcp://HOST:PORT (port 1..65535), ipc://PATH or inproc://NAME")
KEY_FILE = Maybe(Text(1, 4096, rule="a non-empty string"), says_null=False)
