"""GPU residency: byte accounting, chunking past the layer limit, budget refusals, unload, sliced upload."""

from __future__ import annotations

import re

import numpy as np
import pytest

from presenter.errors import StimulusError
from presenter.gpu.preload import PreloadTask, preload
from presenter.gpu.residency import (
    CHUNK_BYTES,
    Residency,
    array_layers,
    eye_gpu_bytes,
    layers_per_chunk,
    stimulus_gpu_bytes,
)
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource, PlaneFormat
from presenter.output.offscreen import OffscreenOutput
from protocol.testpattern import decode_tag
from tests.presenter.gpu.eyes import tagged_source


def test_bytes_as_the_driver_stores_them() -> None:
    rgb = PlaneFormat(kind="rgb", width=768, height=288)
    yuv = PlaneFormat(kind="yuv", width=768, height=288, chroma_width=384, chroma_height=144)
    # Measured on llvmpipe: a 500-layer 768x288 RGB array takes 443 MB (RGB8 padded to 4 bytes), YUV planes 166 MB
    assert eye_gpu_bytes(rgb, 500) == 768 * 288 * 4 * 500 == 442_368_000
    assert eye_gpu_bytes(yuv, 500) == 165_888_000
    assert eye_gpu_bytes(yuv, 1) / (768 * 288) == 1.5


def test_layers_per_chunk() -> None:
    assert layers_per_chunk(5, 2) == [2, 2, 1]
    assert layers_per_chunk(4096, 2048) == [2048, 2048]
    assert layers_per_chunk(2049, 2048) == [2048, 1]


@pytest.mark.gl
def test_driver_limit_and_injected_limit(gl_ctx: object) -> None:
    residency = Residency(gl_ctx)
    assert residency.max_layers == residency.driver_max_layers >= 256
    assert Residency(gl_ctx, max_layers=3).max_layers == 3
    assert Residency(gl_ctx, max_layers=10**9).max_layers == residency.driver_max_layers
    with pytest.raises(StimulusError, match="max_layers 0: expected >= 1"):
        Residency(gl_ctx, max_layers=0)


@pytest.mark.gl
@pytest.mark.parametrize("kind", ["rgb", "yuv"])
def test_chunks_cross_the_layer_limit(gl_ctx: object, kind: str) -> None:
    residency = Residency(gl_ctx, max_layers=2)
    try:
        stimulus = preload(residency, tagged_source(5, kind=kind))
        chunks = stimulus.eyes["left"].chunks
        assert [chunk[0].layers for chunk in chunks] == [2, 2, 1]
        assert [len(chunk) for chunk in chunks] == [1 if kind == "rgb" else 3] * 3
        textures, layer = stimulus.locate("right", 4)
        assert textures is stimulus.eyes["right"].chunks[2] and layer == 0
        assert stimulus.gpu_bytes == stimulus_gpu_bytes(stimulus.description) == residency.resident_bytes
        with pytest.raises(StimulusError, match=r"frame 5: expected 0 <= frame < 5"):
            stimulus.locate("left", 5)
    finally:
        residency.release()


def _render_tag(output: OffscreenOutput, stimulus_id: str, frame: int) -> object:
    output.render(StereoPlan.of(stimulus_id, frame))
    return decode_tag(output.read("screen"))


@pytest.mark.gl
def test_budget_refusal_names_the_figures_and_leaves_resident_stimuli_untouched(gl_ctx: object) -> None:
    first = tagged_source(3, stimulus_id="first")
    needed = stimulus_gpu_bytes(first.description)  # 2 eyes x 3 x 160 x 120 x 4
    assert needed == 460_800
    settings = CompositorSettings(mode="mono-left", size_px=(160, 120))
    with OffscreenOutput(settings, ctx=gl_ctx, budget_bytes=needed + 1000) as output:
        output.preload(first)
        second = tagged_source(2, stimulus_id="second")
        message = (
            "stimulus 'second' (in memory): over the GPU memory budget: needs 0.3 MB (307200 bytes), "
            "0.5 MB resident (460800 bytes), budget 0.5 MB (461800 bytes)"
        )
        with pytest.raises(StimulusError, match=re.escape(message)):
            output.preload(second)
        assert output.residency.resident_bytes == needed
        assert "second" not in output.residency
        assert _render_tag(output, "first", 2).index == 2
        freed = output.residency.unload("first")
        assert freed == needed and output.residency.resident_bytes == 0
        output.preload(tagged_source(2, stimulus_id="second"))  # fits now
        assert _render_tag(output, "second", 1).index == 1


@pytest.mark.gl
def test_unload_frees_the_textures(gl_ctx: object) -> None:
    residency = Residency(gl_ctx, max_layers=2)
    stimulus = preload(residency, tagged_source(3, kind="yuv", stimulus_id="gone"))
    textures = [texture for eye in stimulus.eyes.values() for chunk in eye.chunks for texture in chunk]
    assert len(textures) == 2 * 2 * 3
    residency.unload("gone")
    assert all(type(texture.mglo).__name__ == "InvalidObject" for texture in textures)
    assert residency.resident_bytes == 0
    with pytest.raises(StimulusError, match=r"stimulus 'gone' is not resident on the GPU \(resident: none\)"):
        residency.get("gone")


@pytest.mark.gl
def test_incomplete_upload_is_refused_at_commit(gl_ctx: object) -> None:
    residency = Residency(gl_ctx)
    source = tagged_source(2, stimulus_id="short")
    pending = residency.allocate(source.description)
    pending.write(source.take(block=False))
    with pytest.raises(StimulusError, match=r"frame count mismatch: uploaded left 1, right 0 of 2 frames per eye"):
        residency.commit(pending)
    residency.discard(pending)
    assert residency.resident_bytes == 0 and "short" not in residency


@pytest.mark.gl
def test_reloading_an_id_replaces_it_on_commit(gl_ctx: object) -> None:
    residency = Residency(gl_ctx)
    try:
        old = preload(residency, tagged_source(2, stimulus_id="same")).eyes["left"].chunks[0][0]
        new = preload(residency, tagged_source(4, stimulus_id="same"))
        assert residency.get("same") is new and new.description.frame_count == 4
        assert type(old.mglo).__name__ == "InvalidObject"
        assert residency.resident_bytes == new.gpu_bytes
    finally:
        residency.release()


@pytest.mark.gl
def test_sliced_upload_is_not_drawable_until_done(gl_ctx: object) -> None:
    residency = Residency(gl_ctx, max_layers=2)
    source = tagged_source(3, stimulus_id="sliced")
    frame_bytes = source.description.pixels.frame_bytes
    task = PreloadTask(residency, source)
    steps = 0
    while not task.step(max_bytes=frame_bytes):
        steps += 1
        with pytest.raises(StimulusError, match="not resident"):
            residency.get("sliced")
        assert 0 < task.fraction_done < 1 or steps == 6
    assert steps == 6  # one eye frame per step, then the step that finds the source finished
    assert residency.get("sliced") is task.result and task.fraction_done == 1.0
    residency.release()


@pytest.mark.gl
def test_cancelled_upload_frees_its_memory(gl_ctx: object) -> None:
    residency = Residency(gl_ctx)
    task = PreloadTask(residency, tagged_source(3, stimulus_id="cancelled"))
    task.step(max_bytes=1)
    assert residency.resident_bytes > 0
    task.cancel()
    assert residency.resident_bytes == 0
    with pytest.raises(StimulusError, match="preload was cancelled"):
        task.step()


@pytest.mark.gl
def test_wrong_plane_shapes_are_refused(gl_ctx: object) -> None:
    residency = Residency(gl_ctx)
    source = tagged_source(1, stimulus_id="shapes")
    pending = residency.allocate(source.description)
    frame = source.take(block=False)
    bad = type(frame)(eye=frame.eye, index=0, planes=(np.zeros((10, 10, 3), np.uint8),))
    with pytest.raises(StimulusError, match=r"left frame 0: planes \(\(10, 10, 3\),\), expected \(\(120, 160, 3\),\)"):
        pending.write(bad)
    residency.discard(pending)


@pytest.mark.gl
def test_arrays_are_allocated_as_their_first_frame_is_written(gl_ctx: object) -> None:
    residency = Residency(gl_ctx, chunk_bytes=8 * 8 * 4 * 3)  # three 8x8 RGB layers per array
    frames = np.zeros((4, 8, 8, 3), np.uint8)
    source = ArraySource.from_rgb(frames, frames.copy(), stimulus_id="lazy")
    pending = residency.allocate(source.description)
    assert pending.eyes["left"].chunks == [None, None]
    assert residency.resident_bytes == 2 * 4 * 8 * 8 * 4  # reserved before allocated
    assert pending.write(source.take(block=False)) == 8 * 8 * 3 + 3 * 8 * 8 * 4  # left 0: frame + its array
    assert pending.eyes["left"].chunks[0] is not None and pending.eyes["left"].chunks[1] is None
    assert pending.write(source.take(block=False)) == 8 * 8 * 3 + 3 * 8 * 8 * 4  # right 0
    assert pending.write(source.take(block=False)) == 8 * 8 * 3  # left 1: its array exists
    with pytest.raises(StimulusError, match="frame 3: its texture array was never written"):
        pending.eyes["left"].locate(3)
    residency.discard(pending)


def test_arrays_hold_about_chunk_bytes() -> None:
    yuv = PlaneFormat(kind="yuv", width=768, height=288, chroma_width=384, chroma_height=144)
    assert array_layers(yuv, 2048) == CHUNK_BYTES // 331_776 == 24
    assert array_layers(yuv, 10) == 10
    assert array_layers(PlaneFormat(kind="rgb", width=4096, height=4096), 2048) == 1
