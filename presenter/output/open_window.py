"""One open glfw window: opened as a `WindowPlan` says, its moderngl context, and a pixel-exact copy
of textures into it.

A texture drawn in the first window's context reaches another window (or another place) through
`OpenWindow.copy`: a quad of the texture's size whose fragments `texelFetch` the texel under them, so
the copy is exact (no filtering, no scaling). A texture of the first context is used in a second, sharing context
through `ctx.external_texture(texture.glo, ...)`, kept in `OpenWindow.textures`.
"""

from __future__ import annotations

from typing import Any

import glfw
import moderngl

from presenter.errors import OutputError
from presenter.output.glfw_windows import RawGL, WindowRequest, create_window, window_context
from presenter.output.window_layout import WindowPlan

__all__ = ["OpenWindow"]

_COPY_VERTEX = """#version 330
out vec2 uv;
void main() {
    uv = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1));
    gl_Position = vec4(uv * 2.0 - 1.0, 0.0, 1.0);
}
"""
# The texel under each fragment, from the interpolated quad coordinate (uv * size is the texel centre;
# the viewport is the texture's size). Not gl_FragCoord: llvmpipe keeps a stale window/FBO y-flip for
# gl_FragCoord when one program draws into an FBO and then straight into a window.
_COPY_FRAGMENT = """#version 330
uniform sampler2D image;
in vec2 uv;
out vec4 colour;
void main() {
    colour = texelFetch(image, ivec2(uv * vec2(textureSize(image, 0))), 0);
}
"""


class OpenWindow:
    """One glfw window, its moderngl context and (lazily) the program that copies textures into it."""

    @classmethod
    def open(cls, plan: WindowPlan, *, title: str, visible: bool = True, share: OpenWindow | None = None) -> OpenWindow:
        """Open the window `plan` describes (fullscreen on its monitor, or windowed), swap interval 1,
        sharing `share`'s objects; its context is current after. `title` gets the eye of a projector's window."""
        monitor = plan.monitor if plan.fullscreen else None
        request = WindowRequest(
            title=f"{title} ({plan.role} eye)" if plan.role in ("left", "right") else title,
            size_px=plan.size_px, position_px=plan.position_px, stereo=plan.stereo, resizable=plan.resizable,
            decorated=plan.decorated, visible=visible, monitor=None if monitor is None else monitor.handle,
            refresh_hz=None if monitor is None else monitor.current.refresh_hz or None,
        )  # fmt: skip
        handle = create_window(request, share=None if share is None else share.handle)
        try:
            ctx = window_context(handle)
            glfw.swap_interval(1)
        except BaseException:
            glfw.destroy_window(handle)
            raise
        return cls(handle, ctx, plan)

    def __init__(self, handle: Any, ctx: moderngl.Context, plan: WindowPlan) -> None:
        self.handle = handle
        self.ctx = ctx
        self.plan = plan
        self.raw = RawGL.current()
        self._program: Any = None
        self._array: Any = None
        self.textures: dict[str, Any] = {}  # surface -> this context's view of a shared texture

    @property
    def size_px(self) -> tuple[int, int]:
        width, height = glfw.get_framebuffer_size(self.handle)
        return int(width), int(height)

    def make_current(self) -> None:
        glfw.make_context_current(self.handle)

    def copy(self, texture: Any, viewport_px: tuple[int, int, int, int], *, target_height: int | None = None) -> None:
        """Draw `texture` (a texture of this context) pixel for pixel at a viewport of the bound
        framebuffer, given from the top-left; `target_height` is that framebuffer's (default: the window's)."""
        if self._program is None:
            self._program = self.ctx.program(vertex_shader=_COPY_VERTEX, fragment_shader=_COPY_FRAGMENT)
            self._program["image"].value = 0
            self._array = self.ctx.vertex_array(self._program, [])
        x, y, width, height = viewport_px
        if (width, height) != tuple(texture.size):
            raise OutputError(
                f"copying a {texture.size[0]}x{texture.size[1]} texture into a {width}x{height} viewport: expected the same size"
            )
        gl_y = (self.size_px[1] if target_height is None else target_height) - y - height
        self.ctx.viewport = (x, gl_y, width, height)
        texture.use(0)
        self._array.render(moderngl.TRIANGLE_STRIP, vertices=4)

    def release_textures(self) -> None:
        for texture in self.textures.values():
            texture.release()  # a view of the first context's texture: the texture itself stays
        self.textures.clear()

    def release(self) -> None:
        self.release_textures()
        if self._program is not None:
            self._array.release()
            self._program.release()
            self._program = self._array = None
