"""The operator's status line and where text goes over a window: pure, no GL, no glfw.

    status = PreviewStatus(stimulus_id="grasp-01", frame=37, frame_count=250, playing=True,
                           mode="anaglyph", swap_eyes=True, missed=3)
    status.line()          # 'grasp-01  frame 37/250  playing  mode anaglyph  eyes swapped  missed 3'
    misses = MissCounter()
    misses.observe(events)                       # the core's events of each flip: FrameMissed counted
    throttle = Throttle(interval_s=0.25)
    text = throttle.offer(status.line(), now=clock.now(), urgent=...)   # None: leave the title as it is
    boxes = overlay_boxes(layout.routes, window_size_px, mode=..., line=..., keys=...)

The preview's window title and its on-screen line, and the serve mirror window's line, are the same
kind of line: `PreviewStatus` (the preview: stimulus, frame index from 0 / frame count, playing or
paused, output mode, eyes, missed refreshes) and `ServiceStatus` (serve: what the refresh shows, the
trial, the core's state, missed refreshes). Missed refreshes are the sum of the core's `FrameMissed`
events since start (`MissCounter`): refreshes at which a trial's scheduled image did not reach the
screen. Setting a window title can be slow, so `Throttle` passes a line on only when it changed, and
a change of the frame number alone at most once per `interval_s`.

`overlay_boxes` places the text drawn over the preview window (`presenter.output.text_overlay` draws
it): a label over each buffer of a two-buffer mode (quad-buffer, dual-projector two-buffers, which
the preview shows side by side), the status line in a band along the bottom of the window, and the
keys' help in a box at the top-left. The text metrics (`LINE_PX`, `PAD_PX`) are fixed, so a box's
height follows from its number of lines.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from presenter.core import CoreEvent, FrameMissed, FramePlan

__all__ = [
    "LINE_PX",
    "PAD_PX",
    "MissCounter",
    "PreviewStatus",
    "RouteLike",
    "ServiceStatus",
    "StatusDisplay",
    "StatusFeed",
    "SteadyThrottle",
    "TextBox",
    "Throttle",
    "box_height",
    "buffer_labels",
    "overlay_boxes",
]

LINE_PX = 18  # height of one line of overlay text, in pixels
PAD_PX = 3  # around the text of a box
_LABEL_MARGIN_PX = 6  # between a buffer's top-left corner and its label


def box_height(lines: int) -> int:
    """The height in pixels of a text box of `lines` lines."""
    return lines * LINE_PX + 2 * PAD_PX


@dataclass(frozen=True, slots=True, kw_only=True)
class PreviewStatus:
    """What the preview shows now; `line()` is its window title and on-screen line."""

    stimulus_id: str
    frame: int | None  # the stimulus frame on screen (from 0); None before the first refresh
    frame_count: int
    playing: bool
    mode: str
    swap_eyes: bool
    missed: int = 0

    def line(self) -> str:
        return self._line("-" if self.frame is None else str(self.frame), str(self.missed))

    def steady_part(self) -> str:
        """The line without its counters (the frame while playing, missed): a change here is shown at
        once (`SteadyThrottle`); a step while paused is."""
        return self._line("" if self.playing else str(self.frame), "")

    def _line(self, frame: str, missed: str) -> str:
        eyes = "eyes swapped" if self.swap_eyes else "eyes as stored"
        state = "playing" if self.playing else "paused"
        return (
            f"{self.stimulus_id}  frame {frame}/{self.frame_count}  {state}  mode {self.mode}  {eyes}  missed {missed}"
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class ServiceStatus:
    """What `serve` shows in a refresh (its `FramePlan`), the core's state, and the misses so far."""

    plan: FramePlan
    state: str  # PresenterCore.state: idle, loading, armed, playing
    missed: int = 0

    def line(self) -> str:
        plan = self.plan
        parts: list[str] = []
        if plan.content == "blank":
            parts.append("blank")
        else:
            parts += [plan.stimulus_id or "?", f"frame {plan.left_frame}"]
            if plan.content == "frame" and plan.trial_id is not None:
                parts.append(f"trial {plan.trial_id}")
            else:
                parts.append("held")
        parts += [self.state, f"missed {self.missed}"]
        return "  ".join(parts)

    def steady_part(self) -> str:
        plan = self.plan
        return f"{plan.content} {plan.stimulus_id} {plan.trial_id} {self.state}"


class MissCounter:
    """Missed refreshes since start: the sum of the core's `FrameMissed` events."""

    def __init__(self) -> None:
        self.missed = 0

    def observe(self, events: Iterable[CoreEvent]) -> None:
        for event in events:
            if isinstance(event, FrameMissed):
                self.missed += event.missed_refreshes


class Throttle:
    """Passes a text on when it differs from the last one passed, at once when `urgent` (something
    other than a counter changed), otherwise at most once per `interval_s`."""

    def __init__(self, *, interval_s: float = 0.25) -> None:
        self.interval_s = interval_s
        self.last: str | None = None
        self._t_last = float("-inf")

    def offer(self, text: str, *, now: float, urgent: bool = False) -> str | None:
        """`text` if it should be shown now (and it is remembered as shown), else None."""
        if text == self.last or not (urgent or now - self._t_last >= self.interval_s):
            return None
        self.last, self._t_last = text, now
        return text


class SteadyThrottle:
    """A `Throttle` for a status with a `steady_part()`: urgent when that part changed."""

    def __init__(self, *, interval_s: float = 0.25) -> None:
        self.throttle = Throttle(interval_s=interval_s)
        self._steady: str | None = None

    def offer(self, status: PreviewStatus | ServiceStatus, *, now: float) -> str | None:
        steady = status.steady_part()
        shown = self.throttle.offer(status.line(), now=now, urgent=steady != self._steady)
        if shown is not None:
            self._steady = steady
        return shown


@runtime_checkable
class StatusDisplay(Protocol):
    """An output that shows a status line (the window output with a mirror window)."""

    @property
    def shows_status(self) -> bool: ...

    def show_status(self, line: str) -> None: ...


class StatusFeed:
    """`serve`'s line for its output's `StatusDisplay`: `planned` with each refresh's plan before the
    swap (throttled like the title: counters at most once per `interval_s`), `flipped` with its events."""

    def __init__(self, display: StatusDisplay, *, interval_s: float = 0.1) -> None:
        self.display = display
        self.misses = MissCounter()
        self._throttle = SteadyThrottle(interval_s=interval_s)

    def planned(self, plan: FramePlan, *, state: str, now: float) -> None:
        line = self._throttle.offer(ServiceStatus(plan=plan, state=state, missed=self.misses.missed), now=now)
        if line is not None:
            self.display.show_status(line)

    def flipped(self, events: Iterable[CoreEvent]) -> None:
        self.misses.observe(events)


@dataclass(frozen=True, slots=True, kw_only=True)
class TextBox:
    """Text drawn over a window: `lines` in a box whose top-left corner is at (`x`, `y`) pixels from the
    window's top-left, at least `width` pixels wide (a band: the window's width)."""

    lines: tuple[str, ...]
    x: int
    y: int
    width: int = 0

    @property
    def height(self) -> int:
        return box_height(len(self.lines))


class RouteLike(Protocol):
    """What `overlay_boxes` reads of a `presenter.output.window_layout.Route`."""

    @property
    def surface(self) -> str: ...
    @property
    def viewport_px(self) -> tuple[int, int, int, int]: ...


def buffer_labels(mode: str, surfaces: Sequence[str]) -> dict[str, str]:
    """The label of each buffer of a two-buffer mode (`{"left": "LEFT buffer", ...}`); empty for a
    single-buffer mode (its status line says the mode)."""
    if tuple(surfaces) != ("left", "right"):
        return {}
    what = "projector" if mode == "dual-projector" else "buffer"
    return {name: f"{name.upper()} {what} ({mode})" for name in surfaces}


def overlay_boxes(
    routes: Sequence[RouteLike],
    window_size_px: tuple[int, int],
    *,
    mode: str,
    line: str | None,
    keys: Sequence[str] = (),
    labels: bool = True,
) -> tuple[TextBox, ...]:
    """The text boxes over the preview window: buffer labels (unless `labels` is False), the status
    line (None: hidden) along the bottom, the keys (empty: hidden) at the top-left, below the labels."""
    width, height = window_size_px
    boxes: list[TextBox] = []
    names = buffer_labels(mode, [route.surface for route in routes]) if labels else {}
    for route in routes:
        if route.surface in names:
            x, y, _, _ = route.viewport_px
            boxes.append(TextBox(lines=(names[route.surface],), x=x + _LABEL_MARGIN_PX, y=y + _LABEL_MARGIN_PX))
    if keys:
        top = _LABEL_MARGIN_PX + (box_height(1) + _LABEL_MARGIN_PX if names else 0)
        boxes.append(TextBox(lines=tuple(keys), x=_LABEL_MARGIN_PX, y=top))
    if line is not None:
        boxes.append(TextBox(lines=(line,), x=0, y=max(0, height - box_height(1)), width=width))
    return tuple(boxes)
