"""Encoding eye frames with PyAV: codec settings, Matroska streams and RGB -> YUV conversion.

`Encoding` says codec, pixel format, colour matrix and range; `VideoTrack` is one open video stream
that takes RGB frames (H, W, 3) uint8 and converts them with the recorded matrix and range (so what the
manifest says is what the pixels are), tagging the stream's colour metadata and sample aspect ratio.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Literal

import av
import numpy as np
import numpy.typing as npt
from av.video.reformatter import ColorRange as AvColorRange
from av.video.reformatter import Colorspace, Interpolation

from authoring.export.errors import ExportError
from protocol.stimulus import ColorMatrix, ColorRange

__all__ = ["CODECS", "PIXEL_FORMATS", "Codec", "Encoding", "VideoTrack"]

log = logging.getLogger(__name__)

Codec = Literal["mjpeg", "ffv1", "h264"]
CODECS: tuple[Codec, ...] = ("mjpeg", "ffv1", "h264")
PIXEL_FORMATS: dict[Codec, tuple[str, ...]] = {
    "mjpeg": ("yuvj420p",),
    "h264": ("yuv420p",),
    "ffv1": ("yuv420p", "yuv444p"),
}
_ENCODER: dict[Codec, str] = {"mjpeg": "mjpeg", "ffv1": "ffv1", "h264": "libx264"}
# FFV1 version 3 with a CRC per slice, whatever FFmpeg's default: the checksum decoder then names a frame
# whose bytes were overwritten (version 1 has no CRCs; such bytes decode as other pixels).
_DEFAULT_OPTIONS: dict[Codec, dict[str, str]] = {
    "mjpeg": {},
    "ffv1": {"level": "3", "slicecrc": "1"},
    "h264": {"crf": "18", "preset": "medium"},
}
_AV_MATRIX = {"bt601": Colorspace.ITU601, "bt709": Colorspace.ITU709}
_AV_RANGE = {"full": AvColorRange.JPEG, "limited": AvColorRange.MPEG}
_INTERPOLATION = Interpolation.BILINEAR | Interpolation.ACCURATE_RND | Interpolation.BITEXACT


@dataclass(frozen=True, slots=True, kw_only=True)
class Encoding:
    """How eye frames are encoded. None picks the codec's default.

    pix_fmt: yuvj420p (mjpeg, always full range), yuv420p (h264; ffv1's default) or yuv444p (ffv1).
    color_range: full for mjpeg, limited otherwise. options: encoder options (h264: crf 18, preset medium;
    ffv1: level 3, slicecrc 1, version 3 with slice CRCs).
    """

    codec: Codec = "mjpeg"
    pix_fmt: str | None = None
    color_matrix: ColorMatrix = "bt601"
    color_range: ColorRange | None = None
    options: Mapping[str, str] = field(default_factory=dict)

    def resolved(self) -> Encoding:
        """The same encoding with defaults filled in, validated."""
        if self.codec not in CODECS:
            raise ExportError(f"codec {self.codec!r}: expected one of {', '.join(CODECS)}")
        pix_fmt = self.pix_fmt or PIXEL_FORMATS[self.codec][0]
        if pix_fmt not in PIXEL_FORMATS[self.codec]:
            allowed = ", ".join(PIXEL_FORMATS[self.codec])
            raise ExportError(f"pixel format {pix_fmt!r} for codec {self.codec!r}: expected {allowed}")
        if self.color_matrix not in _AV_MATRIX:
            raise ExportError(f"color_matrix {self.color_matrix!r}: expected one of {', '.join(_AV_MATRIX)}")
        default_range: ColorRange = "full" if self.codec == "mjpeg" else "limited"
        color_range = self.color_range or default_range
        if color_range not in _AV_RANGE:
            raise ExportError(f"color_range {color_range!r}: expected one of {', '.join(_AV_RANGE)}")
        if self.codec == "mjpeg" and color_range != "full":
            raise ExportError("color_range 'limited' for codec 'mjpeg': M-JPEG (yuvj420p) is always full range")
        options = {**_DEFAULT_OPTIONS[self.codec], **self.options}
        return Encoding(
            codec=self.codec, pix_fmt=pix_fmt, color_matrix=self.color_matrix, color_range=color_range, options=options
        )


class VideoTrack:
    """One video stream of an open output container, fed RGB frames at a fixed rate."""

    def __init__(
        self,
        container: av.container.OutputContainer,
        *,
        encoding: Encoding,
        rate: Fraction,
        size: tuple[int, int],
        sample_aspect: Fraction,
        metadata: Mapping[str, str],
    ) -> None:
        enc = encoding.resolved()
        self._pix_fmt = str(enc.pix_fmt)
        self._matrix = _AV_MATRIX[enc.color_matrix]
        self._range = _AV_RANGE[enc.color_range or "full"]
        width, height = size
        if enc.codec == "h264" and (width % 2 or height % 2):
            raise ExportError(f"frame size {width}x{height} for codec 'h264': expected an even width and height")
        stream = container.add_stream(_ENCODER[enc.codec], rate=rate, options=dict(enc.options))
        if not isinstance(stream, av.VideoStream):
            raise ExportError(f"encoder {_ENCODER[enc.codec]!r} did not make a video stream")
        stream.width, stream.height, stream.pix_fmt = width, height, self._pix_fmt
        for key, value in metadata.items():
            stream.metadata[key] = value
        context = stream.codec_context
        context.colorspace = self._matrix
        context.color_range = self._range
        context.sample_aspect_ratio = sample_aspect
        self._stream = stream
        self._container = container
        self._size = size
        self.frames = 0

    def write(self, rgb: npt.NDArray[np.uint8]) -> None:
        if rgb.shape != (self._size[1], self._size[0], 3):
            raise ExportError(f"stored frame of shape {rgb.shape}: expected {(self._size[1], self._size[0], 3)}")
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24").reformat(
            format=self._pix_fmt,
            dst_colorspace=self._matrix,
            dst_color_range=self._range,
            interpolation=_INTERPOLATION,
        )
        frame.pts = self.frames
        self._container.mux(self._stream.encode(frame))
        self.frames += 1

    def flush(self) -> None:
        self._container.mux(self._stream.encode(None))
