"""The swap clock and the choice of clock, on an injected display and time source (no window, no sleeps)."""

from __future__ import annotations

import math
import random

import pytest

from presenter.core import PacedClock, VirtualClock
from presenter.errors import OutputError
from presenter.output.swap_clock import SwapClock, check_refresh, measure_refresh, pick_clock
from presenter.rig import load_rig, resolve_rig, with_overrides


class FakeDisplay:
    """A display with vsyncs every `period_s` from t=0: finish() returns (time moves) on the first vsync
    after the swap plus a latency; `vsync=False` makes swaps return at once, as under Xvfb."""

    def __init__(self, refresh_hz: float, *, vsync: bool = True, jitter_s: float = 0.0, seed: int = 1) -> None:
        self.period_s = 1.0 / refresh_hz
        self.vsync = vsync
        self.t = 1.0
        self.jitter_s = jitter_s
        self.random = random.Random(seed)
        self.presents = 0
        self.last_vsync = math.floor(self.t / self.period_s)
        self.monitor_refresh_hz = round(refresh_hz) if vsync else 0

    def time(self) -> float:
        return self.t

    def present(self) -> None:
        self.presents += 1

    def finish(self) -> None:
        if self.vsync:
            self.last_vsync = max(self.last_vsync + 1, math.floor(self.t / self.period_s) + 1)
            self.t = self.last_vsync * self.period_s + self.random.uniform(0, self.jitter_s)
        else:
            self.t += 0.0002

    def busy(self, seconds: float) -> None:
        self.t += seconds


def rig(**overrides: object):  # type: ignore[no-untyped-def]
    base = load_rig(resolve_rig("preview-window"))  # window, 60 Hz, [clock] kind = swap
    return with_overrides(base, overrides) if overrides else base


def test_measured_period_is_the_median_swap_interval() -> None:
    display = FakeDisplay(60.0, jitter_s=0.0003)

    def swap() -> float:
        display.present()
        display.finish()
        if display.presents == 20:
            display.busy(0.05)  # one stall: the median ignores it
        return display.time()

    measurement = measure_refresh(swap, swaps=30, warmup=3)
    assert display.presents == 3 + 31 and len(measurement.intervals_s) == 30
    assert abs(measurement.period_s - 1 / 60) < 0.0004
    assert max(measurement.intervals_s) > 0.05 and measurement.t_last_s == display.t
    assert measurement.waits_for_vsync(60.0) and not measurement.waits_for_vsync(20.0)  # under half a 20 Hz period


def test_a_refresh_within_the_tolerance_passes_and_beyond_it_refuses_with_the_figures() -> None:
    display = FakeDisplay(59.94)

    def swap() -> float:
        display.present()
        display.finish()
        return display.time()

    measured = measure_refresh(swap, swaps=10)
    check_refresh(measured, refresh_hz=60.0, tolerance=0.01)  # 0.1 % off: fine
    with pytest.raises(OutputError) as refused:
        check_refresh(measured, refresh_hz=60.0, tolerance=0.0005, where="rig 'lab.toml'")
    message = str(refused.value)
    assert message.startswith("rig 'lab.toml' [display] refresh_hz = 60: the display runs at 59.940 Hz")
    assert "0.10% off, more than refresh_tolerance = 0.05%" in message
    assert "allow the mismatch (--allow-refresh-mismatch)" in message
    check_refresh(measured, refresh_hz=60.0, tolerance=0.0005, allow_mismatch=True)  # allowed: no error


def test_swap_clock_counts_vsyncs_from_flip_intervals_and_predicts_the_next() -> None:
    display = FakeDisplay(100.0)
    display.finish()  # on a vsync, as after the measurement
    clock = SwapClock(display.present, display.finish, period_s=0.01, time_fn=display.time, t_last_flip_s=display.t)
    start = display.t
    target = clock.next_vsync()
    assert (target.vsync, target.t_predicted) == (1, pytest.approx(start + 0.01))
    flips = [clock.swap() for _ in range(3)]
    assert [f.vsync for f in flips] == [1, 2, 3]
    assert [f.t_flip for f in flips] == pytest.approx([start + 0.01 * k for k in (1, 2, 3)])
    display.busy(0.015)  # drawing took 1.5 periods: the swap misses vsync 4
    assert clock.next_vsync().vsync == 5
    assert clock.swap().vsync == 5
    assert display.presents == 4 and clock.now() == display.t and clock.period_s == 0.01


def test_swap_clock_refuses_a_bad_period() -> None:
    with pytest.raises(OutputError, match=r"swap clock period 0.0 s: expected a finite number > 0"):
        SwapClock(lambda: None, lambda: None, period_s=0.0)


def test_pick_clock_uses_the_swap_clock_at_the_measured_period_on_a_real_display() -> None:
    display = FakeDisplay(60.0, jitter_s=0.0002)
    choice = pick_clock(rig(), display, time_fn=display.time, sleep_fn=display.busy, swaps=20)
    assert choice.kind == "swap" and isinstance(choice.clock, SwapClock)
    assert choice.measurement is not None and abs(choice.clock.period_s - 1 / 60) < 0.0003
    assert "vsync measured: median swap interval" in choice.reason and "reports 60 Hz" in choice.reason
    before = display.presents
    assert choice.clock.swap().vsync == 1 and display.presents == before + 1


def test_pick_clock_falls_back_to_pacing_where_swaps_do_not_wait(caplog: pytest.LogCaptureFixture) -> None:
    display = FakeDisplay(60.0, vsync=False)
    choice = pick_clock(rig(), display, time_fn=display.time, sleep_fn=display.busy, swaps=20)
    assert choice.kind == "paced" and isinstance(choice.clock, PacedClock)
    assert choice.reason.startswith("no vsync: swaps return at once (median swap interval 0.200 ms")
    assert "the monitor reports 0 Hz (Xvfb or a virtual display?); pacing with the wall clock at 60 Hz" in choice.reason
    assert "clock: paced instead of swap: no vsync" in caplog.text
    before = display.presents
    flip = choice.clock.swap()  # paced: presents through the display, then sleeps to the period boundary
    assert display.presents == before + 1 and flip.t_flip == pytest.approx(display.t)


def test_pick_clock_falls_back_to_pacing_where_drawing_alone_slows_swaps_on_a_monitor_without_a_rate() -> None:
    display = FakeDisplay(60.0, vsync=False)
    display.finish = lambda: display.busy(0.0084)  # type: ignore[method-assign]  # a loaded Xvfb: 119 Hz
    choice = pick_clock(rig(), display, time_fn=display.time, sleep_fn=display.busy, swaps=20)
    assert choice.kind == "paced" and isinstance(choice.clock, PacedClock)
    assert choice.reason.startswith("no vsync: swaps do not keep the rig's rate (median swap interval 8.400 ms")
    assert "the monitor reports 0 Hz" in choice.reason


def test_pick_clock_refuses_a_display_at_another_rate_unless_allowed() -> None:
    display = FakeDisplay(50.0)
    with pytest.raises(OutputError, match=r"refresh_hz = 60: the display runs at 50.000 Hz .* 16.67% off"):
        pick_clock(rig(), display, time_fn=display.time, sleep_fn=display.busy, swaps=10)
    wider = rig(**{"display.refresh_tolerance": 0.2})
    assert pick_clock(wider, display, time_fn=display.time, sleep_fn=display.busy, swaps=10).kind == "swap"
    allowed = pick_clock(
        rig(), display, allow_refresh_mismatch=True, time_fn=display.time, sleep_fn=display.busy, swaps=10
    )
    assert allowed.kind == "swap" and allowed.clock.period_s == pytest.approx(0.02)


def test_pick_clock_takes_paced_and_virtual_rigs_as_they_are() -> None:
    display = FakeDisplay(60.0)
    paced = pick_clock(rig(**{"clock.kind": "paced"}), display, time_fn=display.time, sleep_fn=display.busy)
    assert paced.kind == "paced" and isinstance(paced.clock, PacedClock) and display.presents == 0
    virtual = pick_clock(rig(**{"clock.kind": "virtual"}), display)
    assert virtual.kind == "virtual" and isinstance(virtual.clock, VirtualClock)
    assert virtual.clock.swap().vsync == 1 and display.presents == 1
    offscreen = pick_clock(load_rig(resolve_rig("offscreen")), None, time_fn=display.time, sleep_fn=display.busy)
    assert offscreen.kind == "paced"
