"""The clocks: the virtual clock's exact grid and faults, the paced clock on an injected time source,
and the `at` rule of VsyncTarget."""

from __future__ import annotations

import itertools

import pytest

from presenter.core import CoreError, PacedClock, VirtualClock, VsyncTarget

P = 1 / 60


class FakeTime:
    """A time source whose sleep advances it (by the asked time plus an optional oversleep)."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t
        self.sleeps: list[float] = []
        self.oversleep = 0.0

    def time(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.t += seconds + self.oversleep


def test_virtual_swaps_land_on_consecutive_vsyncs_at_exact_multiples_of_the_period() -> None:
    clock = VirtualClock(60.0, t0_s=10.0)
    flips = [clock.swap() for _ in range(5)]
    assert [f.vsync for f in flips] == [1, 2, 3, 4, 5]
    assert [f.t_flip for f in flips] == [10.0 + k * clock.period_s for k in range(1, 6)]
    assert clock.now() == flips[-1].t_flip  # a swap returns on its vsync


def test_virtual_next_vsync_follows_now_at_any_phase() -> None:
    for phase, expected in ((0.0, 2), (0.3, 2), (0.99, 2), (1.2, 3), (2.7, 4)):
        clock = VirtualClock(60.0)
        clock.swap()  # on vsync 1
        clock.advance(phase * P)
        target = clock.next_vsync()
        assert (target.vsync, target.t_predicted) == (expected, clock.vsync_time(expected)), phase


def test_virtual_slow_frame_lands_that_many_vsyncs_late() -> None:
    clock = VirtualClock(60.0)
    clock.inject_slow(2, 3)
    assert [clock.swap().vsync for _ in range(4)] == [1, 2, 6, 7]


def test_virtual_stall_blocks_before_the_swap() -> None:
    clock = VirtualClock(60.0)
    clock.inject_stall(1, 2.5 * P)  # issued 2.5 periods after vsync 1: lands on vsync 4
    assert [clock.swap().vsync for _ in range(3)] == [1, 4, 5]


def test_virtual_draw_time_past_a_period_misses_every_other_vsync() -> None:
    clock = VirtualClock(60.0, draw_s=1.2 * P)
    assert [clock.swap().vsync for _ in range(3)] == [2, 4, 6]


def test_virtual_clock_without_counts_gives_only_times() -> None:
    clock = VirtualClock(60.0, counts=False)
    flip = clock.swap()
    assert flip.vsync is None and flip.t_flip == clock.vsync_time(1)


def test_virtual_refuses_bad_fault_injection_and_time_travel() -> None:
    clock = VirtualClock(60.0)
    clock.swap()
    with pytest.raises(CoreError, match=r"inject_slow\(0, 1\): expected a future swap \(>= 1\)") as info:
        clock.inject_slow(0, 1)
    assert info.value.code == "out_of_range"
    with pytest.raises(CoreError, match=r"inject_stall\(3, 0\.0\).*seconds > 0"):
        clock.inject_stall(3, 0.0)
    with pytest.raises(CoreError, match=r"advance\(-0\.001\): expected a finite number >= 0"):
        clock.advance(-0.001)
    with pytest.raises(CoreError, match=r"refresh_hz = 0: expected a finite number > 0"):
        VirtualClock(0)


def test_paced_clock_sleeps_to_the_next_boundary_and_counts_vsyncs() -> None:
    fake = FakeTime(100.0)
    clock = PacedClock(60.0, time_fn=fake.time, sleep_fn=fake.sleep)
    flips = []
    for work in (0.004, 0.0, 0.010, 0.016):  # drawing time before each swap, all under a period
        fake.t += work
        flips.append(clock.swap())
    assert [f.vsync for f in flips] == [1, 2, 3, 4]
    assert [f.t_flip for f in flips] == [100.0 + k * clock.period_s for k in range(1, 5)]
    assert all(b.t_flip > a.t_flip for a, b in itertools.pairwise(flips))
    assert all(s > 0 for s in fake.sleeps)


def test_paced_clock_flips_on_the_boundary_fixed_before_a_late_wakeup() -> None:
    # A display flips a finished image on the next vblank whether or not the program is running:
    # oversleeping delays the thread, not that flip; the image after it is what comes late.
    fake = FakeTime(0.0)
    clock = PacedClock(60.0, time_fn=fake.time, sleep_fn=fake.sleep)
    assert clock.swap().vsync == 1
    fake.oversleep = 2.2 * P  # the process was descheduled while it slept towards vsync 2
    late = clock.swap()
    assert (late.vsync, late.t_flip) == (2, clock.period_s * 2)
    assert fake.t > clock.period_s * 4  # it woke after vsync 4's time
    fake.oversleep = 0.0
    assert clock.swap().vsync == 5  # the next image could only make vsync 5: 3 and 4 are missed refreshes


def test_paced_clock_queued_image_flips_on_time_while_the_thread_works_past_the_boundary() -> None:
    presented: list[float] = []
    fake = FakeTime(0.0)
    clock = PacedClock(60.0, time_fn=fake.time, sleep_fn=fake.sleep, t0_s=0.0, present=lambda: presented.append(fake.t))
    clock.swap()  # vsync 1
    fake.t += 0.004
    clock.queue()  # drawn 4 ms into the period: final, presented now
    clock.queue()  # a second call changes nothing
    assert presented == [0.0, P + 0.004]  # the first swap presented at once
    assert clock.next_vsync().vsync == 3  # an image drawn now follows the queued one
    fake.t += 1.2 * P  # commands and uploads ran past vsync 2
    flip = clock.swap()
    assert (flip.vsync, flip.t_flip) == (2, 2 * P) and len(presented) == 2  # not presented again
    assert clock.next_vsync().vsync == 3 and clock.swap().vsync == 3


def test_paced_clock_image_finished_after_a_boundary_lands_on_the_next() -> None:
    fake = FakeTime(0.0)
    clock = PacedClock(60.0, time_fn=fake.time, sleep_fn=fake.sleep, t0_s=0.0, present=lambda: fake.sleep(1.3 * P))
    assert clock.swap().vsync == 2  # presenting (finishing the drawing) took until after vsync 1


def test_paced_clock_work_past_a_boundary_moves_the_target() -> None:
    fake = FakeTime(0.0)
    clock = PacedClock(60.0, time_fn=fake.time, sleep_fn=fake.sleep, t0_s=0.0)
    clock.swap()
    fake.t += 1.5 * P  # drawing took 1.5 periods
    assert clock.next_vsync().vsync == 3
    assert clock.swap().vsync == 3


def test_vsync_for_picks_the_nearest_vsync_to_at() -> None:
    target = VsyncTarget(vsync=10, t_predicted=1.0, period_s=P)
    assert target.vsync_for(target.time_of(15)) == 15
    assert target.vsync_for(target.time_of(15) + 0.49 * P) == 15
    assert target.vsync_for(target.time_of(15) + 0.51 * P) == 16
    assert target.vsync_for(target.time_of(15) - 0.49 * P) == 15
    assert target.vsync_for(target.time_of(15) - 0.51 * P) == 14
    assert target.vsync_for(target.time_of(7)) == 7  # in the past: the caller decides


def test_paced_clock_on_the_real_monotonic_clock_counts_increasing_vsyncs() -> None:
    clock = PacedClock(1000.0)  # 1 ms periods keep this fast; no time is asserted, only order
    flips = [clock.swap() for _ in range(3)]
    assert all(b.vsync is not None and a.vsync is not None and b.vsync > a.vsync for a, b in itertools.pairwise(flips))
    assert all(b.t_flip > a.t_flip for a, b in itertools.pairwise(flips))
    assert clock.now() >= flips[-1].t_flip
