"""`gil_free.finish` waits for the drawing of the current context through libGL's own glFinish."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from authoring.render import gil_free

_VERTEX = """
#version 330
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
"""
_FRAGMENT = """
#version 330
out vec4 color;
void main() { color = vec4(0.25, 0.5, 0.75, 1.0); }
"""


@pytest.mark.gl
def test_finish_waits_through_libgl_and_the_drawing_is_complete(gl_ctx: Any) -> None:
    # where EGL makes a context, libGL is loaded: the GIL-free path runs, not ctx.finish()
    assert gil_free._gl_finish() is not None
    target = gl_ctx.texture((64, 32), 4)
    fbo = gl_ctx.framebuffer([target])
    program = gl_ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
    vao = gl_ctx.vertex_array(program, [])
    try:
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 1.0)
        vao.render(vertices=3)
        gil_free.finish(gl_ctx)
        pixels = np.frombuffer(target.read(), dtype=np.uint8).reshape(32, 64, 4)
        assert np.all(np.abs(pixels.astype(int) - [64, 128, 191, 255]) <= 1)
    finally:
        gl_ctx.detect_framebuffer(0).use()  # not the framebuffer about to be released (see tests/conftest.py)
        for obj in (vao, program, fbo, target):
            obj.release()
