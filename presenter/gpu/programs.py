"""The compositor's GL programs and the one way it draws: a quad over a viewport.

`Programs(ctx)` compiles every stage once per context (see presenter/gpu/shaders); `draw` sets a
viewport and the uniforms a program uses, then draws a 4-vertex strip with no vertex buffer.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import moderngl

from presenter.errors import OutputError
from presenter.gpu.shaders import source

__all__ = ["Programs", "unbind_framebuffer"]

_TRIANGLE_STRIP = 5  # GL_TRIANGLE_STRIP


def unbind_framebuffer(ctx: Any) -> None:
    """Bind the default framebuffer (a window's, or 0) before releasing framebuffers: moderngl keeps
    the last bound one and re-binds it after creating the next, a GL error once it is deleted."""
    (ctx.screen or ctx.detect_framebuffer(0)).use()


class Programs:
    """Compiled programs (eye_rgb, eye_yuv, solid, combine) and their empty vertex arrays."""

    def __init__(self, ctx: Any) -> None:
        self.ctx = ctx
        vertex = source("quad.vert")
        stages = {
            "eye_rgb": source("eye.frag"),
            "eye_yuv": source("eye.frag", ("YUV",)),
            "solid": source("solid.frag"),
            "combine": source("combine.frag"),
        }
        self._programs: dict[str, Any] = {}
        self._arrays: dict[str, Any] = {}
        for name, fragment in stages.items():
            try:
                program = ctx.program(vertex_shader=vertex, fragment_shader=fragment)
            except moderngl.Error as exc:
                raise OutputError(f"compiling the {name} shader failed: {exc}") from exc
            self._programs[name] = program
            self._arrays[name] = ctx.vertex_array(program, [])
        self._set(self._programs["eye_rgb"], {"plane0": 0})
        self._set(self._programs["eye_yuv"], {"plane0": 0, "plane1": 1, "plane2": 2})
        self._set(self._programs["combine"], {"left_image": 0, "right_image": 1})

    @staticmethod
    def _set(program: Any, uniforms: Mapping[str, Any]) -> None:
        for name, value in uniforms.items():
            if name in program:  # the GLSL compiler drops uniforms a variant does not use
                program[name].value = value

    def draw(
        self,
        name: str,
        viewport: tuple[int, int, int, int],
        *,
        mirror: tuple[bool, bool] = (False, False),
        **uniforms: Any,
    ) -> None:
        """Draw program `name` over `viewport` (GL coordinates); empty viewports draw nothing."""
        if viewport[2] <= 0 or viewport[3] <= 0:
            return
        program = self._programs[name]
        self._set(program, {"mirror": (float(mirror[0]), float(mirror[1])), **uniforms})
        self.ctx.viewport = viewport
        self._arrays[name].render(_TRIANGLE_STRIP, vertices=4)

    def release(self) -> None:
        for array in self._arrays.values():
            array.release()
        for program in self._programs.values():
            program.release()
        self._arrays.clear()
        self._programs.clear()
