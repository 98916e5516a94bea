"""The compositor in every output mode: each displayed eye shows its own eye's frame k, read back and
decoded from the test pattern's tags; swap, mirrors, letterbox, scale/offset, YUV and anaglyph maths."""

from __future__ import annotations

import ctypes
import ctypes.util
import dataclasses
from collections.abc import Iterator

import numpy as np
import pytest

from presenter.errors import OutputError, StimulusError
from presenter.gpu.compositor import Surface
from presenter.gpu.overlays import OverlayState
from presenter.gpu.quadbuffer import has_stereo_visual, quad_buffer_surfaces
from presenter.gpu.settings import OUTPUT_MODES, CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import LayerRef, StereoPlan
from presenter.media.frames import ArraySource
from presenter.output.offscreen import OffscreenOutput
from tests.presenter.gpu.eyes import decoded_tags, expected_tags, tagged_source, yuv_source

SIZE = (320, 240)
MAX_LAYERS = 2  # 5 frames per eye -> chunks of 2, 2, 1: frames 1|2 and 3|4 straddle array boundaries


@pytest.fixture
def tagged_output(gl_ctx: object) -> Iterator[OffscreenOutput]:
    output = OffscreenOutput(CompositorSettings(size_px=SIZE), ctx=gl_ctx, max_layers=MAX_LAYERS)
    output.preload(tagged_source(5, kind="rgb", stimulus_id="rgb"))
    output.preload(tagged_source(5, kind="yuv", stimulus_id="yuv"))
    yield output
    output.close()


def _check(output: OffscreenOutput, settings: CompositorSettings, stimulus_id: str, frames: tuple[int, ...]) -> None:
    output.settings = settings
    for frame in frames:
        output.render(StereoPlan.of(stimulus_id, frame))
        assert decoded_tags(settings, output.read_all()) == expected_tags(settings, frame), (settings.mode, frame)


@pytest.mark.gl
@pytest.mark.parametrize("mode", OUTPUT_MODES)
@pytest.mark.parametrize("stimulus_id", ["rgb", "yuv"])
def test_each_eye_shows_its_own_frame_across_array_boundaries(
    tagged_output: OffscreenOutput, mode: str, stimulus_id: str
) -> None:
    _check(tagged_output, CompositorSettings(mode=mode, size_px=SIZE), stimulus_id, (0, 1, 2, 3, 4))


@pytest.mark.gl
@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_swap_eyes_and_mirrors(tagged_output: OffscreenOutput, mode: str) -> None:
    settings = CompositorSettings(
        mode=mode,
        size_px=SIZE,
        swap_eyes=True,
        left=EyeTransform(mirror_h=True),
        right=EyeTransform(mirror_v=True),
    )
    _check(tagged_output, settings, "yuv", (2, 3))


@pytest.mark.gl
def test_spanning_dual_projector_and_odd_row_parity(tagged_output: OffscreenOutput) -> None:
    spanning = CompositorSettings(mode="dual-projector", dual_projector="spanning", size_px=SIZE)
    _check(tagged_output, spanning, "rgb", (1, 2))
    _check(tagged_output, CompositorSettings(mode="row-interleaved", left_row_parity="odd", size_px=SIZE), "rgb", (3,))
    _check(
        tagged_output,
        CompositorSettings(mode="column-interleaved", left_column_parity="odd", size_px=SIZE),
        "rgb",
        (2,),
    )
    _check(tagged_output, CompositorSettings(mode="checkerboard", left_cell_parity="odd", size_px=SIZE), "rgb", (1,))
    for variant in ("green-magenta", "green-magenta-dubois", "amber-blue", "amber-blue-dubois", "red-cyan"):
        _check(tagged_output, CompositorSettings(mode="anaglyph", anaglyph=variant, size_px=SIZE), "yuv", (4,))


@pytest.mark.gl
def test_each_eye_may_show_a_different_frame(tagged_output: OffscreenOutput) -> None:
    settings = CompositorSettings(mode="quad-buffer", size_px=SIZE)
    tagged_output.settings = settings
    plan = StereoPlan(left=LayerRef(stimulus_id="rgb", frame=1), right=LayerRef(stimulus_id="yuv", frame=4))
    tagged_output.render(plan)
    tags = decoded_tags(settings, tagged_output.read_all())
    assert (tags["left"].eye, tags["left"].index, tags["right"].eye, tags["right"].index) == ("left", 1, "right", 4)


def _solid_source(colour: tuple[int, int, int], width: int, height: int, display_aspect: float) -> ArraySource:
    frame = np.empty((1, height, width, 3), np.uint8)
    frame[:] = colour
    return ArraySource.from_rgb(frame, frame.copy(), stimulus_id="solid", display_aspect=display_aspect)


@pytest.mark.gl
def test_letterbox_background_scale_and_offset(gl_ctx: object) -> None:
    background = (0.2, 0.4, 0.6)  # -> 51, 102, 153
    settings = CompositorSettings(
        mode="mono-left", size_px=(160, 160), background_rgb=background, texture_filter="nearest"
    )
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(_solid_source((200, 10, 10), 96, 36, 4 / 3))  # 96x36 "fields" shown at 4:3
        output.render(StereoPlan.of("solid", 0))
        screen = output.read("screen")
        image = np.all(screen == (200, 10, 10), axis=2)
        rows, cols = np.nonzero(image)
        assert (rows.min(), rows.max(), cols.min(), cols.max()) == (20, 139, 0, 159)  # 160x120 letterboxed
        assert np.all(screen[~image] == (51, 102, 153))
        output.settings = dataclasses.replace(settings, left=EyeTransform(scale=0.5, offset_px=(10.0, 20.0)))
        output.render(StereoPlan.of("solid", 0))
        rows, cols = np.nonzero(np.all(output.read("screen") == (200, 10, 10), axis=2))
        # 80x60 about the centre (80, 80), then 10 px right and 20 px up
        assert (rows.min(), rows.max(), cols.min(), cols.max()) == (30, 89, 50, 129)


@pytest.mark.gl
def test_offset_eye_is_clipped_to_its_half(gl_ctx: object) -> None:
    settings = CompositorSettings(
        mode="side-by-side", size_px=(200, 100), left=EyeTransform(offset_px=(60.0, 0.0)), texture_filter="nearest"
    )
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(_solid_source((255, 255, 255), 100, 100, 1.0))
        output.render(StereoPlan.of("solid", 0))
        screen = output.read("screen")
        assert np.all(screen[:, :60] == 0) and np.all(screen[:, 60:100] == 255)  # left eye shifted, clipped at 100
        assert np.all(screen[:, 100:] == 255)  # the right eye's own image is untouched


def _textbook_yuv_to_rgb(y: np.ndarray, u: np.ndarray, v: np.ndarray, matrix: str, color_range: str) -> np.ndarray:
    """Independent reference: ITU-R BT.601/709 equations written out with their published constants."""
    kr, kb = {"bt601": (0.299, 0.114), "bt709": (0.2126, 0.0722)}[matrix]
    if color_range == "limited":
        luma, cb, cr = (y - 16.0) / 219.0, (u - 128.0) / 224.0, (v - 128.0) / 224.0
    else:
        luma, cb, cr = y / 255.0, (u - 128.0) / 255.0, (v - 128.0) / 255.0
    r = luma + 2 * (1 - kr) * cr
    b = luma + 2 * (1 - kb) * cb
    g = (luma - kr * r - kb * b) / (1 - kr - kb)
    return np.clip(np.round(np.stack([r, g, b], axis=-1) * 255.0), 0, 255)


@pytest.mark.gl
@pytest.mark.parametrize(
    ("matrix", "color_range"), [("bt601", "limited"), ("bt709", "limited"), ("bt601", "full"), ("bt709", "full")]
)
def test_yuv_conversion_matches_numpy(gl_ctx: object, matrix: str, color_range: str) -> None:
    rng = np.random.default_rng(7)
    width, height, block = 128, 64, 8
    # colour constant over 8x8 blocks, so the chroma interpolation of the shader cannot matter inside them
    blocks_y = rng.integers(0, 256, (height // block, width // block))
    blocks_u = rng.integers(0, 256, blocks_y.shape)
    blocks_v = rng.integers(0, 256, blocks_y.shape)
    y = np.kron(blocks_y, np.ones((block, block))).astype(np.uint8)
    u = np.kron(blocks_u, np.ones((block // 2, block // 2))).astype(np.uint8)
    v = np.kron(blocks_v, np.ones((block // 2, block // 2))).astype(np.uint8)
    source = yuv_source([(y, u, v)], [(y, u, v)], stimulus_id="yuv", matrix=matrix, color_range=color_range)
    with OffscreenOutput(CompositorSettings(mode="mono-left", size_px=(width, height)), ctx=gl_ctx) as output:
        output.preload(source)
        output.render(StereoPlan.of("yuv", 0))
        got = output.read("screen").astype(int)
    expected = _textbook_yuv_to_rgb(
        np.kron(blocks_y, np.ones((block, block))),
        np.kron(blocks_u, np.ones((block, block))),
        np.kron(blocks_v, np.ones((block, block))),
        matrix,
        color_range,
    )
    inner = np.zeros((height, width), bool)
    for by in range(0, height, block):
        for bx in range(0, width, block):
            inner[by + 1 : by + block - 1, bx + 1 : bx + block - 1] = True
    assert np.abs(got[inner] - expected[inner]).max() <= 1


# Dubois 2001, as his web page publishes them (left matrix, right matrix), and the plain colour anaglyphs
DUBOIS = {
    "dubois": ([[0.456, 0.500, 0.176], [-0.040, -0.038, -0.016], [-0.015, -0.021, -0.005]],
               [[-0.043, -0.088, -0.002], [0.378, 0.734, -0.018], [-0.072, -0.113, 1.226]]),
    "green-magenta-dubois": ([[-0.062, -0.158, -0.039], [0.284, 0.668, 0.143], [-0.015, -0.027, 0.021]],
                             [[0.529, 0.705, 0.024], [-0.016, -0.015, -0.065], [0.009, 0.075, 0.937]]),
    "amber-blue-dubois": ([[1.062, -0.205, 0.299], [-0.026, 0.908, 0.068], [-0.038, -0.173, 0.022]],
                          [[-0.016, -0.123, -0.017], [0.006, 0.062, -0.017], [0.094, 0.185, 0.911]]),
}  # fmt: skip
PLAIN = {
    "red-cyan": ((1, 0, 0), (0, 1, 1)),
    "green-magenta": ((0, 1, 0), (1, 0, 1)),
    "amber-blue": ((1, 1, 0), (0, 0, 1)),
}


@pytest.mark.gl
@pytest.mark.parametrize("variant", [*DUBOIS, *PLAIN])
def test_anaglyph_matches_numpy(gl_ctx: object, variant: str) -> None:
    rng = np.random.default_rng(11)
    left = rng.integers(0, 256, (1, 48, 64, 3), dtype=np.uint8)
    right = rng.integers(0, 256, (1, 48, 64, 3), dtype=np.uint8)
    gains = ((1.0, 0.9, 0.8), (0.7, 1.0, 1.1))  # the rig's per-channel gains scale each eye's contribution
    settings = CompositorSettings(mode="anaglyph", anaglyph=variant, anaglyph_gains=gains, size_px=(64, 48),
                                  texture_filter="nearest")  # fmt: skip
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(ArraySource.from_rgb(left, right, stimulus_id="noise"))
        output.render(StereoPlan.of("noise", 0))
        got = output.read("screen").astype(int)
    lin, rin = left[0] / 255.0, right[0] / 255.0
    if variant in DUBOIS:
        ml, mr = (np.array(m) for m in DUBOIS[variant])
    else:
        ml, mr = (np.diag(d).astype(float) for d in PLAIN[variant])
    ml, mr = np.diag(gains[0]) @ ml, np.diag(gains[1]) @ mr
    expected = np.einsum("ij,hwj->hwi", ml, lin) + np.einsum("ij,hwj->hwi", mr, rin)
    expected = np.clip(np.round(expected * 255.0), 0, 255)
    assert np.abs(got - expected).max() <= 1


@pytest.mark.gl
def test_missing_surface_and_unknown_stimulus_are_refused(tagged_output: OffscreenOutput) -> None:
    tagged_output.settings = CompositorSettings(mode="quad-buffer", size_px=SIZE)
    with pytest.raises(OutputError, match="output mode quad-buffer: needs surfaces left, right; missing right"):
        tagged_output.compositor.render(StereoPlan(), {"left": Surface(name="left", framebuffer=None)})
    with pytest.raises(StimulusError, match=r"stimulus 'nope' is not resident on the GPU \(resident: rgb, yuv\)"):
        tagged_output.render(StereoPlan.of("nope", 0))


@pytest.mark.gl
def test_blank_plan_is_background_only(tagged_output: OffscreenOutput) -> None:
    tagged_output.settings = CompositorSettings(mode="top-bottom", size_px=SIZE, background_rgb=(1.0, 1.0, 0.0))
    tagged_output.render(StereoPlan(overlays=OverlayState()))
    assert np.all(tagged_output.read("screen") == (255, 255, 0))


def egl_proc_address(name: str) -> int:
    """eglGetProcAddress of the current process' libEGL (for an EGL context)."""
    path = ctypes.util.find_library("EGL")
    if path is None:
        raise OutputError("libEGL.so not found: install it with `apt-get install -y libegl1`")
    egl = ctypes.CDLL(path)
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    return int(egl.eglGetProcAddress(name.encode("ascii")) or 0)


@pytest.mark.gl
def test_real_quad_buffer_needs_a_stereo_visual(gl_ctx: object) -> None:
    assert has_stereo_visual(egl_proc_address) is False  # llvmpipe has none
    message = (
        r"quad-buffer stereo: the GL context \(.*\) has no stereo visual .*"
        r"use output mode dual-projector, or the quad-buffer emulation"
    )
    with pytest.raises(OutputError, match=message):
        quad_buffer_surfaces(gl_ctx, egl_proc_address)
