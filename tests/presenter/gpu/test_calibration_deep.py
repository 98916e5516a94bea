"""The display calibration on deep movies as FFmpeg writes them, in every output mode: 12-bit 4:4:4
full-range BT.709 and 10-bit 4:2:0 limited-range BT.601 FFV1 files (two streams, written by FFmpeg's
libraries through PyAV), decoded by the presenter, both eyes mirrored (the left left-right, the right
top-bottom), every colour correction and the crosstalk on, eyes straight and swapped. Each buffer is
read back and compared, to 1 code, with the formula computed in numpy (calibration_reference.py)
from the planes written, converted by the H.273 equations (full range: code / (2^n - 1))."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import av
import cv2
import numpy as np
import pytest

from authoring.export import write_stimulus
from presenter.gpu.screen_regions import eye_regions
from presenter.gpu.settings import OUTPUT_MODES, CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media import open_stimulus, spec_from_manifest, spec_from_path
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import load_rig
from tests.presenter.gpu.calibration_reference import CORRECTIONS, OTHER, expected_buffers, shown, write_rig

SIZE = (64, 48)
# pix_fmt -> (bits, chroma shift, matrix, range, the stream's AVColorSpace tag)
FORMATS: dict[str, tuple[int, int, str, str, int]] = {
    "yuv444p12le": (12, 0, "bt709", "full", 1),
    "yuv420p10le": (10, 1, "bt601", "limited", 6),
    "rgb48le": (16, 0, "bt601", "full", 2),  # one packed RGB plane; the matrix and colour space unused
}
MIRRORS: dict[str, dict[str, bool]] = {"left": {"mirror_h": True}, "right": {"mirror_v": True}}
Planes = tuple[np.ndarray, ...]


def _planes(rng: np.random.Generator, pix_fmt: str, width: int, height: int) -> Planes:
    """Random codes over the range's legal levels (limited: luma 16-235, chroma 16-240, times 2^(n-8))."""
    bits, shift, _, color_range, _ = FORMATS[pix_fmt]
    k = 1 << (bits - 8)
    (y_low, y_high), (c_low, c_high) = (
        ((0, (1 << bits) - 1),) * 2 if color_range == "full" else ((16 * k, 235 * k), (16 * k, 240 * k))
    )
    chroma = (height >> shift, width >> shift)
    y = rng.integers(y_low, y_high + 1, (height, width)).astype(np.uint16)
    u, v = (rng.integers(c_low, c_high + 1, chroma).astype(np.uint16) for _ in range(2))
    return y, u, v


def _h273(planes: Planes, pix_fmt: str) -> np.ndarray:
    """(H, W, 3) RGB in [0, 1] of 4:4:4 or 4:2:0 planes (chroma repeated: nearest filtering), by ITU-T
    H.273's equations for n-bit codes: limited (Y - 16k) / 219k, (C - 128k) / 224k with k = 2^(n-8);
    full Y / (2^n - 1), (C - 2^(n-1)) / (2^n - 1)."""
    bits, shift, matrix, color_range, _ = FORMATS[pix_fmt]
    up = np.ones((1 << shift, 1 << shift))
    y, u, v = planes[0].astype(float), np.kron(planes[1], up), np.kron(planes[2], up)
    if color_range == "full":
        top = (1 << bits) - 1.0
        luma, cb, cr = y / top, (u - (1 << (bits - 1))) / top, (v - (1 << (bits - 1))) / top
    else:
        k = float(1 << (bits - 8))
        luma, cb, cr = (y - 16 * k) / (219 * k), (u - 128 * k) / (224 * k), (v - 128 * k) / (224 * k)
    kr, kb = {"bt601": (0.299, 0.114), "bt709": (0.2126, 0.0722)}[matrix]
    r, b = luma + 2 * (1 - kr) * cr, luma + 2 * (1 - kb) * cb
    g = (luma - kr * r - kb * b) / (1 - kr - kb)
    return np.clip(np.stack([r, g, b], axis=-1), 0.0, 1.0)


def write_movie(path: Path, pix_fmt: str, planes: dict[str, Planes]) -> Path:
    """A Matroska file of two FFV1 streams titled 'left' and 'right', one frame each, tagged with the
    format's range and colour space as FFmpeg tags them."""
    _, _, _, color_range, colorspace = FORMATS[pix_fmt]
    height, width = planes["left"][0].shape[:2]
    with av.open(str(path), "w", format="matroska") as container:
        streams = []
        for eye in ("left", "right"):
            stream = container.add_stream("ffv1", rate=25)
            stream.width, stream.height, stream.pix_fmt = width, height, pix_fmt
            stream.codec_context.color_range = 2 if color_range == "full" else 1
            stream.codec_context.colorspace = colorspace
            stream.metadata["title"] = eye
            streams.append(stream)
        for stream, eye in zip(streams, ("left", "right"), strict=True):
            frame = av.VideoFrame(width, height, pix_fmt)
            for plane, codes in zip(frame.planes, planes[eye], strict=True):
                rows = codes.reshape(codes.shape[0], -1)  # a packed plane's samples side by side
                padded = np.zeros((plane.height, plane.line_size // 2), np.uint16)
                padded[:, : rows.shape[1]] = rows
                plane.update(padded.tobytes())
            frame.pts = 0
            container.mux(stream.encode(frame))
            container.mux(stream.encode(None))
    return path


def _mirrored(picture: np.ndarray, mirror: dict[str, bool]) -> np.ndarray:
    """What an eye's region shows of a picture filling it, texel for pixel, with its mirrors."""
    if mirror.get("mirror_h"):
        picture = picture[:, ::-1]
    if mirror.get("mirror_v"):
        picture = picture[::-1]
    return picture


def _codes_error(got: dict[str, np.ndarray], expected: dict[str, np.ndarray]) -> float:
    assert set(got) == set(expected)
    return max(float(np.abs(got[name].astype(float) - expected[name]).max()) for name in got)


def _settings(folder: Path, mode: str, *, swap: bool) -> tuple[CompositorSettings, dict[str, Any], tuple[int, int]]:
    """Every correction of the reference's "all", its crosstalk and the eyes' mirrors; and the size of
    each eye's region, which the stimulus fills texel for pixel."""
    eyes: dict[str, Any] = {eye: {**CORRECTIONS["all"][eye], **MIRRORS[eye]} for eye in ("left", "right")}
    settings = CompositorSettings.from_rig(load_rig(write_rig(folder, mode, SIZE, eyes, swap=swap)),
                                           texture_filter="nearest")  # fmt: skip
    _, _, width, height = eye_regions(settings)[0].rect.pixels()
    return settings, eyes, (width, height)


def _check(settings: CompositorSettings, eyes: dict[str, Any], folder: Path, got: dict[str, np.ndarray],
           values: dict[str, np.ndarray]) -> None:  # fmt: skip
    """`got` against the formula for stimulus values `values` (stimulus eye -> (H, W, 3) in [0, 1]);
    and, with both eyes, not against it with the other eye's picture unmirrored."""
    swap = settings.swap_eyes
    # display eye -> what its region shows (swapped: the other eye's stimulus), mirrored as it is
    v = {r.display_eye: _mirrored(values[OTHER[r.display_eye] if swap else r.display_eye], MIRRORS[r.display_eye])
         for r in eye_regions(settings)}  # fmt: skip
    both = len(v) == 2
    assert _codes_error(got, expected_buffers(settings, shown(v, eyes, folder, crosstalk=both))) <= 1
    if both:  # the comparison tells the other eye's picture as its region shows it from the unmirrored one
        unmirrored = {eye: {eye: v[eye], OTHER[eye]: values[eye if swap else OTHER[eye]]} for eye in v}
        wrong = {eye: shown(unmirrored[eye], eyes, folder, crosstalk=True)[eye] for eye in v}
        assert _codes_error(got, expected_buffers(settings, wrong)) > 2


@pytest.mark.gl
@pytest.mark.parametrize("swap", [False, True], ids=["straight", "swapped"])
@pytest.mark.parametrize("pix_fmt", ["yuv444p12le", "yuv420p10le"])
@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_a_deep_mirrored_movie_shows_the_formula(
    gl_ctx: object, tmp_path: Path, mode: str, pix_fmt: str, swap: bool
) -> None:
    settings, eyes, (width, height) = _settings(tmp_path, mode, swap=swap)
    rng = np.random.default_rng(29)
    planes = {eye: _planes(rng, pix_fmt, width, height) for eye in ("left", "right")}
    spec = spec_from_path(write_movie(tmp_path / f"deep-{pix_fmt}.mkv", pix_fmt, planes), layout="separate")
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        pixels = output.preload(open_stimulus(spec)).description.pixels
        bits, _, _, color_range, _ = FORMATS[pix_fmt]
        assert (pixels.bits, pixels.range) == (bits, color_range)
        output.render(StereoPlan.of(spec.stimulus_id, 0))
        got = output.read_all()
    _check(settings, eyes, tmp_path, got, {eye: _h273(planes[eye], pix_fmt) for eye in planes})


@pytest.mark.gl
@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_16_bit_pngs_are_shown_as_the_stimulus_format_decodes_them(gl_ctx: object, tmp_path: Path, mode: str) -> None:
    """Image folders of 16-bit PNGs written by OpenCV: the format decodes a picture to 8-bit RGB as
    OpenCV's IMREAD_COLOR does (protocol/stimulus/__init__.py), so the manifest's checksums of the
    8-bit frames hold and the calibration acts on those 8-bit values (the low byte below half a code)."""
    settings, eyes, (width, height) = _settings(tmp_path, mode, swap=True)
    rng = np.random.default_rng(16)
    frames = {eye: rng.integers(0, 256, (height, width, 3), dtype=np.uint8) for eye in ("left", "right")}
    write_stimulus(tmp_path, "deep-png", [frames["left"]], [frames["right"]], fps=25, layout="image-folders")
    for eye, frame in frames.items():
        path = tmp_path / f"deep-png-{eye}" / "000000.png"
        deep = frame.astype(np.uint16) * 256 + rng.integers(0, 128, frame.shape).astype(np.uint16)
        assert cv2.imwrite(str(path), np.ascontiguousarray(deep[..., ::-1]))
        assert cv2.imread(str(path), cv2.IMREAD_UNCHANGED).dtype == np.uint16
    spec = spec_from_manifest(tmp_path / "deep-png.stim.toml")
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(open_stimulus(spec))  # its checksums verified
        output.render(StereoPlan.of(spec.stimulus_id, 0))
        got = output.read_all()
    _check(settings, eyes, tmp_path, got, {eye: frame / 255.0 for eye, frame in frames.items()})


@pytest.mark.gl
@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_a_16_bit_rgb_movie_shows_the_formula_on_its_16_bit_samples(gl_ctx: object, tmp_path: Path, mode: str) -> None:
    """rgb48le FFV1 (two streams; FFV1 stores it as gbrp16le, which the decoder converts back) kept as
    16-bit RGB textures: its samples as code / 65535 (the formula on their 8-bit rounding is more
    than a code off in 9 of the 11 modes)."""
    settings, eyes, (width, height) = _settings(tmp_path, mode, swap=True)
    rng = np.random.default_rng(48)
    planes = {eye: (rng.integers(0, 65536, (height, width, 3)).astype(np.uint16),) for eye in ("left", "right")}
    spec = spec_from_path(write_movie(tmp_path / "rgb48.mkv", "rgb48le", planes), layout="separate")
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        pixels = output.preload(open_stimulus(spec)).description.pixels
        assert (pixels.kind, pixels.bits) == ("rgb", 16)
        output.render(StereoPlan.of(spec.stimulus_id, 0))
        got = output.read_all()
    _check(settings, eyes, tmp_path, got, {eye: rgb[0] / 65535.0 for eye, rgb in planes.items()})
