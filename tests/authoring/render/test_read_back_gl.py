"""The renderer's pipelined read-back (`StereoRenderer.pairs`: each pair read back through a pixel
buffer while the next is drawn) gives the pixels of the synchronous `render`, frame for frame and in
order: over a colour and over a recorded movie, for the whole range, its last pairs (read back when
the frames end) and a range of one pair; and through `render_frames`, the pipeline's render thread.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring.errors import RenderError
from authoring.export import write_stimulus
from authoring.render.example import write_example_scene
from authoring.render.gl import StereoRenderer
from authoring.render.job import RenderJob, prepare
from authoring.render.pipeline import open_background, render_frames
from authoring.render.scene import load_scene
from protocol.testpattern import iter_stereo_frames

pytestmark = pytest.mark.gl

FRAMES = 5
Pair = tuple[np.ndarray, np.ndarray]


def _job(folder: Path, movie: bool) -> RenderJob:
    scene = write_example_scene(folder / "scene", frames=FRAMES)
    text = scene.read_text(encoding="utf-8").replace("eye_size = [768, 288]", "eye_size = [192, 72]")
    scene.write_text(text, encoding="utf-8")
    loaded = load_scene(scene)
    if movie:
        pairs = list(iter_stereo_frames(FRAMES, 192, 72))
        write_stimulus(
            folder / "rec", "rec", [p[0] for p in pairs], [p[1] for p in pairs], fps=50, catalog=folder / "rec"
        )
        output = dataclasses.replace(loaded.output, background_stimulus="rec", background_catalog=folder / "rec")
        loaded = dataclasses.replace(loaded, output=output)
    return prepare(loaded)


def _inputs(job: RenderJob, start: int, stop: int) -> Iterator[tuple[list[np.ndarray], Pair | None]]:
    """(matrices, background pair or None) of frames `start` .. `stop - 1`, as the render thread has them."""
    movie = open_background(job, None)
    behind = movie.pairs(start, stop) if movie is not None else None
    try:
        for _, matrices in job.frame_matrices(start, stop):
            yield matrices, (next(behind) if behind is not None else None)
    finally:
        if behind is not None:
            behind.close()


def _assert_same(got: list[Pair], expected: list[Pair]) -> None:
    assert len(got) == len(expected)
    for k, (pair, reference) in enumerate(zip(got, expected, strict=True)):
        for eye, image, wanted in zip(("left", "right"), pair, reference, strict=True):
            assert image.shape == wanted.shape == (72, 192, 3) and image.flags.c_contiguous
            assert np.array_equal(image, wanted), f"pair {k}, {eye} eye: {int((image != wanted).sum())} values differ"


@pytest.mark.parametrize("movie", [False, True], ids=["colour", "movie"])
def test_pipelined_read_back_gives_the_synchronous_pairs_in_order(gl_ctx: Any, tmp_path: Path, movie: bool) -> None:
    job = _job(tmp_path, movie)
    renderer = StereoRenderer(gl_ctx, job)
    try:
        synchronous = [renderer.render(matrices, behind) for matrices, behind in _inputs(job, 0, FRAMES)]
        assert all(  # the hand moves: a pair out of order would not match
            not np.array_equal(a[0], b[0]) for a, b in zip(synchronous, synchronous[1:], strict=False)
        )
        for start, stop in ((0, FRAMES), (FRAMES - 2, FRAMES), (3, 4), (0, 1)):
            pipelined = list(renderer.pairs(_inputs(job, start, stop)))
            _assert_same(pipelined, synchronous[start:stop])
        # the synchronous path again after the pipelined one: nothing left over in the pixel buffers
        _assert_same([renderer.render(*next(_inputs(job, 2, 3)))], synchronous[2:3])
        assert renderer.timings.frames == FRAMES + (FRAMES + 2 + 1 + 1) + 1  # every pair collected once
    finally:
        renderer.release()


def test_the_render_thread_gives_the_synchronous_pairs(gl_ctx: Any, tmp_path: Path) -> None:
    job = _job(tmp_path, movie=False)
    renderer = StereoRenderer(gl_ctx, job)
    try:
        synchronous = [renderer.render(matrices) for matrices, _ in _inputs(job, 0, FRAMES)]
    finally:
        renderer.release()
    _assert_same(list(render_frames(job, 0, FRAMES)), synchronous)
    _assert_same(list(render_frames(job, FRAMES - 1, FRAMES)), synchronous[-1:])


def test_pairs_must_be_collected_in_turn(gl_ctx: Any, tmp_path: Path) -> None:
    job = _job(tmp_path, movie=False)
    renderer = StereoRenderer(gl_ctx, job)
    try:
        with pytest.raises(RenderError, match=r"collect\(\) with no pair read back"):
            renderer.collect()
        matrices = next(_inputs(job, 0, 1))[0]
        for _ in range(2):
            renderer.submit(matrices)
            renderer.read_pending()
        renderer.submit(matrices)
        with pytest.raises(RenderError, match="2 pairs wait to be collected"):
            renderer.read_pending()  # a third pair's read-back would need a third pixel buffer
        with pytest.raises(RenderError, match="collect them first"):
            renderer.render(matrices)
        first, second = renderer.collect(), renderer.collect()
        assert np.array_equal(first[0], second[0]) and np.array_equal(first[1], second[1])
    finally:
        renderer.release()
