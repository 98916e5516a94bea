"""The display calibration in every output mode: each buffer read back and compared with the rig keys'
formula computed in numpy (tests/presenter/gpu/calibration_reference.py), to 1 code; gamma, a measured
response, gain, matrix and crosstalk (with its floor) each alone and all together, both eyes, eyes
swapped, 8-bit RGB and 10-bit YUV (16-bit textures) stimuli."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from presenter.gpu.overlays import OverlayState, fixation_spot
from presenter.gpu.screen_regions import COMBINED_MODES, eye_regions
from presenter.gpu.settings import OUTPUT_MODES, CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource, PlaneFormat, StimulusDescription
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import load_rig, parse_rig, rig_to_dict
from tests.presenter.gpu.calibration_reference import CORRECTIONS, OTHER, expected_buffers, shown, write_rig

SIZE = (64, 48)


def _rgb8(rng: np.random.Generator, width: int, height: int) -> tuple[dict[str, np.ndarray], ArraySource]:
    frames = {eye: rng.integers(0, 256, (1, height, width, 3), dtype=np.uint8) for eye in ("left", "right")}
    source = ArraySource.from_rgb(frames["left"], frames["right"], stimulus_id=f"rgb8-{width}x{height}")
    return {eye: frame[0] / 255.0 for eye, frame in frames.items()}, source


def _textbook_bt601_limited_10bit(y: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    luma, cb, cr = (y - 64.0) / 876.0, (u - 512.0) / 896.0, (v - 512.0) / 896.0
    r, b = luma + 1.402 * cr, luma + 1.772 * cb
    g = (luma - 0.299 * r - 0.114 * b) / 0.587
    return np.clip(np.stack([r, g, b], axis=-1), 0.0, 1.0)


def _yuv10(rng: np.random.Generator, width: int, height: int) -> tuple[dict[str, np.ndarray], ArraySource]:
    values, planes = {}, {}
    for eye in ("left", "right"):
        y = rng.integers(64, 941, (height, width)).astype(np.uint16)
        u, v = (rng.integers(64, 961, (height // 2, width // 2)).astype(np.uint16) for _ in range(2))
        planes[eye] = [(y, u, v)]
        up = np.ones((2, 2))
        values[eye] = _textbook_bt601_limited_10bit(y.astype(float), np.kron(u, up), np.kron(v, up))
    pixels = PlaneFormat(kind="yuv", width=width, height=height, chroma_width=width // 2, chroma_height=height // 2,
                         matrix="bt601", range="limited", bits=10)  # fmt: skip
    description = StimulusDescription(
        stimulus_id=f"yuv10-{width}x{height}", sources=(), layout="separate", frame_count=1, fps=50.0,
        pixels=pixels, display_aspect=width / height, codec="rawvideo", pixel_format="yuv420p10le",
    )  # fmt: skip
    return values, ArraySource(description=description, left=planes["left"], right=planes["right"])


def _compare(gl_ctx: object, tmp_path: Path, mode: str, correction: str, kind: str, *, swap: bool) -> None:
    eyes = CORRECTIONS[correction]
    rig = load_rig(write_rig(tmp_path, mode, SIZE, eyes, swap=swap))
    settings = CompositorSettings.from_rig(rig, texture_filter="nearest")
    regions = eye_regions(settings)
    _, _, width, height = regions[0].rect.pixels()  # the stimulus fills every eye's region, texel for pixel
    stimulus, source = {"rgb8": _rgb8, "yuv10": _yuv10}[kind](np.random.default_rng(29), width, height)
    # display eye -> the stimulus values it shows (swap: the other eye's)
    v = {region.display_eye: stimulus[OTHER[region.display_eye] if swap else region.display_eye] for region in regions}
    expected = expected_buffers(settings, shown(v, eyes, tmp_path, crosstalk=len(v) == 2))
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(source)
        output.render(StereoPlan.of(source.description.stimulus_id, 0))
        got = output.read_all()
    assert set(got) == set(expected)
    for name, image in got.items():
        error = np.abs(image.astype(float) - expected[name])
        assert error.max() <= 1, (name, float(error.max()), np.argwhere(error > 1)[:3].tolist())


@pytest.mark.gl
@pytest.mark.parametrize("correction", list(CORRECTIONS))
@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_every_mode_shows_the_formula_for_8_bit_rgb(gl_ctx: object, tmp_path: Path, mode: str, correction: str) -> None:
    _compare(gl_ctx, tmp_path, mode, correction, "rgb8", swap=False)


@pytest.mark.gl
@pytest.mark.parametrize("correction", list(CORRECTIONS))
@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_every_mode_shows_the_formula_for_10_bit_yuv_with_eyes_swapped(
    gl_ctx: object, tmp_path: Path, mode: str, correction: str
) -> None:
    _compare(gl_ctx, tmp_path, mode, correction, "yuv10", swap=True)


def _without_calibration(rig_path: Path, mode: str) -> CompositorSettings:
    rig = load_rig(rig_path)
    data = rig_to_dict(rig)
    for eye in ("left", "right"):
        for key in ("colour", "crosstalk", "crosstalk_floor"):
            data["eyes"][eye].pop(key, None)
    return CompositorSettings.from_rig(parse_rig(data, source=rig.source).with_mode(mode), texture_filter="nearest")


@pytest.mark.gl
@pytest.mark.parametrize("correction", ["gain", "crosstalk", "alike", "all"])
@pytest.mark.parametrize(
    "mode",
    [
        "side-by-side",
        "top-bottom",
        "quad-buffer",
        "mono-left",
        "row-interleaved",
        "column-interleaved",
        "checkerboard",
        "anaglyph",
    ],
)
def test_background_spot_and_letterbox_are_calibrated(
    gl_ctx: object, tmp_path: Path, mode: str, correction: str
) -> None:
    """A letterboxed picture, the right eye offset, a fixation spot, a grey background: each eye's
    uncalibrated picture (read back from the same rig without the keys; the combined modes' from its
    quad-buffer twin, whose regions are the same whole buffer) through the formula, to 1 code."""
    eyes = {eye: {**table, **({"offset_px": [3.0, -2.0]} if eye == "right" else {})}
            for eye, table in CORRECTIONS[correction].items()}  # fmt: skip
    path = write_rig(tmp_path, mode, SIZE, eyes)
    text = path.read_text(encoding="utf-8").replace("[output]", "[output]\nbackground_rgb = [0.2, 0.4, 0.6]", 1)
    path.write_text(text + "\n[overlays.fixation]\nvisible = true\nx = 0.3\nradius = 0.15\nluminance = 0.4\n")
    rig = load_rig(path)
    settings = CompositorSettings.from_rig(rig, texture_filter="nearest")
    plain = _without_calibration(path, "quad-buffer" if mode in COMBINED_MODES else mode)
    stimulus, source = _rgb8(np.random.default_rng(3), 16, 8)  # 2:1: letterboxed, whole-number scales
    plan = StereoPlan.of(source.description.stimulus_id, 0, OverlayState(fixation=fixation_spot(rig.overlays.fixation)))
    with OffscreenOutput(plain, ctx=gl_ctx) as output:
        output.preload(source)
        output.render(plan)
        buffers = output.read_all()
        pictures = {}
        for region in eye_regions(plain):
            x, y, w, h = region.rect.pixels()
            pictures[region.display_eye] = buffers[region.surface][y : y + h, x : x + w] / 255.0
        output.settings = settings
        output.render(plan)
        got = output.read_all()
    assert len({image.tobytes() for image in pictures.values()}) == len(pictures)  # the eyes differ
    for picture in pictures.values():  # each shows background and spot beside its image
        codes = {tuple(pixel) for pixel in np.round(picture * 255.0).astype(int).reshape(-1, 3)}
        assert {(51, 102, 153), (102, 102, 102)} <= codes
    expected = expected_buffers(settings, shown(pictures, eyes, tmp_path, crosstalk=len(pictures) == 2))
    for name, image in got.items():
        error = np.abs(image.astype(float) - expected[name])
        assert error.max() <= 1, (name, float(error.max()), np.argwhere(error > 1)[:3].tolist())
