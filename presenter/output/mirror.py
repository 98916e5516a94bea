"""The operator's mirror window for `serve`: what the subjects see, every buffer side by side, and a line.

    mirror = MirrorWindow(first_window, layout=output.layout, size_px=rig.mirror.size_px)
    mirror.line = "grasp-01  frame 37  trial 5  playing  missed 0"    # presenter.output.status_line
    mirror.update(sources, buffer_size_px)   # before the subjects' swap: copy, compose, show, swap (no wait)
    mirror.close()

A rig with `[mirror] enabled = true` gives `serve`'s window output (`presenter.output.window`) one more
window: ordinary (decorated, not fullscreen), sharing the first window's objects as the second
projector's window does, swap interval 0 so that its swap never waits for a vsync. Its keys are
ignored; closing it closes only it. Each `present` of the output calls `update` before the subjects'
windows swap, while their back buffers hold what they will show: each surface (a window's back buffer,
its left or right one, or a texture surface) is blitted, scaled with the nearest pixel, into its cell
of a composition framebuffer in the first context, the status line is blended into a band below
the cells (`presenter.output.text_overlay`), and the composition is copied into the mirror window
and swapped. The subjects' surfaces are only read. The cost of an update is a blit per surface, the
line's texture when its text changed, one copy of the composition and the mirror's swap: on the
development machine's software renderer (llvmpipe, Xvfb) about 1.7 ms for a 640x240 output and 4.6 ms
for a 1600x900 one (a mirror of 800x450); `[mirror] every = N` updates it every N-th refresh only.

`mirror_geometry` (pure) says where each surface goes: with no `size_px`, the buffers at their own size
side by side, halved until they fit 1280x720 with the band; with one, scaled to fit it (aspect kept,
centred at the top). The window's size is fixed when it opens; buffers that change size later are
fitted into it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import glfw
import numpy as np

from presenter.errors import OutputError
from presenter.gpu.programs import unbind_framebuffer
from presenter.output.glfw_windows import GL_BACK, WindowRequest, create_window, window_context
from presenter.output.open_window import OpenWindow
from presenter.output.status_line import TextBox, box_height
from presenter.output.text_overlay import TextOverlay
from presenter.output.window_layout import SurfaceLayout, WindowPlan

__all__ = ["MIRROR_FIT_PX", "MirrorGeometry", "MirrorWindow", "mirror_geometry"]

log = logging.getLogger(__name__)

MIRROR_FIT_PX = (1280, 720)  # a mirror with no [mirror] size_px fits in this
BAND_PX = box_height(1)  # the status line's band, below the buffers
_BACKGROUND = (0.1, 0.1, 0.1, 1.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class MirrorGeometry:
    """The mirror window's size and, from its top-left, each surface's cell and the status band."""

    size_px: tuple[int, int]
    cells: tuple[tuple[int, int, int, int], ...]
    band: tuple[int, int, int, int]


def mirror_geometry(
    buffer_size_px: tuple[int, int], surfaces: int, size_px: tuple[int, int] | None = None
) -> MirrorGeometry:
    """Where `surfaces` buffers of `buffer_size_px` go in a mirror window (see the module docstring)."""
    width, height = buffer_size_px
    if surfaces < 1 or width < 1 or height < 1:
        raise OutputError(f"a mirror of {surfaces} buffers of {width}x{height}: expected at least one, at least 1x1")
    if size_px is None:
        step = 1
        fit_w, fit_h = MIRROR_FIT_PX
        while surfaces * (width // step) > fit_w or height // step + BAND_PX > fit_h:
            step *= 2
        cell = (max(1, width // step), max(1, height // step))
        size_px = (surfaces * cell[0], cell[1] + BAND_PX)
    else:
        area_h = size_px[1] - BAND_PX
        if area_h < 1:
            raise OutputError(
                f"rig [mirror] size_px = [{size_px[0]}, {size_px[1]}]: expected a height above {BAND_PX} pixels "
                f"(the status line's band)"
            )
        scale = min(size_px[0] / (surfaces * width), area_h / height)
        cell = (max(1, int(width * scale)), max(1, int(height * scale)))
    left = (size_px[0] - surfaces * cell[0]) // 2
    cells = tuple((left + k * cell[0], 0, cell[0], cell[1]) for k in range(surfaces))
    return MirrorGeometry(size_px=size_px, cells=cells, band=(0, size_px[1] - BAND_PX, size_px[0], BAND_PX))


class MirrorWindow:
    """The mirror window (see the module docstring); `first` is the output's first window, current
    before and after every call."""

    def __init__(
        self, first: OpenWindow, *, layout: SurfaceLayout, size_px: tuple[int, int] | None, title: str
    ) -> None:
        self.first = first
        self.line = ""
        self.updates = 0
        geometry = mirror_geometry(layout.buffer_size_px, len(layout.routes), size_px)
        self.size_px = geometry.size_px
        self._geometry = geometry
        self._geometry_for = (layout.buffer_size_px, len(layout.routes))
        plan = WindowPlan(size_px=geometry.size_px, role="mirror")
        handle = create_window(
            WindowRequest(title=title, size_px=geometry.size_px, resizable=False), share=first.handle
        )
        try:
            ctx = window_context(handle)
            glfw.swap_interval(0)  # never waits for a vsync: the subjects' swap does
            self.window = OpenWindow(handle, ctx, plan)
        except BaseException:
            glfw.destroy_window(handle)
            first.make_current()
            raise
        first.make_current()
        main = first.ctx
        self._texture: Any = main.texture(geometry.size_px, 4)
        self._framebuffer: Any = main.framebuffer(color_attachments=[self._texture])
        self._text = TextOverlay(first)
        self.window.make_current()
        self._view = ctx.external_texture(self._texture.glo, geometry.size_px, 4, 0, "f1")
        first.make_current()
        self.closed = False

    @property
    def handle(self) -> Any:
        return self.window.handle

    @property
    def close_requested(self) -> bool:
        """The window's close button was pressed (seen by the last glfw.poll_events)."""
        return bool(glfw.window_should_close(self.window.handle))

    def geometry(self, buffer_size_px: tuple[int, int], surfaces: int) -> MirrorGeometry:
        """Where surfaces of this size go in the window (its size stays as opened)."""
        if (buffer_size_px, surfaces) != self._geometry_for:
            self._geometry = mirror_geometry(buffer_size_px, surfaces, self.size_px)
            self._geometry_for = (buffer_size_px, surfaces)
        return self._geometry

    def compose(self, sources: list[tuple[int, int]], buffer_size_px: tuple[int, int]) -> None:
        """The surfaces, each (framebuffer, read buffer) as `RawGL.blit` takes it, into their cells
        of the composition, and the status line into its band (first context)."""
        main = self.first.ctx
        geometry = self.geometry(buffer_size_px, len(sources))
        width, height = buffer_size_px
        total_h = self.size_px[1]
        self._framebuffer.use()
        main.scissor = None
        self._framebuffer.clear(*_BACKGROUND)
        for source, (x, y, w, h) in zip(sources, geometry.cells, strict=True):
            target = (x, total_h - y - h, x + w, total_h - y)
            self.first.raw.blit(source, (0, 0, width, height), self._framebuffer.glo, target,
                                restore_glo=self._framebuffer.glo)  # fmt: skip
        x, y, w, _ = geometry.band
        self._text.draw([TextBox(lines=(self.line,), x=x, y=y, width=w)], target_size_px=self.size_px)

    def show(self) -> None:
        """The composition into the mirror window's back buffer (its context is current after)."""
        self.first.raw.flush()  # the first context's drawing must reach the shared texture
        self.window.make_current()
        self.window.ctx.screen.use()
        self.window.copy(self._view, (0, 0, *self.size_px))

    def swap(self) -> None:
        """Swap the mirror window (no wait) and make the first window current again."""
        glfw.swap_buffers(self.window.handle)
        self.first.make_current()

    def update(self, sources: list[tuple[int, int]], buffer_size_px: tuple[int, int]) -> None:
        """`compose`, `show` and `swap`: the mirror shows what the subjects' next swap will."""
        self.compose(sources, buffer_size_px)
        self.show()
        self.swap()
        self.updates += 1

    def read(self) -> np.ndarray:
        """The composition (what `show` puts in the window), (H, W, 3) uint8, row 0 at the top."""
        width, height = self.size_px
        data = self._framebuffer.read(components=3, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)[::-1].copy()

    def read_window(self) -> np.ndarray:
        """The mirror window's back buffer (between `show` and `swap`), (H, W, 3) uint8, top row first."""
        self.window.make_current()
        try:
            return self.window.raw.read_back(self.window.size_px, buffer=GL_BACK)
        finally:
            self.first.make_current()

    def close(self) -> None:
        """Free its objects and destroy the window (safe twice); the first window is current after."""
        if self.closed:
            return
        self.closed = True
        self.window.make_current()
        self._view.release()
        self.window.release()
        glfw.make_context_current(None)  # type: ignore[arg-type]
        glfw.destroy_window(self.window.handle)
        self.first.make_current()
        self._text.release()
        unbind_framebuffer(self.first.ctx)
        self._framebuffer.release()
        self._texture.release()
