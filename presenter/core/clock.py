"""Clocks: where presenter time and vsyncs come from, behind one small `Clock` protocol.

What the scheduler (`presenter.core.scheduler`) asks of a clock in one refresh (commands carry
`t_received = clock.now()`):

    target = clock.next_vsync()        # the vsync the next swap is expected to land on
    plan = core.plan(target)           # what to draw there (pure), then drawn by the scheduler's port
    clock.queue()                      # optional: the image is final; a display flips it on the next vsync
    ...                                # (commands, uploads, drawing ahead: nothing that changes this image)
    flip = clock.swap()                # present (unless queued), wait until it is shown, timestamp -> Flip
    events = core.record_flip(flip)    # bookkeeping; events for the publisher

Vsyncs are counted from 0 on a grid of period `period_s`; vsync k is at `t0 + k * period_s` on the
virtual and paced clocks. All times are seconds on the presenter's monotonic clock.

- `VirtualClock`: deterministic, for tests. Every swap lands on the next vsync at exactly
  `t0 + k * period`; `now()` moves only when a test advances it (or a swap returns), so a test can put
  a command's receipt at any phase of the refresh. Faults: a slow frame (the swap lands `n` vsyncs
  late) or a stall (the thread is blocked for `s` seconds before its swap) at a chosen swap.
- `PacedClock`: the wall clock (`time.monotonic`) for offscreen and Xvfb, which have no vsync. It
  behaves as a display that flips to a finished image on the first period boundary after it was
  finished: `queue()` (or `swap()`, if nothing was queued) presents the image and fixes that boundary,
  and `swap()` sleeps until it and reports the boundary's time as the flip time (as a real display
  reports its vblank time, not when the call returned). An image finished after a boundary lands on a
  later one, and the skipped boundaries are missed refreshes; a thread that wakes up late from its
  sleep misses nothing, since the flip was fixed before it slept (a display flips a queued buffer
  whether or not the program is running), but it starts its next image late. Time source and sleep
  are injectable, so it is tested without wall-clock assertions.
- The swap clock for real displays lives with the window code. It implements the same protocol:
  `present` is the window's buffer swap (swap interval 1) followed by glFinish, `now()` is
  `time.monotonic()`, the period is measured at start (and a mismatch with the rig beyond its
  `refresh_tolerance` refuses to run), and without a hardware counter it counts vsyncs from flip
  intervals with `presenter.core.vsync.vsyncs_elapsed`, as the core does for a `Flip` with no count.
"""

from __future__ import annotations

import math
import time
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from presenter.core.errors import OUT_OF_RANGE, CoreError

__all__ = ["Clock", "Flip", "PacedClock", "VirtualClock", "VsyncTarget"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Flip:
    """One completed swap: when the new image reached the screen and on which vsync.

    `vsync` is None when the clock has no vsync counter; the core then counts from flip intervals.
    """

    t_flip: float
    vsync: int | None


@dataclass(frozen=True, slots=True, kw_only=True)
class VsyncTarget:
    """The next vsync a swap can land on, with its predicted time: an anchor of the vsync grid."""

    vsync: int
    t_predicted: float
    period_s: float

    def time_of(self, vsync: int) -> float:
        """The predicted time of any vsync on this grid."""
        return self.t_predicted + (vsync - self.vsync) * self.period_s

    def vsync_for(self, t_at: float) -> int:
        """The vsync for `play at t_at`: the first whose predicted time is >= `t_at - period/2`.

        That is the vsync nearest to `t_at` (exactly half-way goes to the earlier one), so an `at`
        computed from reported flip times lands on that very vsync despite rounding and jitter, and
        no onset is ever more than half a period away from `t_at` (unless `t_at` is already past:
        the result then lies before `self.vsync`, and the caller starts on `self.vsync` instead).
        """
        steps = math.ceil((t_at - 0.5 * self.period_s - self.t_predicted) / self.period_s)
        return self.vsync + steps


class Clock(Protocol):
    """What the scheduler needs from a clock (see the module docstring for one refresh)."""

    @property
    def period_s(self) -> float:
        """The refresh period in seconds."""
        ...

    @property
    def measures_display(self) -> bool:
        """True when flip times come from a display (its swaps wait for its vsync); False when the clock
        makes its own grid at the configured rate (virtual, paced): its period says nothing of a display."""
        ...

    def now(self) -> float:
        """The presenter time now, in seconds (monotonic)."""
        ...

    def next_vsync(self) -> VsyncTarget:
        """The vsync that a swap issued now would land on, and its predicted time."""
        ...

    def queue(self) -> None:
        """The drawn frame is final: present it now, so that it flips on the next vsync even if this
        thread reaches `swap()` late (a display flips a queued buffer while the program does other
        work). Optional: a clock may do nothing here and present in `swap()`."""
        ...

    def swap(self) -> Flip:
        """Present the drawn frame (unless queued), wait until it is on screen and say when and on which vsync."""
        ...


def _check_refresh(refresh_hz: float) -> float:
    if not (math.isfinite(refresh_hz) and refresh_hz > 0):
        raise CoreError(f"clock refresh_hz = {refresh_hz!r}: expected a finite number > 0", code=OUT_OF_RANGE)
    return 1.0 / refresh_hz


class _Grid:
    """A vsync grid `t0 + k * period` and the count of the last flip on it (shared by both clocks)."""

    __slots__ = ("last_vsync", "period_s", "t0")

    def __init__(self, t0: float, period_s: float) -> None:
        self.t0 = t0
        self.period_s = period_s
        self.last_vsync = 0  # vsync 0 is at t0; the first swap lands on vsync 1 or later

    def time_of(self, vsync: int) -> float:
        return self.t0 + vsync * self.period_s

    def first_after(self, t: float) -> int:
        """The first vsync after the last flip whose time is strictly after `t`."""
        k = max(self.last_vsync + 1, math.floor((t - self.t0) / self.period_s) + 1)
        while self.time_of(k) <= t:  # the float division may round either way at a boundary
            k += 1
        while k - 1 > self.last_vsync and self.time_of(k - 1) > t:
            k -= 1
        return k

    def target(self, t: float) -> VsyncTarget:
        k = self.first_after(t)
        return VsyncTarget(vsync=k, t_predicted=self.time_of(k), period_s=self.period_s)


class VirtualClock:
    """A deterministic vsync clock for tests; see the module docstring.

    `draw_s` is how long each frame's drawing takes in virtual time (0 by default): a swap is issued at
    `now() + draw_s (+ any stall)` and lands on the first vsync strictly after that. `counts=False`
    makes flips carry no vsync count, as a display without a counter would.
    """

    def __init__(
        self,
        refresh_hz: float,
        *,
        t0_s: float = 0.0,
        draw_s: float = 0.0,
        counts: bool = True,
        present: Callable[[], None] | None = None,
    ) -> None:
        self._grid = _Grid(t0_s, _check_refresh(refresh_hz))
        if not (math.isfinite(draw_s) and draw_s >= 0):
            raise CoreError(f"virtual clock draw_s = {draw_s!r}: expected a finite number >= 0", code=OUT_OF_RANGE)
        self._now = t0_s
        self._draw_s = draw_s
        self._counts = counts
        self._present = present
        self._swaps = 0
        self._slow: dict[int, int] = {}
        self._stalls: dict[int, float] = {}

    @property
    def period_s(self) -> float:
        return self._grid.period_s

    @property
    def measures_display(self) -> bool:
        return False

    @property
    def swaps(self) -> int:
        """How many swaps have been made; the next swap has this index."""
        return self._swaps

    @property
    def last_vsync(self) -> int:
        return self._grid.last_vsync

    def vsync_time(self, vsync: int) -> float:
        """The exact time of a vsync: `t0 + vsync * period`."""
        return self._grid.time_of(vsync)

    def now(self) -> float:
        return self._now

    def advance(self, seconds: float) -> float:
        """Move virtual time forward (e.g. to place a command's receipt in the period); returns now()."""
        if not (math.isfinite(seconds) and seconds >= 0):
            raise CoreError(f"virtual clock advance({seconds!r}): expected a finite number >= 0", code=OUT_OF_RANGE)
        self._now += seconds
        return self._now

    def inject_slow(self, swap_index: int, missed_vsyncs: int) -> None:
        """Make swap number `swap_index` (0-based) land `missed_vsyncs` vsyncs later than it would."""
        if swap_index < self._swaps or missed_vsyncs < 1:
            raise CoreError(
                f"virtual clock inject_slow({swap_index}, {missed_vsyncs}): expected a future swap "
                f"(>= {self._swaps}) and missed_vsyncs >= 1",
                code=OUT_OF_RANGE,
            )
        self._slow[swap_index] = missed_vsyncs

    def inject_stall(self, swap_index: int, seconds: float) -> None:
        """Block the thread for `seconds` of virtual time just before swap number `swap_index`."""
        if swap_index < self._swaps or not (math.isfinite(seconds) and seconds > 0):
            raise CoreError(
                f"virtual clock inject_stall({swap_index}, {seconds!r}): expected a future swap "
                f"(>= {self._swaps}) and seconds > 0",
                code=OUT_OF_RANGE,
            )
        self._stalls[swap_index] = seconds

    def next_vsync(self) -> VsyncTarget:
        return self._grid.target(self._now)

    def queue(self) -> None:
        """Nothing: each swap lands from the time it is made, so injected stalls model a late thread."""

    def swap(self) -> Flip:
        index = self._swaps
        self._swaps += 1
        if self._present is not None:
            self._present()
        self._now += self._draw_s + self._stalls.pop(index, 0.0)
        vsync = self._grid.first_after(self._now) + self._slow.pop(index, 0)
        self._grid.last_vsync = vsync
        self._now = self._grid.time_of(vsync)
        return Flip(t_flip=self._now, vsync=vsync if self._counts else None)


class PacedClock:
    """A wall-clock vsync grid for outputs without vsync (offscreen EGL, Xvfb); see the module docstring.

    The grid starts at `t0_s` (default: the time source's reading at construction).
    """

    def __init__(
        self,
        refresh_hz: float,
        *,
        time_fn: Callable[[], float] = time.monotonic,
        sleep_fn: Callable[[float], None] = time.sleep,
        t0_s: float | None = None,
        present: Callable[[], None] | None = None,
    ) -> None:
        self._time = time_fn
        self._sleep = sleep_fn
        self._grid = _Grid(time_fn() if t0_s is None else t0_s, _check_refresh(refresh_hz))
        self._present = present
        self._queued: int | None = None  # the vsync a queued image flips on

    @property
    def period_s(self) -> float:
        return self._grid.period_s

    @property
    def measures_display(self) -> bool:
        return False

    @property
    def last_vsync(self) -> int:
        return self._grid.last_vsync

    def now(self) -> float:
        return self._time()

    def next_vsync(self) -> VsyncTarget:
        if self._queued is not None:  # what is drawn now goes on screen after the queued image
            vsync = self._queued + 1
            return VsyncTarget(vsync=vsync, t_predicted=self._grid.time_of(vsync), period_s=self._grid.period_s)
        return self._grid.target(self._time())

    def queue(self) -> None:
        if self._queued is None:
            if self._present is not None:
                self._present()
            self._queued = self._grid.first_after(self._time())

    def swap(self) -> Flip:
        self.queue()
        vsync = typing.cast(int, self._queued)
        self._queued = None
        deadline = self._grid.time_of(vsync)
        while (remaining := deadline - self._time()) > 0:
            self._sleep(remaining)
        # However late this thread woke, the image was finished before `deadline`: it flipped then.
        self._grid.last_vsync = vsync
        return Flip(t_flip=deadline, vsync=vsync)
