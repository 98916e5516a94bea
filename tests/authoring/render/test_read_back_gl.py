"""The renderer's uploads and read-backs, eye by eye: the recorded background's rows of each eye's box
are written into that eye's half of its texture and only the box is read back, into the eye's own
array; what comes back is exactly the output texture's half inside the box and the background itself
(the recorded frame, or the colour's sRGB bytes) outside it. A renderer made on a context after
another was released there draws the same pairs and leaves no GL error (moderngl binds the last
framebuffer again when it makes one). That each eye gets its own recorded frame is `test_render_gl`'s
background test, that no seam shows at the box's edge its byte-for-byte test.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring.export import write_stimulus
from authoring.render.example import write_example_scene
from authoring.render.gl import StereoRenderer
from authoring.render.job import RenderJob, prepare
from authoring.render.pipeline import open_background
from authoring.render.scene import load_scene
from protocol.testpattern import iter_stereo_frames

pytestmark = pytest.mark.gl

FRAMES = 3
Pair = tuple[np.ndarray, np.ndarray]


def _job(folder: Path, movie: bool) -> RenderJob:
    scene = write_example_scene(folder / "scene", frames=FRAMES)
    text = scene.read_text(encoding="utf-8").replace("eye_size = [768, 288]", "eye_size = [384, 144]")
    scene.write_text(text, encoding="utf-8")
    loaded = load_scene(scene)
    if movie:
        pairs = list(iter_stereo_frames(FRAMES, 384, 144))
        write_stimulus(folder / "rec", "rec", [p[0] for p in pairs], [p[1] for p in pairs], fps=50, catalog=folder / "rec")  # fmt: skip
        output = dataclasses.replace(loaded.output, background_stimulus="rec", background_catalog=folder / "rec")
        loaded = dataclasses.replace(loaded, output=output)
    return prepare(loaded)


def _inputs(job: RenderJob) -> Iterator[tuple[list[np.ndarray], Pair | None]]:
    """(matrices, background pair or None) of every frame, as the render thread has them."""
    movie = open_background(job, None)
    behind = movie.pairs(0, FRAMES) if movie is not None else None
    try:
        for _, matrices in job.frame_matrices(0, FRAMES):
            yield matrices, (next(behind) if behind is not None else None)
    finally:
        if behind is not None:
            behind.close()


def _render_all(gl_ctx: Any, job: RenderJob) -> list[Pair]:
    renderer = StereoRenderer(gl_ctx, job)
    try:
        pairs = []
        for matrices, behind in _inputs(job):
            pair = renderer.render(matrices, behind)  # the read-back before: the whole output, then its halves
            both = np.frombuffer(renderer._out_fbo.read(components=3, alignment=1), dtype=np.uint8)
            both = both.reshape(144, 768, 3)
            colour = np.round(np.asarray(job.scene.output.background_rgb) * 255.0).astype(np.uint8)
            for index, (image, half) in enumerate(zip(pair, (both[:, :384], both[:, 384:]), strict=True)):
                assert image.shape == (144, 384, 3) and image.flags.c_contiguous and image.flags.owndata
                u0, v0, u1, v1 = renderer._box(job.eyes[index], renderer._eyes[index], matrices)
                assert 0 < (u1 - u0) * (v1 - v0) < 0.9 * 384 * 144  # the box is a part: both ways are read here
                expected = np.empty_like(image)
                expected[...] = behind[index] if behind is not None else colour
                expected[v0:v1, u0:u1] = half[v0:v1, u0:u1]
                assert np.array_equal(image, expected)
            pairs.append(pair)
        return pairs
    finally:
        renderer.release()


@pytest.mark.parametrize("movie", [False, True], ids=["colour", "movie"])
def test_each_eye_comes_back_as_the_output_half_and_a_second_renderer_draws_the_same(
    gl_ctx: Any, tmp_path: Path, movie: bool
) -> None:
    job = _job(tmp_path, movie)
    first = _render_all(gl_ctx, job)
    assert gl_ctx.error == "GL_NO_ERROR"
    second = _render_all(gl_ctx, job)  # on the context where the first renderer was released
    assert gl_ctx.error == "GL_NO_ERROR"
    for a, b in zip(first, second, strict=True):
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(first[0][0], first[-1][0])  # the hand moves: not one picture every time
