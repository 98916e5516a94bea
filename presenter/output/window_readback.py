"""Reading back what the window output's windows will show at their next swap (for screenshots and tests).

    image = read_surface(surfaces, windows, "left")   # one compositor surface, (H, W, 3) uint8
    image = read_window(windows, 1)                    # a whole window's back buffer

Both read before the swap, while the back buffers still hold this refresh's picture; rows come top first.
"""

from __future__ import annotations

import numpy as np

from presenter.output.glfw_windows import GL_BACK, GL_BACK_LEFT
from presenter.output.open_window import OpenWindow
from presenter.output.window_surfaces import WindowSurfaces, back_buffer

__all__ = ["read_surface", "read_window"]


def read_surface(surfaces: WindowSurfaces, windows: list[OpenWindow], name: str) -> np.ndarray:
    """Surface `name` as drawn (before the swap), (H, W, 3) uint8, row 0 at the top."""
    route = surfaces.layout.route(name)
    width, height = surfaces.layout.buffer_size_px
    if route.kind == "texture":
        data = surfaces.textures[name][1].read(components=3, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)[::-1].copy()
    return read_window(windows, 0, back_buffer(route.kind))[:height, :width].copy()


def read_window(windows: list[OpenWindow], index: int = 0, buffer: int | None = None) -> np.ndarray:
    """Window `index`'s back buffer (`buffer`: its left one in a stereo window, else its only one), (H, W, 3)
    uint8, top row first; the first window's context is current again after."""
    window = windows[index]
    if buffer is None:
        buffer = GL_BACK_LEFT if window.plan.stereo else GL_BACK
    if index:
        window.make_current()
    try:
        bound = getattr(window.ctx.fbo, "glo", 0)
        return window.raw.read_back(window.size_px, buffer=buffer, restore_glo=bound)
    finally:
        if index:
            windows[0].make_current()
