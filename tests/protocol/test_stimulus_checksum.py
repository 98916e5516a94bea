"""Frame checksums (xxh3-planes-v1, sha256-planes-v1): the definition, plane shapes, and mismatch reports."""

from __future__ import annotations

import hashlib
from fractions import Fraction

import numpy as np
import pytest
import xxhash

from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    ChecksumMismatch,
    ChecksumMismatchError,
    Checksums,
    Layout,
    Manifest,
    Media,
    find_mismatch,
    frame_digest,
    image_digest,
    plane_header,
    plane_shapes,
    verify_checksums,
)

RNG = np.random.default_rng(20261213)


def yuv420(width: int, height: int) -> list[np.ndarray]:
    shapes = [(height, width), ((height + 1) // 2, (width + 1) // 2), ((height + 1) // 2, (width + 1) // 2)]
    return [RNG.integers(0, 256, shape, dtype=np.uint8) for shape in shapes]


def test_digest_follows_the_written_definition() -> None:
    planes = yuv420(64, 48)
    header = b"3;uint8:48x64;uint8:24x32;uint8:24x32\n"
    assert plane_header(planes) == header
    body = header + b"".join(p.tobytes() for p in planes)
    assert frame_digest(planes) == xxhash.xxh3_128(body).hexdigest()[:16]  # the default for new manifests
    assert frame_digest(planes, "xxh3-planes-v1") == xxhash.xxh3_128(body).hexdigest()[:16]
    assert frame_digest(planes, "sha256-planes-v1") == hashlib.sha256(body).hexdigest()[:16]
    with pytest.raises(
        StimulusFormatError, match="checksum algorithm 'md5': expected one of xxh3-planes-v1, sha256-planes-v1"
    ):
        frame_digest(planes, "md5")
    rgb = RNG.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    assert image_digest(rgb) == xxhash.xxh3_128(b"1;uint8:48x64x3\n" + rgb.tobytes()).hexdigest()[:16]
    assert (
        image_digest(rgb, "sha256-planes-v1") == hashlib.sha256(b"1;uint8:48x64x3\n" + rgb.tobytes()).hexdigest()[:16]
    )


def test_digest_ignores_line_padding_but_not_shape() -> None:
    padded = RNG.integers(0, 256, (48, 96), dtype=np.uint8)
    view = padded[:, :64]  # a decoder plane with 32 bytes of padding per line
    tight = np.ascontiguousarray(view)
    assert frame_digest([view]) == frame_digest([tight])
    assert frame_digest([tight.reshape(64, 48)]) != frame_digest([tight])  # same bytes, other shape
    changed = tight.copy()
    changed[47, 63] ^= 1
    assert frame_digest([changed]) != frame_digest([tight])


def test_plane_order_matters() -> None:
    y, u, v = yuv420(16, 16)
    assert frame_digest([y, u, v]) != frame_digest([y, v, u])


def test_uint16_planes_hash_little_endian() -> None:
    little = RNG.integers(0, 1024, (8, 8)).astype("<u2")
    big = little.astype(">u2")
    assert frame_digest([big]) == frame_digest([little])
    expected = hashlib.sha256(b"1;uint16:8x8\n" + little.tobytes()).hexdigest()[:16]
    assert frame_digest([little], "sha256-planes-v1") == expected
    assert frame_digest([big]) == xxhash.xxh3_128(b"1;uint16:8x8\n" + little.tobytes()).hexdigest()[:16]


@pytest.mark.parametrize(
    ("pix_fmt", "shapes"),
    [
        ("yuv420p", ((47, 65), (24, 33), (24, 33))),
        ("yuvj420p", ((47, 65), (24, 33), (24, 33))),
        ("yuv422p", ((47, 65), (47, 33), (47, 33))),
        ("yuv444p", ((47, 65), (47, 65), (47, 65))),
        ("gray", ((47, 65),)),
        ("rgb24", ((47, 65, 3),)),
        ("bgr24", ((47, 65, 3),)),
    ],
)
def test_plane_shapes(pix_fmt: str, shapes: tuple[tuple[int, ...], ...]) -> None:
    assert plane_shapes(pix_fmt, 65, 47) == shapes


def test_refuses_formats_without_a_definition() -> None:
    with pytest.raises(
        StimulusFormatError, match=r"pixel format 'nv12' has no checksum definition: expected one of .*yuv420p"
    ):
        plane_shapes("nv12", 64, 48)
    with pytest.raises(StimulusFormatError, match="frame size 0x48: expected a positive width and height"):
        plane_shapes("yuv420p", 0, 48)


def test_refuses_bad_planes() -> None:
    with pytest.raises(StimulusFormatError, match="plane 0 has dtype 'float32': expected one of uint8, uint16"):
        frame_digest([np.zeros((4, 4), np.float32)])
    with pytest.raises(StimulusFormatError, match=r"plane 1 has shape \(4,\)"):
        frame_digest([np.zeros((4, 4), np.uint8), np.zeros(4, np.uint8)])
    with pytest.raises(StimulusFormatError, match="0 planes"):
        frame_digest([])
    with pytest.raises(StimulusFormatError, match=r"shape \(4, 4\) and dtype uint8: expected an \(H, W, 3\) uint8"):
        image_digest(np.zeros((4, 4), np.uint8))


DIGESTS = ["0000000000000000", "1111111111111111", "2222222222222222"]


def test_find_mismatch_names_the_first_bad_frame() -> None:
    assert find_mismatch("left", DIGESTS, DIGESTS) is None
    bad = [DIGESTS[0], "ffffffffffffffff", "eeeeeeeeeeeeeeee"]
    assert find_mismatch("left", bad, DIGESTS) == ChecksumMismatch(
        stream="left", frame_index=1, expected=DIGESTS[1], computed=bad[1], expected_count=3, computed_count=3
    )
    short = find_mismatch("frames", DIGESTS[:2], DIGESTS)
    assert short is not None and (short.frame_index, short.computed, short.expected) == (2, None, DIGESTS[2])
    assert "has 2 frames but the manifest lists 3 checksums; first missing frame is 2" in short.describe()
    long = find_mismatch("right", [*DIGESTS, DIGESTS[0]], DIGESTS)
    assert long is not None and long.frame_index == 3 and long.expected is None
    assert "first extra frame is 3" in long.describe()


def manifest_with(streams: dict[str, tuple[str, ...]]) -> Manifest:
    return Manifest(
        id="clip",
        media=Media(file="clip.mkv"),
        layout=Layout(kind="separate"),
        frame_rate=Fraction(25),
        frame_count=3,
        eye_size=(64, 48),
        display_aspect=Fraction(4, 3),
        color_matrix="bt601",
        color_range="full",
        codec="mjpeg",
        checksums=Checksums(algorithm="sha256-planes-v1", streams=streams),
    )


def test_verify_checksums_raises_naming_stream_and_frame() -> None:
    manifest = manifest_with({"left": tuple(DIGESTS), "right": tuple(DIGESTS)})
    verify_checksums(manifest, {"left": DIGESTS, "right": DIGESTS}, source="clip.stim.toml")
    bad = [*DIGESTS[:2], "abababababababab"]
    with pytest.raises(ChecksumMismatchError) as info:
        verify_checksums(manifest, {"left": DIGESTS, "right": bad}, source="clip.stim.toml")
    assert str(info.value) == (
        "stimulus 'clip.stim.toml': checksum mismatch: stream 'right' frame 2: checksum abababababababab "
        "but the manifest lists 2222222222222222"
    )
    assert info.value.mismatch.stream == "right" and info.value.mismatch.frame_index == 2
    with pytest.raises(StimulusFormatError, match="no digests computed for stream 'right'"):
        verify_checksums(manifest, {"left": DIGESTS})


def test_verify_without_checksums_checks_nothing() -> None:
    manifest = manifest_with({})
    without = Manifest(**{**{f: getattr(manifest, f) for f in Manifest.__dataclass_fields__}, "checksums": None})
    verify_checksums(without, {})
    with pytest.raises(StimulusFormatError, match="no digests computed for stream 'left'"):
        verify_checksums(manifest_with({"left": tuple(DIGESTS), "right": tuple(DIGESTS)}), {})
