"""Frame checksums of stimulus files: pure functions over numpy arrays.

This module implements the checksums that `protocol.stimulus` defines (its module docstring is the
normative text; read it there). In short:

    header = "<n>" + ";<dtype>:<d0>x<d1>[x<d2>]" for each plane + "\\n"   (ASCII)
    digest = H(header + tight bytes of plane 0 + ... + plane n-1).hexdigest()[:16]

where H is XXH3-128 for `xxh3-planes-v1` (the default for new manifests: several times faster than
SHA-256, so verifying a load costs little) and SHA-256 for `sha256-planes-v1` (still read), and the
planes are in the decoder's native order (`plane_shapes` gives the shape of each plane for every
supported pixel format). `find_mismatch` and `verify_stream` compare computed digests with the ones a
manifest lists and name the stream and the first bad frame.
"""

from __future__ import annotations

import functools
import hashlib
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
import xxhash

from protocol.errors import StimulusFormatError

__all__ = [
    "CHECKSUM_ALGORITHM",
    "CHECKSUM_ALGORITHMS",
    "SHA256_ALGORITHM",
    "DIGEST_HEX_DIGITS",
    "PIXEL_FORMATS",
    "ChecksumMismatch",
    "ChecksumMismatchError",
    "check_algorithm",
    "find_mismatch",
    "frame_digest",
    "image_digest",
    "is_digest",
    "plane_dtype",
    "plane_header",
    "plane_shapes",
    "tight_planes",
    "verify_stream",
]

CHECKSUM_ALGORITHM = "xxh3-planes-v1"  # what new manifests get
SHA256_ALGORITHM = "sha256-planes-v1"
CHECKSUM_ALGORITHMS: tuple[str, ...] = (CHECKSUM_ALGORITHM, SHA256_ALGORITHM)
DIGEST_HEX_DIGITS = 16

_DIGEST_RE = re.compile(r"^[0-9a-f]{16}$")
_PLANE_DTYPES: dict[str, np.dtype[np.generic]] = {
    "uint8": np.dtype(np.uint8),
    "uint16": np.dtype("<u2"),
}
_HASHED_DTYPES = frozenset(_PLANE_DTYPES.values())  # planes hashed as they are when contiguous

# pixel format -> (horizontal chroma shift, vertical chroma shift) for the planar YUV formats
_YUV_SHIFTS: dict[str, tuple[int, int]] = {
    "yuv420p": (1, 1),
    "yuvj420p": (1, 1),
    "yuv422p": (1, 0),
    "yuvj422p": (1, 0),
    "yuv444p": (0, 0),
    "yuvj444p": (0, 0),
}
# high bit depth (10 and 12 bits in 16-bit little-endian samples): the same planes, uint16
_DEEP: dict[str, str] = {f"{base}{bits}le": base for base in ("yuv420p", "yuv422p", "yuv444p") for bits in ("10", "12")}
_PACKED: dict[str, int] = {"rgb24": 3, "bgr24": 3, "rgb48le": 3}  # rgb48le: 16-bit samples, uint16
PIXEL_FORMATS: tuple[str, ...] = tuple(sorted([*_YUV_SHIFTS, *_DEEP, *_PACKED, "gray"]))


def plane_dtype(pix_fmt: str) -> np.dtype[np.generic]:
    """The sample type of `pix_fmt`'s planes: uint8, or little-endian uint16 for the 10- and 12-bit
    YUV formats and rgb48le."""
    return _PLANE_DTYPES["uint16"] if pix_fmt in _DEEP or pix_fmt == "rgb48le" else _PLANE_DTYPES["uint8"]


def plane_shapes(pix_fmt: str, width: int, height: int) -> tuple[tuple[int, ...], ...]:
    """The numpy shape of every plane, in native order, of a decoded `pix_fmt` frame of width x height.

    yuv4xxp / yuvj4xxp (and their 10- and 12-bit `...p10le` / `...p12le` forms, uint16 samples):
    Y (H, W), U and V (ceil(H / 2^sy), ceil(W / 2^sx)); gray: (H, W);
    rgb24 / bgr24: one (H, W, 3) plane in the format's own byte order; rgb48le: the same of uint16
    samples. Raises for other formats.
    """
    if width < 1 or height < 1:
        raise StimulusFormatError(f"frame size {width}x{height}: expected a positive width and height")
    if pix_fmt in _YUV_SHIFTS or pix_fmt in _DEEP:
        sx, sy = _YUV_SHIFTS[_DEEP.get(pix_fmt, pix_fmt)]
        chroma = (-(-height >> sy), -(-width >> sx))
        return ((height, width), chroma, chroma)
    if pix_fmt in _PACKED:
        return ((height, width, _PACKED[pix_fmt]),)
    if pix_fmt == "gray":
        return ((height, width),)
    raise StimulusFormatError(
        f"pixel format {pix_fmt!r} has no checksum definition: expected one of {', '.join(PIXEL_FORMATS)}"
    )


def tight_planes(
    pix_fmt: str, width: int, height: int, buffers: Sequence[tuple[memoryview | bytes, int]]
) -> list[npt.NDArray[np.generic]]:
    """A decoded frame's planes as numpy arrays of the checksum's shapes, line padding removed.

    `buffers` are the decoder's planes in native order as (bytes, bytes per line). Unpadded planes come
    back as read-only views of the buffers, padded ones as copies. `StimulusFormatError` for a format
    without a definition or a buffer too small for its plane.
    """
    shapes = plane_shapes(pix_fmt, width, height)
    if len(shapes) != len(buffers):
        raise StimulusFormatError(f"{pix_fmt} frame has {len(buffers)} planes: expected {len(shapes)}")
    dtype = plane_dtype(pix_fmt)
    planes: list[npt.NDArray[np.generic]] = []
    for (buffer, line), shape in zip(buffers, shapes, strict=True):
        rows, row_bytes = shape[0], math.prod(shape[1:]) * dtype.itemsize
        data = np.frombuffer(buffer, dtype=np.uint8)
        if line < row_bytes or data.size < line * (rows - 1) + row_bytes:
            raise StimulusFormatError(f"{pix_fmt} plane of {data.size} bytes is too small for shape {shape}")
        if line == row_bytes:
            tight = data[: rows * row_bytes]
        else:
            padded = np.lib.stride_tricks.as_strided(data, shape=(rows, row_bytes), strides=(line, 1), writeable=False)
            tight = np.ascontiguousarray(padded).reshape(-1)
        planes.append(tight.view(dtype).reshape(shape))
    return planes


def plane_header(planes: Sequence[npt.NDArray[np.generic]]) -> bytes:
    """The ASCII header hashed before the plane bytes, e.g. b"3;uint8:48x64;uint8:24x32;uint8:24x32\\n"."""
    return _header(tuple((plane.dtype, plane.shape) for plane in planes))


@functools.lru_cache(maxsize=64)
def _header(planes: tuple[tuple[np.dtype[np.generic], tuple[int, ...]], ...]) -> bytes:
    # cached: every frame of a stream has the same header, and building it cost as much as hashing a frame
    if not planes:
        raise StimulusFormatError("frame checksum of 0 planes: expected at least one plane")
    parts = [str(len(planes))]
    for index, (dtype, shape) in enumerate(planes):
        name = dtype.name
        if name not in _PLANE_DTYPES:
            raise StimulusFormatError(
                f"frame checksum plane {index} has dtype {name!r}: expected one of {', '.join(_PLANE_DTYPES)}"
            )
        if len(shape) not in (2, 3) or 0 in shape:
            raise StimulusFormatError(
                f"frame checksum plane {index} has shape {shape}: expected 2 or 3 non-zero dimensions"
            )
        parts.append(f";{name}:{'x'.join(str(d) for d in shape)}")
    return ("".join(parts) + "\n").encode("ascii")


class _Hasher(Protocol):
    def update(self, data: bytes | memoryview, /) -> None: ...

    def hexdigest(self) -> str: ...


_HASHERS: dict[str, Callable[[bytes], _Hasher]] = {
    CHECKSUM_ALGORITHM: xxhash.xxh3_128,
    SHA256_ALGORITHM: hashlib.sha256,
}


def check_algorithm(algorithm: str) -> None:
    """Refuse an algorithm this reader does not know, naming the ones it does."""
    if algorithm not in _HASHERS:
        raise StimulusFormatError(f"checksum algorithm {algorithm!r}: expected one of {', '.join(CHECKSUM_ALGORITHMS)}")


def frame_digest(planes: Sequence[npt.NDArray[np.generic]], algorithm: str = CHECKSUM_ALGORITHM) -> str:
    """The checksum of one decoded frame: 16 lower-case hex digits (see the module docstring)."""
    check_algorithm(algorithm)
    hasher = _HASHERS[algorithm](plane_header(planes))
    for plane in planes:
        if plane.dtype not in _HASHED_DTYPES or not plane.flags.c_contiguous:
            plane = np.ascontiguousarray(plane, dtype=_PLANE_DTYPES[plane.dtype.name])
        hasher.update(plane.data)
    return hasher.hexdigest()[:DIGEST_HEX_DIGITS]


def image_digest(rgb: npt.NDArray[np.uint8], algorithm: str = CHECKSUM_ALGORITHM) -> str:
    """The checksum of one image-folder frame: its decoded (H, W, 3) uint8 RGB array as a single plane."""
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise StimulusFormatError(
            f"image frame of shape {rgb.shape} and dtype {rgb.dtype}: expected an (H, W, 3) uint8 RGB array"
        )
    return frame_digest([rgb], algorithm)


def is_digest(value: object) -> bool:
    """Whether `value` is a well-formed digest: a string of 16 lower-case hex digits."""
    return isinstance(value, str) and _DIGEST_RE.fullmatch(value) is not None


@dataclass(frozen=True, slots=True, kw_only=True)
class ChecksumMismatch:
    """The first disagreement between computed and expected digests of one stream.

    `frame_index` is the first frame whose digest differs, or where one list ends before the other
    (then `computed` or `expected` is None for the missing side).
    """

    stream: str
    frame_index: int
    expected: str | None
    computed: str | None
    expected_count: int
    computed_count: int

    def describe(self) -> str:
        if self.expected is None:
            return (
                f"stream {self.stream!r} has {self.computed_count} frames but the manifest lists "
                f"{self.expected_count} checksums; first extra frame is {self.frame_index}"
            )
        if self.computed is None:
            return (
                f"stream {self.stream!r} has {self.computed_count} frames but the manifest lists "
                f"{self.expected_count} checksums; first missing frame is {self.frame_index}"
            )
        return (
            f"stream {self.stream!r} frame {self.frame_index}: checksum {self.computed} "
            f"but the manifest lists {self.expected}"
        )


class ChecksumMismatchError(StimulusFormatError):
    """Decoded frames whose checksums disagree with the manifest; `.mismatch` says where."""

    def __init__(self, message: str, *, mismatch: ChecksumMismatch) -> None:
        super().__init__(message)
        self.mismatch = mismatch


def find_mismatch(stream: str, computed: Sequence[str], expected: Sequence[str]) -> ChecksumMismatch | None:
    """The first frame of `stream` whose computed digest differs from the expected one, or None."""
    for index, (got, want) in enumerate(zip(computed, expected, strict=False)):
        if got != want:
            return ChecksumMismatch(
                stream=stream,
                frame_index=index,
                expected=want,
                computed=got,
                expected_count=len(expected),
                computed_count=len(computed),
            )
    if len(computed) == len(expected):
        return None
    index = min(len(computed), len(expected))
    return ChecksumMismatch(
        stream=stream,
        frame_index=index,
        expected=expected[index] if index < len(expected) else None,
        computed=computed[index] if index < len(computed) else None,
        expected_count=len(expected),
        computed_count=len(computed),
    )


def verify_stream(stream: str, computed: Sequence[str], expected: Sequence[str], *, source: str = "") -> None:
    """Raise `ChecksumMismatchError` naming `source` (a file), the stream and the first bad frame."""
    mismatch = find_mismatch(stream, computed, expected)
    if mismatch is not None:
        where = f"stimulus {source!r}: " if source else ""
        raise ChecksumMismatchError(f"{where}checksum mismatch: {mismatch.describe()}", mismatch=mismatch)
