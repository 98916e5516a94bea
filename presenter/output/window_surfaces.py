"""The compositor's surfaces in the window output's windows, and how what it drew gets into them.

    surfaces = WindowSurfaces(windows)              # the output's `OpenWindow`s, the first one's context
    surfaces.build(layout)                          # a `window_layout.SurfaceLayout`: route per surface
    compositor.render(plan, surfaces.surfaces)
    surfaces.forward(background_rgb=..., sequential=False)  # texture surfaces into their windows
    surfaces.release()

A surface is a window's back buffer (or its left or right back buffer in a stereo window) or a texture
of the buffer size that `forward` copies pixel for pixel into its window: into the first window in the
first context, into another window through that window's view of the shared texture, in its own context.
Frame-sequential output keeps both eyes' buffers as textures; `show_sequential` copies one into the
window before its swap. The standby image is one more set of textures, drawn ahead (`draw_standby`)
and copied into the surfaces when it is due (`promote_standby`). Every method leaves the first
window's context current.
"""

from __future__ import annotations

from typing import Any

import glfw

from presenter.errors import OutputError
from presenter.gpu.compositor import Compositor, Surface
from presenter.gpu.programs import unbind_framebuffer
from presenter.gpu.quadbuffer import quad_buffer_surfaces
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import Eye
from presenter.output.glfw_windows import GL_BACK, GL_BACK_LEFT, GL_BACK_RIGHT, GL_COLOR_ATTACHMENT0
from presenter.output.open_window import OpenWindow
from presenter.output.window_layout import SurfaceLayout

__all__ = ["WindowSurfaces", "back_buffer"]


def back_buffer(route_kind: str) -> int:
    """The GL draw buffer of a route that is a window's own: its left or right back buffer, or its back buffer."""
    return {"stereo-left": GL_BACK_LEFT, "stereo-right": GL_BACK_RIGHT}.get(route_kind, GL_BACK)


class WindowSurfaces:
    """The surfaces of one layout in `windows` (see the module docstring); `windows[0]`'s context draws.
    `windows` is the output's own list: the surfaces follow the windows it opens and closes."""

    def __init__(self, windows: list[OpenWindow]) -> None:
        self._windows = windows
        self.layout = SurfaceLayout(buffer_size_px=(0, 0), routes=())
        self.surfaces: dict[str, Surface] = {}
        self.textures: dict[str, tuple[Any, Any]] = {}  # texture surfaces: (texture, framebuffer)
        self._standby: dict[str, tuple[Any, Any]] = {}  # the standby image, per surface
        self._standby_plan: StereoPlan | None = None

    @property
    def ctx(self) -> Any:
        return self._windows[0].ctx

    def check(self, what: str) -> None:
        error = self.ctx.error
        if error != "GL_NO_ERROR":
            raise OutputError(f"{what} failed: {error}")

    def _texture(self) -> tuple[Any, Any]:
        texture = self.ctx.texture(self.layout.buffer_size_px, 4)
        return texture, self.ctx.framebuffer(color_attachments=[texture])

    def build(self, layout: SurfaceLayout) -> None:
        """(Re)create the surfaces for `layout` (first context current); the standby image is dropped."""
        self.release()
        self.layout = layout
        for route in layout.routes:
            if route.kind == "window":
                self.surfaces[route.surface] = Surface(name=route.surface, framebuffer=self.ctx.screen)
            elif route.kind == "texture":
                self.textures[route.surface] = self._texture()
                self.surfaces[route.surface] = Surface(name=route.surface, framebuffer=self.textures[route.surface][1])
        if any(route.kind.startswith("stereo") for route in layout.routes):
            self.surfaces.update(quad_buffer_surfaces(self.ctx, glfw.get_proc_address))
        for route in layout.routes:
            if route.kind == "texture" and route.window > 0:
                window = self._windows[route.window]
                window.make_current()
                glo = self.textures[route.surface][0].glo
                window.textures[route.surface] = window.ctx.external_texture(glo, layout.buffer_size_px, 4, 0, "f1")
                self._windows[0].make_current()

    def forward(self, *, background_rgb: tuple[float, float, float], sequential: bool) -> None:
        """Copy the texture surfaces into the windows that show them (frame-sequential output: none,
        `show_sequential` copies one buffer at a time); the first window's background around them."""
        first = self._windows[0]
        if sequential:
            self.check("rendering into the window")
            return
        own = [route for route in self.layout.routes if route.kind == "texture" and route.window == 0]
        if own:
            self.ctx.screen.use()
            self.ctx.scissor = None
            self.ctx.clear(*background_rgb, 1.0)  # around the buffers
            for route in own:
                first.copy(self.textures[route.surface][0], route.viewport_px)
        others = [route for route in self.layout.routes if route.window > 0]
        if others:
            first.raw.flush()  # drawing in the first context must reach the shared textures
            for route in others:
                window = self._windows[route.window]
                window.make_current()
                window.ctx.screen.use()
                window.copy(window.textures[route.surface], route.viewport_px)
            first.make_current()
        self.check("rendering into the window")

    def show_sequential(self, eye: Eye) -> None:
        """Frame-sequential output: copy `eye`'s buffer into the first window (before its swap)."""
        self.ctx.screen.use()
        self.ctx.scissor = None
        self._windows[0].copy(self.textures[eye][0], self.layout.route(eye).viewport_px)

    def draw_standby(self, compositor: Compositor, plan: StereoPlan) -> None:
        """Draw `plan` into the standby image (textures), for a later `promote_standby`."""
        if not self._standby:
            self._standby = {name: self._texture() for name in self.surfaces}
        surfaces = {
            name: Surface(name=name, framebuffer=framebuffer) for name, (_, framebuffer) in self._standby.items()
        }
        compositor.render(plan, surfaces)
        self.check("drawing the standby image")
        self._standby_plan = plan

    def promote_standby(self, compositor: Compositor) -> None:
        """Copy the standby image into the surfaces (the standby image itself stays as it was)."""
        if self._standby_plan is None:
            raise OutputError("promote_standby: no standby image was drawn (render_standby first)")
        if not self._standby:  # dropped by a resize or a mode change: draw it again at the new size
            self.draw_standby(compositor, self._standby_plan)
        first = self._windows[0]
        height = self.layout.buffer_size_px[1]
        for route in self.layout.routes:
            texture = self._standby[route.surface][0]
            if route.kind == "texture":
                self.textures[route.surface][1].use()
                first.copy(texture, (0, 0, *self.layout.buffer_size_px), target_height=height)
            else:
                self.surfaces[route.surface].use()  # the window's back buffer (left or right of a stereo one)
                self.ctx.scissor = None
                first.copy(texture, route.viewport_px)

    def sources(self) -> list[tuple[int, int]]:
        """Each surface as `RawGL.blit` reads it: (framebuffer, read buffer), in the layout's order."""
        return [
            (self.textures[route.surface][1].glo, GL_COLOR_ATTACHMENT0) if route.kind == "texture"
            else (0, back_buffer(route.kind))
            for route in self.layout.routes
        ]  # fmt: skip

    def release(self) -> None:
        """Free the textures of every surface and of the standby image (the windows stay)."""
        if not self._windows:
            return
        for window in self._windows[1:]:
            if window.textures:
                window.make_current()
                window.release_textures()
        self._windows[0].make_current()
        if self.textures or self._standby:
            unbind_framebuffer(self.ctx)
        for texture, framebuffer in (*self.textures.values(), *self._standby.values()):
            framebuffer.release()
            texture.release()
        self.textures.clear()
        self._standby.clear()
        self.surfaces.clear()
