"""Monitors: what glfw sees (index, name, position, current and available modes) and the rig's choice.

    monitors = list_monitors()                        # needs an X display (OutputError naming DISPLAY)
    monitor = choose_monitor(monitors, "DP-1")        # by name or index; OutputError listing the others

`MonitorInfo` is plain data (the glfw handle rides along for opening windows), so choosing a monitor
and formatting the `presenter displays` table are tested without a display. Index 0 is glfw's
primary monitor; a monitor reporting 0 Hz (Xvfb, some virtual displays) has no known refresh rate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import glfw

from presenter.errors import OutputError
from presenter.output.glfw_windows import glfw_session, glfw_text

__all__ = ["MonitorInfo", "VideoMode", "choose_monitor", "format_monitors", "list_monitors", "monitors_to_json"]


@dataclass(frozen=True, slots=True, kw_only=True)
class VideoMode:
    """One video mode: size in pixels, refresh in Hz (0: not reported), bits per colour channel."""

    size_px: tuple[int, int]
    refresh_hz: int
    bits: tuple[int, int, int] = (8, 8, 8)

    def label(self) -> str:
        return f"{self.size_px[0]}x{self.size_px[1]} @ {self.refresh_hz} Hz"


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitorInfo:
    """One monitor as glfw reports it. `handle` is glfw's (None in tests)."""

    index: int
    name: str
    position_px: tuple[int, int]
    current: VideoMode
    modes: tuple[VideoMode, ...] = ()
    physical_size_mm: tuple[int, int] = (0, 0)
    handle: Any = field(default=None, compare=False, repr=False)

    def describe(self) -> str:
        return f"{self.index} {self.name!r} {self.current.label()} at {self.position_px[0]},{self.position_px[1]}"


def _mode(mode: Any) -> VideoMode:
    bits = mode.bits
    return VideoMode(
        size_px=(int(mode.size.width), int(mode.size.height)),
        refresh_hz=int(mode.refresh_rate),
        bits=(int(bits.red), int(bits.green), int(bits.blue)),
    )


def read_monitors() -> tuple[MonitorInfo, ...]:
    """The monitors of an initialised glfw, primary first (after `glfw_session.acquire()`)."""
    monitors = []
    for index, handle in enumerate(glfw.get_monitors()):
        x, y = glfw.get_monitor_pos(handle)
        width_mm, height_mm = glfw.get_monitor_physical_size(handle)
        modes = tuple(dict.fromkeys(_mode(mode) for mode in glfw.get_video_modes(handle)))
        monitors.append(
            MonitorInfo(
                index=index,
                name=glfw_text(glfw.get_monitor_name(handle)),
                position_px=(int(x), int(y)),
                current=_mode(glfw.get_video_mode(handle)),
                modes=modes,
                physical_size_mm=(int(width_mm), int(height_mm)),
                handle=handle,
            )
        )
    return tuple(monitors)


def list_monitors() -> tuple[MonitorInfo, ...]:
    """The monitors there are now; OutputError without a display."""
    glfw_session.acquire()
    return read_monitors()


def choose_monitor(monitors: Sequence[MonitorInfo], wanted: int | str, *, what: str = "monitor") -> MonitorInfo:
    """The monitor a rig names, by index or by name (exact, then case-insensitive)."""
    if isinstance(wanted, int):
        if 0 <= wanted < len(monitors):
            return monitors[wanted]
    else:
        exact = [m for m in monitors if m.name == wanted] or [m for m in monitors if m.name.lower() == wanted.lower()]
        if len(exact) == 1:
            return exact[0]
        if len(exact) > 1:
            raise OutputError(
                f"{what} {wanted!r}: several monitors have that name ({', '.join(m.describe() for m in exact)}); "
                f"choose one by index"
            )
    there = "; ".join(m.describe() for m in monitors) or "none"
    kind = "index" if isinstance(wanted, int) else "name"
    raise OutputError(f"{what} {wanted!r}: no monitor with that {kind}; the monitors there are: {there}")


def format_monitors(monitors: Sequence[MonitorInfo]) -> str:
    """The `presenter displays` table: one block per monitor, its current mode and the others."""
    if not monitors:
        return "no monitors"
    lines = []
    for m in monitors:
        refresh = "" if m.current.refresh_hz else " (refresh not reported: no vsync here, e.g. Xvfb)"
        primary = ", primary" if m.index == 0 else ""
        size = f", {m.physical_size_mm[0]}x{m.physical_size_mm[1]} mm" if any(m.physical_size_mm) else ""
        lines.append(f"{m.index}  {m.name}  at {m.position_px[0]},{m.position_px[1]}{primary}{size}")
        lines.append(f"   current: {m.current.label()}{refresh}")
        others = [mode.label() for mode in m.modes]
        lines.append(f"   modes:   {', '.join(others) if others else '(none reported)'}")
    return "\n".join(lines)


def monitors_to_json(monitors: Sequence[MonitorInfo]) -> list[dict[str, Any]]:
    def mode(v: VideoMode) -> dict[str, Any]:
        return {"size_px": list(v.size_px), "refresh_hz": v.refresh_hz, "bits": list(v.bits)}

    return [
        {
            "index": m.index, "name": m.name, "position_px": list(m.position_px), "primary": m.index == 0,
            "physical_size_mm": list(m.physical_size_mm), "current": mode(m.current),
            "modes": [mode(v) for v in m.modes],
        }
        for m in monitors
    ]  # fmt: skip
