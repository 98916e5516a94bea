"""The compositor's GL programs and how it draws: a quad over a viewport, or a buffer's one pass.

`Programs(ctx)` compiles the flat-colour program once per context, and each variant of the buffer
pass (presenter/gpu/shaders/buffer.frag.glsl: its layout, which slots are YUV, the tag) the first
time it is asked for, then keeps it. `draw` sets a viewport and the uniforms a program uses, then
draws a 4-vertex strip with no vertex buffer; `draw_pass` draws a rectangle of a buffer with a
variant of the pass.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import moderngl

from presenter.errors import OutputError
from presenter.gpu.shaders import source

__all__ = ["PASS_UNITS", "Programs", "unbind_framebuffer"]

_TRIANGLE_STRIP = 5  # GL_TRIANGLE_STRIP

# The buffer pass' texture units: slot 0's planes, slot 1's planes, each slot's tag, each slot's mesh map,
# then the display calibration's measured responses.
PASS_UNITS = {
    "slot0_plane0": 0, "slot0_plane1": 1, "slot0_plane2": 2,
    "slot1_plane0": 3, "slot1_plane1": 4, "slot1_plane2": 5,
    "slot0_tag": 6, "slot1_tag": 7, "slot0_mesh": 8, "slot1_mesh": 9, "response": 10,
}  # fmt: skip


def unbind_framebuffer(ctx: Any) -> None:
    """Bind the default framebuffer (a window's, or 0) before releasing framebuffers: moderngl keeps
    the last bound one and re-binds it after creating the next, a GL error once it is deleted."""
    (ctx.screen or ctx.detect_framebuffer(0)).use()


class Programs:
    """The flat-colour program and the buffer pass' variants, with their empty vertex arrays."""

    def __init__(self, ctx: Any) -> None:
        self.ctx = ctx
        self._programs: dict[Any, tuple[Any, Any]] = {}
        self._programs["solid"] = self._compile("solid", source("quad.vert"), source("solid.frag"))

    def _compile(self, name: str, vertex: str, fragment: str) -> tuple[Any, Any]:
        try:
            program = self.ctx.program(vertex_shader=vertex, fragment_shader=fragment)
        except moderngl.Error as exc:
            raise OutputError(f"compiling the {name} shader failed: {exc}") from exc
        return program, self.ctx.vertex_array(program, [])

    def pass_variant(self, defines: tuple[str, ...]) -> Any:
        """The buffer pass compiled with `defines` (e.g. ('ROWS', 'SLOT0_YUV')), compiled once."""
        if defines not in self._programs:
            compiled = self._compile(
                f"buffer pass ({' '.join(defines)})", source("buffer.vert"), source("buffer.frag", defines)
            )
            self._set(compiled[0], PASS_UNITS)
            self._programs[defines] = compiled
        return self._programs[defines][0]

    @staticmethod
    def _set(program: Any, uniforms: Mapping[str, Any]) -> None:
        for name, value in uniforms.items():
            if name not in program:  # the GLSL compiler drops uniforms a variant does not use
                continue
            uniform = program[name]
            if isinstance(value, list):  # a uniform array (one item per slot), maybe cut to the used items
                value = value[: uniform.array_length] if uniform.array_length > 1 else value[0]
            uniform.value = value

    def draw(self, name: str, viewport: tuple[int, int, int, int], **uniforms: Any) -> None:
        """Draw program `name` over `viewport` (GL coordinates); empty viewports draw nothing."""
        if viewport[2] <= 0 or viewport[3] <= 0:
            return
        program, array = self._programs[name]
        self._set(program, uniforms)
        self.ctx.viewport = viewport
        array.render(_TRIANGLE_STRIP, vertices=4)

    def draw_pass(self, defines: tuple[str, ...], rect_px: tuple[int, int, int, int], **uniforms: Any) -> None:
        """Draw the rectangle `rect_px` (GL coordinates) of a buffer with the pass variant `defines`."""
        if rect_px[2] <= 0 or rect_px[3] <= 0:
            return
        self.pass_variant(defines)
        program, array = self._programs[defines]
        self._set(program, {"rect_px": rect_px, **uniforms})
        self.ctx.viewport = rect_px
        array.render(_TRIANGLE_STRIP, vertices=4)

    def release(self) -> None:
        for program, array in self._programs.values():
            array.release()
            program.release()
        self._programs.clear()
