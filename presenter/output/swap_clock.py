"""The swap clock: `presenter.core.Clock` for a real display, and the choice of clock for a rig.

    choice = pick_clock(rig, output)      # measures the refresh; OutputError on a mismatch with the rig
    clock = choice.clock                  # SwapClock on a real display, PacedClock where swaps do not wait

`SwapClock.swap()` presents (the window's buffer swap, swap interval 1), waits with glFinish until the
swap has happened, and takes `time.monotonic()` as the flip time. There is no hardware vsync counter:
the vsync count advances by the number of periods since the last flip (`vsyncs_elapsed`), so a frame
that took two refreshes shows as a gap the core reports as a missed refresh.

At start, `measure_refresh` swaps N times and takes the median interval as the period. It is checked
against the rig's `refresh_hz` with the rig's `refresh_tolerance` (1 % by default): a display running at
another rate refuses to run (OutputError with both figures) unless the mismatch is allowed, when the
measured period is used. Where swaps return at once (Xvfb, a virtual display, vsync forced off in the
driver; the monitor typically reports 0 Hz) there is no vsync to time against: `pick_clock` says so in
the log and falls back to `PacedClock` at the rig's rate. So it does where the monitor reports 0 Hz
and the swaps, slowed only by drawing on a loaded machine, are off the rig's rate. Time and the swap
are injectable, so all of this is tested without a display and without wall-clock assertions.
"""

from __future__ import annotations

import logging
import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

from presenter.core import Clock, Flip, PacedClock, VirtualClock, VsyncTarget, vsyncs_elapsed
from presenter.errors import OutputError
from presenter.rig import Rig

__all__ = [
    "MEASURE_SWAPS",
    "ClockChoice",
    "RefreshMeasurement",
    "SwapClock",
    "SwapTarget",
    "check_refresh",
    "measure_refresh",
    "pick_clock",
]

log = logging.getLogger(__name__)

MEASURE_SWAPS = 40  # intervals measured at start (after a few warm-up swaps)
WARMUP_SWAPS = 5
NO_VSYNC_FRACTION = 0.5  # a median interval under half the rig's period: swaps do not wait for a vsync


class SwapTarget(Protocol):
    """What the swap clock drives: a window output (`presenter.output.window.WindowOutput`)."""

    def present(self) -> None: ...
    def finish(self) -> None: ...
    @property
    def monitor_refresh_hz(self) -> int: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class RefreshMeasurement:
    """Swap intervals measured at start; `period_s` is their median, `t_last_s` the last swap's time."""

    intervals_s: tuple[float, ...]
    period_s: float
    t_last_s: float

    @property
    def refresh_hz(self) -> float:
        return 1.0 / self.period_s if self.period_s > 0 else math.inf

    def waits_for_vsync(self, refresh_hz: float) -> bool:
        """Whether swaps waited for something like a vsync (False: they returned at once)."""
        return self.period_s >= NO_VSYNC_FRACTION / refresh_hz

    def describe(self) -> str:
        return f"median swap interval {self.period_s * 1e3:.3f} ms ({self.refresh_hz:.3f} Hz) over {len(self.intervals_s)} swaps"


def measure_refresh(
    swap: Callable[[], float], *, swaps: int = MEASURE_SWAPS, warmup: int = WARMUP_SWAPS
) -> RefreshMeasurement:
    """Swap `warmup + swaps + 1` times (`swap` presents, waits and returns the time) and take the median."""
    if swaps < 1 or warmup < 0:
        raise OutputError(f"refresh measurement of {swaps} swaps after {warmup}: expected swaps >= 1, warmup >= 0")
    for _ in range(warmup):
        swap()
    times = [swap() for _ in range(swaps + 1)]
    intervals = tuple(b - a for a, b in zip(times, times[1:], strict=False))
    return RefreshMeasurement(intervals_s=intervals, period_s=statistics.median(intervals), t_last_s=times[-1])


def check_refresh(
    measurement: RefreshMeasurement,
    *,
    refresh_hz: float,
    tolerance: float,
    allow_mismatch: bool = False,
    where: str = "rig",
) -> None:
    """OutputError when the measured rate is further than `tolerance` (relative) from `refresh_hz`."""
    deviation = abs(measurement.refresh_hz - refresh_hz) / refresh_hz
    if deviation <= tolerance:
        return
    message = (
        f"{where} [display] refresh_hz = {refresh_hz:g}: the display runs at {measurement.refresh_hz:.3f} Hz "
        f"({measurement.describe()}), {deviation:.2%} off, more than refresh_tolerance = {tolerance:.2%}"
    )
    if not allow_mismatch:
        raise OutputError(
            f"{message}; set the display to {refresh_hz:g} Hz, or correct refresh_hz in the rig, "
            f"or allow the mismatch (--allow-refresh-mismatch) to run at the measured rate"
        )
    log.warning("%s; running at the measured rate, as allowed", message)


class SwapClock:
    """The Clock of a real display: swap (interval 1), glFinish, `time.monotonic()`; see the module docstring.

    `t_last_flip_s` anchors the vsync grid (vsync 0): the time of the last swap before the clock starts
    (the last swap of the measurement), or now.
    """

    def __init__(
        self,
        present: Callable[[], None],
        finish: Callable[[], None],
        *,
        period_s: float,
        time_fn: Callable[[], float] = time.monotonic,
        t_last_flip_s: float | None = None,
    ) -> None:
        if not (math.isfinite(period_s) and period_s > 0):
            raise OutputError(f"swap clock period {period_s!r} s: expected a finite number > 0")
        self._present = present
        self._finish = finish
        self._period_s = period_s
        self._time = time_fn
        self._last_t = time_fn() if t_last_flip_s is None else t_last_flip_s
        self._last_vsync = 0

    @property
    def period_s(self) -> float:
        return self._period_s

    @property
    def measures_display(self) -> bool:
        return True  # flip times are the display's swaps, its vsync

    @property
    def last_vsync(self) -> int:
        return self._last_vsync

    def now(self) -> float:
        return self._time()

    def next_vsync(self) -> VsyncTarget:
        """The first vsync after now on the grid of the last flip."""
        steps = max(1, math.floor((self._time() - self._last_t) / self._period_s) + 1)
        return VsyncTarget(
            vsync=self._last_vsync + steps, t_predicted=self._last_t + steps * self._period_s, period_s=self._period_s
        )

    def queue(self) -> None:
        """Nothing: the buffer swap and its timestamp belong together in `swap()` on a real display."""

    def swap(self) -> Flip:
        self._present()
        self._finish()
        t_flip = self._time()
        self._last_vsync += vsyncs_elapsed(t_flip - self._last_t, self._period_s)
        self._last_t = t_flip
        return Flip(t_flip=t_flip, vsync=self._last_vsync)


ClockKindUsed = Literal["swap", "paced", "virtual"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ClockChoice:
    """The clock picked for a rig and output, which kind it is, and why (for logs and status replies)."""

    clock: Clock
    kind: ClockKindUsed
    reason: str
    measurement: RefreshMeasurement | None = None


def pick_clock(
    rig: Rig,
    target: SwapTarget | None,
    *,
    allow_refresh_mismatch: bool = False,
    time_fn: Callable[[], float] = time.monotonic,
    sleep_fn: Callable[[float], None] = time.sleep,
    swaps: int = MEASURE_SWAPS,
) -> ClockChoice:
    """The clock for `rig` driving `target` (a window output; None offscreen), logging why.

    [clock] kind = virtual or paced is taken as it is (presenting through `target` where there is one).
    kind = swap measures the refresh through `target`: on a display that waits for vsync the result is
    a SwapClock at the measured period (OutputError if it is off the rig's rate beyond the tolerance,
    unless `allow_refresh_mismatch`); where swaps return at once it falls back to a PacedClock.
    """
    refresh_hz = rig.display.refresh_hz
    kind = rig.clock.kind
    present = target.present if target is not None else None
    if kind == "virtual":
        choice = ClockChoice(
            clock=VirtualClock(refresh_hz, present=present), kind="virtual", reason="rig [clock] kind = 'virtual'"
        )
    elif kind == "paced" or target is None:
        reason = "rig [clock] kind = 'paced'" if kind == "paced" else "no window to swap: pacing with the wall clock"
        choice = ClockChoice(
            clock=PacedClock(refresh_hz, time_fn=time_fn, sleep_fn=sleep_fn, present=present),
            kind="paced",
            reason=reason,
        )
    else:
        choice = _measured(rig, target, allow_refresh_mismatch, time_fn, sleep_fn, swaps)
    if choice.kind != rig.clock.kind:
        log.warning("clock: %s instead of %s: %s", choice.kind, rig.clock.kind, choice.reason)
    else:
        log.info("clock: %s (%s)", choice.kind, choice.reason)
    return choice


def _measured(
    rig: Rig,
    target: SwapTarget,
    allow_mismatch: bool,
    time_fn: Callable[[], float],
    sleep_fn: Callable[[float], None],
    swaps: int,
) -> ClockChoice:
    refresh_hz = rig.display.refresh_hz
    reported = target.monitor_refresh_hz

    def swap() -> float:
        target.present()
        target.finish()
        return time_fn()

    measurement = measure_refresh(swap, swaps=swaps)
    waits = measurement.waits_for_vsync(refresh_hz)
    off_rate = abs(measurement.refresh_hz - refresh_hz) / refresh_hz > rig.display.refresh_tolerance
    if not waits or (off_rate and reported == 0):
        # Swaps that return at once have no vsync to time against. Nor, on a loaded machine, do swaps
        # slowed only by drawing on a monitor that reports no rate (Xvfb): off the rig's rate, they
        # measure the load, not a display, which would refuse a display at another rate.
        how = "do not keep the rig's rate" if waits else "return at once"
        reason = (
            f"no vsync: swaps {how} ({measurement.describe()}) and the monitor reports "
            f"{reported} Hz (Xvfb or a virtual display?); pacing with the wall clock at {refresh_hz:g} Hz"
        )
        return ClockChoice(
            clock=PacedClock(refresh_hz, time_fn=time_fn, sleep_fn=sleep_fn, present=target.present),
            kind="paced", reason=reason, measurement=measurement,
        )  # fmt: skip
    check_refresh(
        measurement, refresh_hz=refresh_hz, tolerance=rig.display.refresh_tolerance,
        allow_mismatch=allow_mismatch, where=f"rig {rig.source!r}",
    )  # fmt: skip
    clock = SwapClock(
        target.present,
        target.finish,
        period_s=measurement.period_s,
        time_fn=time_fn,
        t_last_flip_s=measurement.t_last_s,
    )
    reason = f"vsync measured: {measurement.describe()}; the monitor reports {reported} Hz"
    return ClockChoice(clock=clock, kind="swap", reason=reason, measurement=measurement)
