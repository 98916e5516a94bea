"""Helpers for the stimulus-writer tests (seeded eye frames, an independent checksum reader), and the
test that the independent reader and the export code agree with each other.

`independent_digest` re-implements the checksum definitions of `protocol.stimulus` (xxh3-planes-v1, the
default, and sha256-planes-v1) from PyAV's
plane geometry (not from `protocol.stimulus.checksum` or `authoring.export.planes`), so the tests check the
written checksums against the definition rather than against the code that wrote them.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import av
import numpy as np
import pytest
import xxhash

from authoring.export import frame_planes
from protocol.stimulus import frame_digest

_RGB_FORMATS = {"rgb24", "bgr24"}


def eye_frames(count: int, width: int = 64, height: int = 48, *, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (height, width, 3), dtype=np.uint8) for _ in range(count)]


def independent_digest(frame: av.VideoFrame, algorithm: str = "xxh3-planes-v1") -> str:
    packed = frame.format.name in _RGB_FORMATS
    header = str(len(frame.planes))
    body = b""
    for plane in frame.planes:
        row_bytes = plane.width * (3 if packed else 1)
        data = bytes(plane)
        body += b"".join(data[r * plane.line_size : r * plane.line_size + row_bytes] for r in range(plane.height))
        header += f";uint8:{plane.height}x{plane.width}" + ("x3" if packed else "")
    hasher = xxhash.xxh3_128 if algorithm == "xxh3-planes-v1" else hashlib.sha256
    return hasher(header.encode() + b"\n" + body).hexdigest()[:16]


def decode(path: Path, index: int = 0) -> list[av.VideoFrame]:
    with av.open(str(path)) as container:
        return list(container.decode(container.streams.video[index]))


def decode_rgb(path: Path, index: int = 0) -> list[np.ndarray]:
    return [frame.to_ndarray(format="rgb24") for frame in decode(path, index)]


def close(got: np.ndarray, want: np.ndarray, atol: int = 3) -> bool:
    """Equal within the rounding of an 8-bit RGB -> YUV 4:4:4 -> RGB round trip."""
    return got.shape == want.shape and int(np.abs(got.astype(int) - want.astype(int)).max()) <= atol


@pytest.mark.parametrize("algorithm", ["xxh3-planes-v1", "sha256-planes-v1"])
@pytest.mark.parametrize(("pix_fmt", "width", "height"), [("yuv420p", 50, 48), ("yuv444p", 30, 20), ("rgb24", 7, 5)])
def test_independent_digest_agrees_with_the_export_code(pix_fmt: str, width: int, height: int, algorithm: str) -> None:
    rgb = eye_frames(1, width, height, seed=9)[0]
    frame = av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(format=pix_fmt)
    assert independent_digest(frame, algorithm) == frame_digest(frame_planes(frame), algorithm)
    other = av.VideoFrame.from_ndarray(255 - rgb, format="rgb24").reformat(format=pix_fmt)
    assert independent_digest(other) != independent_digest(frame)
