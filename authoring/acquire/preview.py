"""The live preview of `authoring record --preview`: both cameras side by side in a window.

A glfw window (X display needed) with an OpenGL 3.3 context drawing the latest pair as one texture
on the whole window, at most `max_hz` times a second so that the preview never slows the recording
down. `show` returns False once the window was closed (or Escape pressed): the recording stops.
Not used by the tests (they open no windows); it shares nothing with the encoder but the frames.
"""

from __future__ import annotations

import time

import glfw
import moderngl
import numpy as np
from numpy.typing import NDArray

from authoring.errors import AcquisitionError

__all__ = ["PreviewWindow"]

_VERTEX = """
#version 330
in vec2 corner;
out vec2 uv;
void main() { uv = vec2(corner.x * 0.5 + 0.5, 0.5 - corner.y * 0.5); gl_Position = vec4(corner, 0.0, 1.0); }
"""
_FRAGMENT = """
#version 330
uniform sampler2D picture;
in vec2 uv;
out vec4 colour;
void main() { colour = texture(picture, uv); }
"""
MAX_WINDOW_WIDTH = 1600


class PreviewWindow:
    """A window showing (left | right); `show(left, right)` draws when due, `close()` ends it."""

    def __init__(self, title: str, eye_size: tuple[int, int], *, max_hz: float = 25.0) -> None:
        if not glfw.init():
            raise AcquisitionError(
                "--preview: glfw cannot start (no X display? set DISPLAY, or record without --preview)"
            )
        width, height = eye_size[0] * 2, eye_size[1]
        scale = min(1.0, MAX_WINDOW_WIDTH / width)
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        self._window = glfw.create_window(int(width * scale), int(height * scale), title, None, None)
        if not self._window:
            glfw.terminate()
            raise AcquisitionError("--preview: glfw cannot open a window with an OpenGL 3.3 context")
        glfw.make_context_current(self._window)
        self._ctx = moderngl.create_context()
        self._texture = self._ctx.texture((width, height), 3)
        program = self._ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        corners = self._ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4").tobytes())
        self._quad = self._ctx.vertex_array(program, [(corners, "2f", "corner")])
        self._every_s = 1.0 / max_hz
        self._next = 0.0

    def show(self, left: NDArray[np.uint8], right: NDArray[np.uint8]) -> bool:
        """Draw the pair if a redraw is due; False once the user closed the window."""
        glfw.poll_events()
        if glfw.window_should_close(self._window) or glfw.get_key(self._window, glfw.KEY_ESCAPE) == glfw.PRESS:
            return False
        now = time.monotonic()
        if now >= self._next:
            self._next = now + self._every_s
            self._texture.write(np.ascontiguousarray(np.concatenate([left, right], axis=1)).tobytes())
            self._ctx.screen.use()
            self._ctx.viewport = (0, 0, *glfw.get_framebuffer_size(self._window))
            self._texture.use(0)
            self._quad.render(moderngl.TRIANGLE_STRIP)
            glfw.swap_buffers(self._window)
        return True

    def close(self) -> None:
        self._quad.release()
        self._texture.release()
        self._ctx.release()
        glfw.destroy_window(self._window)
        glfw.terminate()
