"""Stored frames -> eye frames: which pixel formats the presenter takes, and how each layout splits.

Pure numpy over decoded planes (see `presenter.media.frames` for the plane shapes). Pixel formats:

    native YUV   yuv420p yuvj420p yuv422p yuvj422p yuv444p yuvj444p   kept as Y/U/V planes
    native RGB   rgb24 bgr24 gray                                      one (H, W, 3) RGB plane
    deep RGB     rgb48le: one (H, W, 3) plane of 16-bit samples (a 16-bit texture); bgr48le, rgb48be,
                 bgr48be, gbrp16le, gbrp10le, gbrp12le, rgba64le, bgra64le converted to it; with
                 `to_8bit`, rgb24
    converted    nv12 nv21 -> yuv420p; yuv440p yuv411p yuv410p -> yuv444p (j: yuvj444p);
                 rgba bgra argb abgr rgb0 bgr0 0rgb 0bgr gbrp pal8 -> rgb24 (alpha dropped);
    deep YUV     yuv420p10le yuv422p10le yuv444p10le and 12le: kept as 16-bit planes (the GPU holds 16
                 bits per sample); with `to_8bit` converted to the 8-bit form, dithered by swscale
                 (half the memory); p010le p016le and big-endian forms are converted to the 10-bit le form

Anything else (YUV with alpha, ...) is refused. A deep stimulus's checksums are over its
16-bit planes, as decoded. The split itself
is the format's own reading rule, `protocol.stimulus.split.split_stored`, shared with authoring's movie
reader. Splitting a 4:2:0 or 4:2:2 stored frame keeps the planes when the split falls on chroma
boundaries; otherwise the stream is decoded as 4:4:4 first (`decode_format`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from presenter.errors import StimulusError
from presenter.media.frames import ColorMatrix, ColorRange, Eye, PlaneFormat
from protocol.stimulus import LAYOUT_OPTIONS, Layout, split_stored

__all__ = [
    "CONVERTED_FORMATS",
    "NATIVE_RGB_FORMATS",
    "NATIVE_YUV_FORMATS",
    "SplitPlan",
    "decode_format",
    "gpu_planes",
]

# pixel format -> (horizontal, vertical) chroma shift
NATIVE_YUV_FORMATS: dict[str, tuple[int, int]] = {
    "yuv420p": (1, 1), "yuvj420p": (1, 1), "yuv422p": (1, 0), "yuvj422p": (1, 0), "yuv444p": (0, 0), "yuvj444p": (0, 0),
}  # fmt: skip
NATIVE_RGB_FORMATS: tuple[str, ...] = ("rgb24", "bgr24", "gray")
DEEP_RGB_FORMAT = "rgb48le"
_DEEP_RGB_SOURCES = ("bgr48le", "rgb48be", "bgr48be", "gbrp16le", "gbrp10le", "gbrp12le", "rgba64le", "bgra64le")
CONVERTED_FORMATS: dict[str, str] = {
    **dict.fromkeys(_DEEP_RGB_SOURCES, DEEP_RGB_FORMAT),
    "nv12": "yuv420p", "nv21": "yuv420p",
    "yuv440p": "yuv444p", "yuvj440p": "yuvj444p", "yuv411p": "yuv444p", "yuv410p": "yuv444p",
    "rgba": "rgb24", "bgra": "rgb24", "argb": "rgb24", "abgr": "rgb24", "rgb0": "rgb24", "bgr0": "rgb24",
    "0rgb": "rgb24", "0bgr": "rgb24", "gbrp": "rgb24", "pal8": "rgb24",
    "yuv420p10be": "yuv420p10le", "yuv422p10be": "yuv422p10le", "yuv444p10be": "yuv444p10le",
    "p010le": "yuv420p10le", "p016le": "yuv420p10le", "nv16": "yuv422p", "nv24": "yuv444p",
}  # fmt: skip
# 10- and 12-bit YUV: (shifts, bits, its 8-bit form)
DEEP_YUV_FORMATS: dict[str, tuple[tuple[int, int], int, str]] = {
    f"{base}{bits}le": (NATIVE_YUV_FORMATS[base], bits, base)
    for base in ("yuv420p", "yuv422p", "yuv444p") for bits in (10, 12)
}  # fmt: skip
Planes = tuple[np.ndarray, ...]


def _supported() -> str:
    return ", ".join([*NATIVE_YUV_FORMATS, *NATIVE_RGB_FORMATS, DEEP_RGB_FORMAT, *CONVERTED_FORMATS])


def _shifts(pix_fmt: str) -> tuple[int, int]:
    return DEEP_YUV_FORMATS[pix_fmt][0] if pix_fmt in DEEP_YUV_FORMATS else NATIVE_YUV_FORMATS[pix_fmt]


def sample_bits(pix_fmt: str) -> int:
    """Bits per sample of a decode format: 8, 10 / 12 for the deep YUV forms, 16 for deep RGB."""
    if pix_fmt == DEEP_RGB_FORMAT:
        return 16
    return DEEP_YUV_FORMATS[pix_fmt][1] if pix_fmt in DEEP_YUV_FORMATS else 8


def _aligned(layout: Layout, pix_fmt: str, width: int, height: int) -> bool:
    sx, sy = _shifts(pix_fmt)
    if layout.kind == "side-by-side":
        return (width // 2) % (1 << sx) == 0
    if layout.kind == "top-bottom":
        return (height // 2) % (1 << sy) == 0
    return True


def decode_format(pix_fmt: str, layout: Layout, width: int, height: int, *, where: str, to_8bit: bool = False) -> str:
    """The pixel format frames of a stored stream are taken in (itself, or what it is converted to)."""
    if pix_fmt in NATIVE_RGB_FORMATS:
        return pix_fmt
    target = CONVERTED_FORMATS.get(pix_fmt, pix_fmt)
    if target == DEEP_RGB_FORMAT:
        return "rgb24" if to_8bit else target
    if target in DEEP_YUV_FORMATS:
        _, bits, eight = DEEP_YUV_FORMATS[target]
        if to_8bit:
            target = eight
        elif not _aligned(layout, target, width, height):
            return f"yuv444p{bits}le"
        else:
            return target
    if target not in NATIVE_YUV_FORMATS and target not in NATIVE_RGB_FORMATS:
        raise StimulusError(f"{where}: unsupported pixel format {pix_fmt!r}: expected one of {_supported()}")
    if target in NATIVE_YUV_FORMATS and not _aligned(layout, target, width, height):
        return "yuvj444p" if target.startswith("yuvj") else "yuv444p"
    return target


def gpu_planes(pix_fmt: str, native: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Native planes of a frame in `pix_fmt` (a decode format) as the GPU kind's planes."""
    if pix_fmt in NATIVE_YUV_FORMATS or pix_fmt in DEEP_YUV_FORMATS or pix_fmt in ("rgb24", DEEP_RGB_FORMAT):
        return tuple(native)
    if pix_fmt == "bgr24":
        return (np.ascontiguousarray(native[0][..., ::-1]),)
    if pix_fmt == "gray":
        return (np.repeat(native[0][..., None], 3, axis=2),)
    raise StimulusError(f"pixel format {pix_fmt!r} has no GPU planes: expected one of {_supported()}")


@dataclass(frozen=True, slots=True, kw_only=True)
class SplitPlan:
    """How the stored frames of a layout become eye frames (`swap_eyes` applied after splitting)."""

    layout: Layout
    pix_fmt: str  # the decode format
    swap_eyes: bool = False

    @property
    def kind(self) -> str:
        return "yuv" if self.pix_fmt in NATIVE_YUV_FORMATS or self.pix_fmt in DEEP_YUV_FORMATS else "rgb"

    def check_stored_size(self, width: int, height: int, *, where: str) -> None:
        kind = self.layout.kind
        if kind == "side-by-side" and width % 2:
            raise StimulusError(
                f"{where}: side-by-side frame {width}x{height}: the width must be even to split in halves; "
                f"if that is not its layout, pass {LAYOUT_OPTIONS}"
            )
        if kind in ("top-bottom", "row-interleaved") and height % 2:
            raise StimulusError(f"{where}: {kind} frame {width}x{height}: the height must be even to split; "
                                f"if that is not its layout, pass {LAYOUT_OPTIONS}")  # fmt: skip

    def eye_format(
        self, width: int, height: int, *, matrix: ColorMatrix = "bt601", color_range: ColorRange = "full"
    ) -> PlaneFormat:
        """The eye frames' format for stored frames of width x height."""
        kind = self.layout.kind
        eye_w = width // 2 if kind == "side-by-side" else width
        eye_h = height // 2 if kind in ("top-bottom", "row-interleaved") else height
        if self.kind == "rgb":
            return PlaneFormat(kind="rgb", width=eye_w, height=eye_h, bits=sample_bits(self.pix_fmt))
        sx, sy = _shifts(self.pix_fmt)
        chroma_w, chroma_h = -(-width >> sx), -(-height >> sy)
        if kind == "side-by-side":
            chroma_w //= 2
        if kind == "top-bottom" or (kind == "row-interleaved" and sy == 0):
            chroma_h //= 2
        return PlaneFormat(
            kind="yuv", width=eye_w, height=eye_h, chroma_width=chroma_w, chroma_height=chroma_h,
            matrix=matrix, range=color_range, bits=sample_bits(self.pix_fmt),
        )  # fmt: skip

    def split(self, role: str, stored_index: int, planes: Planes) -> list[tuple[Eye, int, Planes]]:
        """(eye, eye frame index, planes) for each eye frame in stored frame `stored_index` of `role`."""
        return split_stored(self.layout, swap_eyes=self.swap_eyes, role=role, stored_index=stored_index, planes=planes)
