"""Which windows a rig opens and where each compositor surface goes: plain data, no glfw, no GL.

Two steps, both pure and tested without a display:

- `plan_windows(rig, monitors, preview=...)`: the windows to open (`WindowPlan`): one window, fullscreen
  on a monitor or windowed; a quad-buffer stereo window; or two windows for dual-projector
  "two-windows" (one per projector). The preview is always one resizable, non-stereo window.
- `plan_routes(surface_names, window_sizes, stereo=...)`: for the current mode and window sizes, the
  size of each compositor buffer and a `Route` per surface: drawn straight into a window's back buffer
  (`window`), into the left or right back buffer of a stereo window (`stereo-left`, `stereo-right`), or
  into a texture of the first window's context that is then drawn into a window (`texture`: the second
  projector's window, and the two buffers of quad-buffer or dual-projector shown side by side in one
  window, as the preview and the quad-buffer emulation in a window do).

Viewports are in window pixels, origin at the top-left, like the compositor's rectangles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from presenter.errors import OutputError
from presenter.output.displays import MonitorInfo, choose_monitor
from presenter.rig import Rig

__all__ = ["PREVIEW_SIZE_PX", "Route", "RouteKind", "SurfaceLayout", "WindowPlan", "plan_routes", "plan_windows"]

RouteKind = Literal["window", "stereo-left", "stereo-right", "texture"]

PREVIEW_SIZE_PX = (1280, 720)  # a preview of a rig that has no [display] size_px (a fullscreen rig)
_WINDOW_GAP_PX = 16  # between two windowed projector windows placed side by side


@dataclass(frozen=True, slots=True, kw_only=True)
class WindowPlan:
    """One window to open: fullscreen on `monitor`, or windowed at `position_px` (None: anywhere)."""

    size_px: tuple[int, int]
    monitor: MonitorInfo | None = None
    fullscreen: bool = False
    position_px: tuple[int, int] | None = None
    stereo: bool = False
    resizable: bool = False
    decorated: bool = True
    role: str = "screen"  # for titles and messages: screen, left, right, preview

    def describe(self) -> str:
        where = f"fullscreen on monitor {self.monitor.describe()}" if self.fullscreen and self.monitor else "windowed"
        stereo = ", stereo" if self.stereo else ""
        return f"{self.role} window {self.size_px[0]}x{self.size_px[1]} {where}{stereo}"


@dataclass(frozen=True, slots=True, kw_only=True)
class Route:
    """Where compositor surface `surface` ends up: in window `window`, at `viewport_px` (x, y, w, h)."""

    surface: str
    window: int
    kind: RouteKind
    viewport_px: tuple[int, int, int, int]


@dataclass(frozen=True, slots=True, kw_only=True)
class SurfaceLayout:
    """The size of every compositor buffer and the route of each surface."""

    buffer_size_px: tuple[int, int]
    routes: tuple[Route, ...]

    def route(self, surface: str) -> Route:
        for route in self.routes:
            if route.surface == surface:
                return route
        raise OutputError(f"surface {surface!r}: this output has {', '.join(r.surface for r in self.routes)}")


def _two_windows(rig: Rig) -> bool:
    return rig.output.mode == "dual-projector" and rig.output.dual_projector == "two-windows"


def _monitor(rig: Rig, monitors: Sequence[MonitorInfo], position: int) -> MonitorInfo | None:
    """The rig's monitor number `position` (0: first), the primary for a fullscreen rig naming none."""
    wanted = rig.display.monitors
    if position < len(wanted):
        return choose_monitor(monitors, wanted[position], what=f"rig {rig.source!r} [display] monitors[{position}]")
    if rig.display.kind != "fullscreen" or position > 0:
        return None
    if not monitors:
        raise OutputError(f"rig {rig.source!r}: a fullscreen window needs a monitor, and glfw reports none")
    return monitors[0]


def _fullscreen(rig: Rig, monitor: MonitorInfo, role: str, *, stereo: bool = False) -> WindowPlan:
    size = rig.display.size_px or monitor.current.size_px
    return WindowPlan(size_px=size, monitor=monitor, fullscreen=True, stereo=stereo, role=role)


def _windowed(size: tuple[int, int], monitor: MonitorInfo | None, role: str, **options: object) -> WindowPlan:
    position = None if monitor is None else monitor.position_px
    return WindowPlan(size_px=size, monitor=monitor, position_px=position, role=role, **options)  # type: ignore[arg-type]


def _spanning(rig: Rig, monitors: Sequence[MonitorInfo]) -> WindowPlan:
    """One undecorated window over the bounding box of two monitors (a desktop that is not one screen)."""
    chosen = [_monitor(rig, monitors, k) for k in (0, 1)]
    boxes = [(m.position_px, m.current.size_px) for m in chosen if m is not None]
    left = min(x for (x, _), _ in boxes)
    top = min(y for (_, y), _ in boxes)
    right = max(x + w for (x, _), (w, _) in boxes)
    bottom = max(y + h for (_, y), (_, h) in boxes)
    return WindowPlan(size_px=(right - left, bottom - top), position_px=(left, top), decorated=False, role="spanning")


def plan_windows(rig: Rig, monitors: Sequence[MonitorInfo], *, preview: bool = False) -> tuple[WindowPlan, ...]:
    """The windows to open for `rig` on `monitors`; OutputError for a monitor that is not there."""
    display = rig.display
    if preview:
        monitor = _monitor(rig, monitors, 0) if display.monitors else None
        return (_windowed(display.size_px or PREVIEW_SIZE_PX, monitor, "preview", resizable=True),)
    if display.kind == "offscreen":
        raise OutputError(
            f"rig {rig.source!r} [display] kind = 'offscreen': no window to open; use "
            f"presenter.output.OffscreenOutput, or kind = 'window' or 'fullscreen'"
        )
    fullscreen = display.kind == "fullscreen"
    if _two_windows(rig):
        first, second = _monitor(rig, monitors, 0), _monitor(rig, monitors, 1)
        if fullscreen:
            if first is None or second is None:  # the rig loader requires two monitors here
                raise OutputError(f"rig {rig.source!r}: dual-projector two-windows fullscreen needs two monitors")
            return (_fullscreen(rig, first, "left"), _fullscreen(rig, second, "right"))
        size = display.size_px or PREVIEW_SIZE_PX
        left = _windowed(size, first, "left", resizable=True)
        if second is None:
            origin = first.position_px if first is not None else (0, 0)
            right = WindowPlan(
                size_px=size, position_px=(origin[0] + size[0] + _WINDOW_GAP_PX, origin[1]), resizable=True,
                role="right",
            )  # fmt: skip
        else:
            right = _windowed(size, second, "right", resizable=True)
        if left.position_px is None:
            left = WindowPlan(size_px=size, position_px=(0, 0), resizable=True, role="left")
        return (left, right)
    stereo = rig.output.mode == "quad-buffer" and rig.output.quad_buffer == "native"
    role = "stereo" if stereo else "screen"
    if fullscreen and rig.output.mode == "dual-projector" and len(display.monitors) == 2:
        return (_spanning(rig, monitors),)
    monitor = _monitor(rig, monitors, 0)
    if fullscreen and monitor is not None:
        return (_fullscreen(rig, monitor, role, stereo=stereo),)
    return (_windowed(display.size_px or PREVIEW_SIZE_PX, monitor, role, stereo=stereo, resizable=True),)


def plan_routes(
    surface_names: Sequence[str],
    window_sizes: Sequence[tuple[int, int]],
    *,
    stereo: bool = False,
    sequential: bool = False,
) -> SurfaceLayout:
    """Buffer size and routes for a mode's surfaces (`CompositorSettings.surface_names`) in these windows.

    `sequential` (frame-sequential output, not in the preview): the two buffers are window-sized
    textures that the window shows one at a time, each over the whole window."""
    names = tuple(surface_names)
    two_buffers = names == ("left", "right")
    if not window_sizes:
        raise OutputError("an output without windows has no surfaces")
    width, height = window_sizes[0]
    full = (0, 0, width, height)
    if sequential:
        if not two_buffers or len(window_sizes) != 1 or stereo:
            raise OutputError(
                f"frame-sequential output shows the surfaces left, right in one ordinary window; this mode "
                f"draws {', '.join(names)} in {len(window_sizes)} window(s)"
            )
        routes = tuple(Route(surface=name, window=0, kind="texture", viewport_px=full) for name in names)
        return SurfaceLayout(buffer_size_px=(width, height), routes=routes)
    if len(window_sizes) == 2:
        if not two_buffers:
            raise OutputError(
                f"an output with two windows (dual-projector two-windows) draws the surfaces left, right; "
                f"this mode draws {', '.join(names)}"
            )
        if window_sizes[1] != window_sizes[0]:
            (w0, h0), (w1, h1) = window_sizes
            raise OutputError(
                f"dual-projector two-windows: the windows are {w0}x{h0} and {w1}x{h1}: expected the same size "
                f"(set both projectors to the same mode, or [display] size_px)"
            )
        routes = (
            Route(surface="left", window=0, kind="window", viewport_px=full),
            Route(surface="right", window=1, kind="texture", viewport_px=full),
        )
        return SurfaceLayout(buffer_size_px=(width, height), routes=routes)
    if len(window_sizes) != 1:
        raise OutputError(f"an output of {len(window_sizes)} windows: expected one or two")
    if stereo:
        if not two_buffers:
            raise OutputError(
                f"a quad-buffer stereo window draws the surfaces left, right; this mode draws {', '.join(names)}"
            )
        routes = (
            Route(surface="left", window=0, kind="stereo-left", viewport_px=full),
            Route(surface="right", window=0, kind="stereo-right", viewport_px=full),
        )
        return SurfaceLayout(buffer_size_px=(width, height), routes=routes)
    if two_buffers:
        half = width // 2
        routes = (
            Route(surface="left", window=0, kind="texture", viewport_px=(0, 0, half, height)),
            Route(surface="right", window=0, kind="texture", viewport_px=(width - half, 0, half, height)),
        )
        return SurfaceLayout(buffer_size_px=(half, height), routes=routes)
    return SurfaceLayout(
        buffer_size_px=(width, height),
        routes=tuple(Route(surface=name, window=0, kind="window", viewport_px=full) for name in names),
    )
