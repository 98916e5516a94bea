"""A window on its monitor: switching it between fullscreen and its windowed box, and the refresh rate
its monitor reports.

    switch = FullscreenSwitch(window)     # an `OpenWindow` of the window output
    switch.set(True)                      # fullscreen on the rig's monitor, else the primary one
    switch.set(False)                     # back to where and how large it was (else its planned size)
    monitor_refresh_hz(window)            # 0 where the monitor reports none (Xvfb)
"""

from __future__ import annotations

from typing import Any

import glfw

from presenter.output.open_window import OpenWindow

__all__ = ["FullscreenSwitch", "monitor_refresh_hz"]


def _monitor_of(window: OpenWindow) -> Any:
    """The monitor a window goes fullscreen on: the one its plan names, else the primary one."""
    return window.plan.monitor.handle if window.plan.monitor is not None else glfw.get_primary_monitor()


def monitor_refresh_hz(window: OpenWindow) -> int:
    """The refresh the window's monitor reports (0: not reported, e.g. Xvfb)."""
    handle = glfw.get_window_monitor(window.handle) or _monitor_of(window)
    mode = glfw.get_video_mode(handle) if handle else None
    return int(mode.refresh_rate) if mode else 0


class FullscreenSwitch:
    """Fullscreen on and off for one window, remembering its windowed position and size."""

    def __init__(self, window: OpenWindow) -> None:
        self.window = window
        self._windowed_box: tuple[int, int, int, int] | None = None

    @property
    def on(self) -> bool:
        return bool(glfw.get_window_monitor(self.window.handle))

    def set(self, on: bool) -> None:
        """Fullscreen on the window's monitor at its current mode, or back to the windowed box."""
        if on == self.on:
            return
        handle = self.window.handle
        if on:
            x, y = glfw.get_window_pos(handle)
            width, height = glfw.get_window_size(handle)
            self._windowed_box = (x, y, width, height)
            monitor = _monitor_of(self.window)
            mode = glfw.get_video_mode(monitor)
            refresh = mode.refresh_rate or glfw.DONT_CARE
            glfw.set_window_monitor(handle, monitor, 0, 0, mode.size.width, mode.size.height, refresh)
        else:
            x, y, width, height = self._windowed_box or (0, 0, *self.window.plan.size_px)
            glfw.set_window_monitor(handle, None, x, y, width, height, glfw.DONT_CARE)  # type: ignore[arg-type]
