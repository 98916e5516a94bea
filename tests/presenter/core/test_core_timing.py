"""Trial timing on the virtual clock: holds, onsets (now and `at`), ranges, loops, stop, stalls, the log.

Every expected figure is worked out from the rule it tests (vsync k is at k / 60 s; the first swap lands
on vsync 1), never copied from the core's output.
"""

from __future__ import annotations

from typing import Any

import pytest

from presenter.core import FrameFlip, FrameMissed, PresenterCore, StimulusInfo, TrialEnd, TrialOnset, VirtualClock
from tests.presenter.core.driver import Step, make_core, refresh, run, run_until_end, shown_frames

GRASP = StimulusInfo(stimulus_id="grasp", frame_count=10, fps=30.0)  # held 2 refreshes at 60 Hz
P = 1 / 60


def _start(clock: VirtualClock, idle: int = 3, trial_id: str | int = "t1", **arm: Any) -> tuple[PresenterCore, Step]:
    """A core with GRASP armed as `trial_id` after `idle` blank refreshes; returns (core, last idle step)."""
    core = make_core(GRASP)
    steps = run(core, clock, idle)
    core.arm("grasp", trial_id=trial_id, **arm)
    return core, steps[-1]


def _onset(steps: list[Step]) -> TrialOnset:
    (onset,) = [e for s in steps for e in s.events if isinstance(e, TrialOnset)]
    assert isinstance(onset, TrialOnset)
    return onset


def test_each_frame_is_held_exactly_two_refreshes_at_60_hz_30_fps() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    steps, end = run_until_end(core, clock)
    assert shown_frames(steps) == [f for f in range(10) for _ in range(2)]
    onset = _onset(steps)
    flips = [e for s in steps for e in s.events if isinstance(e, FrameFlip)]
    assert [f.vsync for f in flips] == list(range(onset.vsync, onset.vsync + 20))
    assert end.vsync == onset.vsync + 20 and end.reason == "completed"
    assert end.t_end - onset.t_flip == pytest.approx(10 / 30)
    assert end.frames_shown == 10 and end.missed_refreshes == 0
    assert steps[-1].plan.content == "blank"  # the frame after the last is background


@pytest.mark.parametrize("phase", [0.0, 0.05, 0.5, 0.95, 0.999])
def test_play_now_starts_on_the_first_vsync_after_the_command(phase: float) -> None:
    clock = VirtualClock(60.0)
    core, last = _start(clock)
    clock.advance(phase * P)  # the command arrives at this phase of the refresh after vsync 3
    t_received = clock.now()
    result = core.play("t1", t_received=t_received, next_vsync=clock.next_vsync())
    assert result.target_vsync == last.flip.vsync + 1 == 4 and not result.late
    steps = run(core, clock, 2)
    onset = _onset(steps)
    assert (onset.vsync, onset.t_flip, onset.late_refreshes) == (4, clock.vsync_time(4), 0)
    assert onset.t_received == t_received and onset.at is None
    assert onset.t_flip > t_received >= clock.vsync_time(3)
    assert steps[0].plan.onset and steps[0].plan.content == "frame" and steps[0].plan.trial_id == "t1"


def test_a_command_processed_after_a_vsync_went_by_starts_on_the_next_one() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    clock.advance(1.4 * P)  # the loop was busy past vsync 4: the first vsync after the command is 5
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    onset = _onset(run(core, clock, 2))
    assert (onset.target_vsync, onset.vsync, onset.late_refreshes) == (5, 5, 0)


@pytest.mark.parametrize(("ahead", "offset"), [(1, 0.0), (2, 0.0), (30, 0.0), (600, 0.0), (12, 0.4), (12, -0.4)])
def test_play_at_starts_exactly_on_the_vsync_for_that_time(ahead: int, offset: float) -> None:
    clock = VirtualClock(60.0)
    core, last = _start(clock)
    target = last.flip.vsync + ahead
    at = clock.vsync_time(target) + offset * P  # within half a period of vsync `target`
    clock.advance(0.3 * P)
    result = core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync(), at=at)
    assert (result.target_vsync, result.t_target, result.late) == (
        target,
        pytest.approx(clock.vsync_time(target)),
        False,
    )
    steps = run(core, clock, ahead + 1)
    assert all(s.plan.content == "blank" for s in steps[: ahead - 1])  # nothing before the onset
    assert core.state == "playing"
    onset = _onset(steps)
    assert (onset.vsync, onset.t_flip, onset.at) == (target, clock.vsync_time(target), at)


def test_play_at_a_time_already_past_starts_on_the_next_vsync_and_warns() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock, idle=10, trial_id="late")
    at = clock.vsync_time(6)
    result = core.play("late", t_received=clock.now(), next_vsync=clock.next_vsync(), at=at)
    assert result.late and result.target_vsync == 11
    (warning,) = result.warnings
    assert warning == (
        f"play trial 'late' at {at:.6f} s: already past (its vsync 6 was at {at:.6f} s); "
        f"starting on the next vsync 11 at {clock.vsync_time(11):.6f} s"
    )
    assert _onset(run(core, clock, 1)).vsync == 11


def test_start_and_end_frames_are_inclusive() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock, start_frame=3, end_frame=6)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    steps, end = run_until_end(core, clock)
    assert shown_frames(steps) == [3, 3, 4, 4, 5, 5, 6, 6]
    assert end.log.start_frame == 3 and end.log.end_frame == 6 and end.frames_shown == 4


def test_loops_repeat_the_range_and_number_positions_across_loops() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock, start_frame=7, loops=3)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    steps, end = run_until_end(core, clock)
    assert shown_frames(steps) == [7, 7, 8, 8, 9, 9] * 3
    flips = [e for s in steps for e in s.events if isinstance(e, FrameFlip)]
    assert [f.position for f in flips[::2]] == list(range(9))
    assert [f.loop for f in flips[::2]] == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert [f.photodiode for f in flips[:6]] == [True, True, False, False, True, True]
    assert end.frames_shown == 9 and end.log.positions_planned == 9


@pytest.mark.parametrize("mode", ["blank", "hold"])
def test_stop_ends_the_trial_on_the_next_vsync(mode: str) -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    shown = run(core, clock, 5)  # frames 0, 0, 1, 1, 2
    clock.advance(0.6 * P)
    t_stop = clock.now()
    assert core.stop(t_received=t_stop, then=mode) == "t1"
    assert core.state == "idle"
    after = run(core, clock, 3)
    (end,) = after[0].of(TrialEnd)
    assert isinstance(end, TrialEnd)
    stop_vsync = shown[-1].flip.vsync + 1
    assert (end.reason, end.vsync, end.t_end) == ("stopped", stop_vsync, clock.vsync_time(stop_vsync))
    assert end.frames_shown == 3 and end.log.t_stop_received == t_stop
    assert not any(s.of(FrameFlip) for s in after)
    if mode == "blank":
        assert [s.plan.content for s in after] == ["blank"] * 3
    else:
        assert [(s.plan.content, s.plan.left_frame, s.plan.right_frame) for s in after] == [("hold", 2, 2)] * 3
        assert all(s.plan.trial_id is None and not s.plan.photodiode for s in after)
        core.blank()
        assert refresh(core, clock).plan.content == "blank"


def test_stop_before_a_scheduled_onset_cancels_the_trial() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync(), at=clock.vsync_time(40))
    run(core, clock, 5)
    core.stop(then="hold")
    (end,) = refresh(core, clock).of(TrialEnd)
    assert isinstance(end, TrialEnd)
    assert end.frames_shown == 0 and end.log.onset_vsync is None and end.log.duration_s == 0.0


def test_stop_then_play_in_one_batch_ends_one_trial_and_starts_the_next_on_the_same_vsync() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    run(core, clock, 4)
    core.stop(then="hold")
    core.arm("grasp", trial_id="t2", start_frame=5)
    core.play("t2", t_received=clock.now(), next_vsync=clock.next_vsync())
    step = refresh(core, clock)
    kinds = [type(e).__name__ for e in step.events]
    assert kinds == ["TrialEnd", "TrialOnset", "FrameFlip"]
    end, onset = step.events[0], step.events[1]
    assert isinstance(end, TrialEnd) and isinstance(onset, TrialOnset)
    assert (end.trial_id, onset.trial_id, end.vsync) == ("t1", "t2", onset.vsync)
    steps, end2 = run_until_end(core, clock)
    assert steps[-1].plan.content == "blank"  # t1's hold does not come back after t2


def test_an_injected_slow_frame_is_reported_with_the_vsyncs_and_frames_it_hit() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    onset_swap = clock.swaps
    a = clock.last_vsync + 1  # the onset vsync
    # the 4th trial swap (refresh 3: frame 1's second refresh) lands 2 vsyncs late, on a + 5
    clock.inject_slow(onset_swap + 3, 2)
    steps, end = run_until_end(core, clock)
    (miss,) = [e for s in steps for e in s.events if isinstance(e, FrameMissed)]
    assert isinstance(miss, FrameMissed)
    assert miss.vsync == a + 5 and miss.t_flip == clock.vsync_time(a + 5)
    assert miss.missed_vsyncs == (a + 3, a + 4) and miss.missed_refreshes == 2
    assert miss.frames_hit == (1, 2)  # refresh 3 had frame 1, refresh 4 frame 2
    # locked to the vsync grid: frame 2 (refreshes 4, 5) was never shown, the trial ends on time
    assert shown_frames(steps) == [0, 0, 1, 1] + [f for f in range(3, 10) for _ in range(2)]
    assert (end.vsync, end.missed_refreshes, end.frames_shown) == (a + 20, 2, 9)
    late = [f for f in end.log.flips if f.vsync != f.planned_vsync]
    assert [(f.planned_vsync, f.vsync, f.frame) for f in late] == [(a + 3, a + 5, 1)]
    assert core.status().missed_refreshes == 2


def test_a_stall_is_reported_at_the_right_vsync_and_frame() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    a = clock.last_vsync + 1
    clock.inject_stall(clock.swaps + 10, 1.5 * P)  # blocked 1.5 periods before refresh 10's swap
    steps, end = run_until_end(core, clock)
    (miss,) = [e for s in steps for e in s.events if isinstance(e, FrameMissed)]
    assert isinstance(miss, FrameMissed)
    assert (miss.vsync, miss.missed_vsyncs, miss.frames_hit) == (a + 11, (a + 10,), (5,))
    assert end.missed_refreshes == 1 and end.frames_shown == 10  # frame 5 was shown once, not twice


def test_a_late_onset_is_reported_and_frame_0_still_gets_its_full_hold() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    target = clock.last_vsync + 1
    clock.inject_slow(clock.swaps, 1)
    steps, end = run_until_end(core, clock)
    onset = _onset(steps)
    assert (onset.target_vsync, onset.vsync, onset.late_refreshes) == (target, target + 1, 1)
    (miss,) = [e for s in steps for e in s.events if isinstance(e, FrameMissed)]
    assert isinstance(miss, FrameMissed)
    assert (miss.missed_vsyncs, miss.frames_hit) == ((target,), (0,))
    assert shown_frames(steps) == [f for f in range(10) for _ in range(2)]  # re-anchored on the onset
    assert end.vsync == target + 1 + 20


def test_a_clock_without_vsync_counts_is_checked_from_flip_intervals() -> None:
    clock = VirtualClock(60.0, counts=False)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    a = clock.last_vsync + 1
    clock.inject_slow(clock.swaps + 6, 3)
    steps, end = run_until_end(core, clock)
    (miss,) = [e for s in steps for e in s.events if isinstance(e, FrameMissed)]
    assert isinstance(miss, FrameMissed)
    assert miss.missed_vsyncs == (a + 6, a + 7, a + 8) and miss.frames_hit == (3, 4)
    assert end.missed_refreshes == 3


def test_misses_hitting_the_last_frame_are_reported_at_the_end() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock, start_frame=8)  # frames 8, 9: four refreshes
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    a = clock.last_vsync + 1
    clock.inject_slow(clock.swaps + 2, 1)  # refresh 2 (frame 9's first) lands on refresh 3
    steps, end = run_until_end(core, clock)
    misses = [e for s in steps for e in s.events if isinstance(e, FrameMissed)]
    assert [m.missed_vsyncs for m in misses if isinstance(m, FrameMissed)] == [(a + 2,)]
    assert end.vsync == a + 4 and end.frames_shown == 2 and end.missed_refreshes == 1


def test_a_late_flip_after_the_last_frame_ends_the_trial_when_it_lands_and_is_not_the_trials_miss() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    onset_swap = clock.swaps
    a = clock.last_vsync + 1  # the onset vsync; the trial's 20 refreshes are a .. a + 19
    clock.inject_slow(onset_swap + 20, 1)  # the blank planned for a + 20 lands on a + 21
    steps, end = run_until_end(core, clock)
    assert not [e for s in steps for e in s.events if isinstance(e, FrameMissed)]
    assert shown_frames(steps) == [f for f in range(10) for _ in range(2)]
    # the last frame stayed on screen until the blank landed: trial.end says when, not as a miss
    assert (end.vsync, end.t_end) == (a + 21, clock.vsync_time(a + 21))
    assert (end.missed_refreshes, end.frames_shown) == (0, 10)
    assert core.status().missed_refreshes == 1  # the presenter's own count has it


def test_the_last_refresh_landing_late_is_missed_and_its_image_shown_after_the_schedule() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    onset_swap = clock.swaps
    a = clock.last_vsync + 1
    clock.inject_slow(onset_swap + 19, 1)  # the image for a + 19 (frame 9's second refresh) lands on a + 20
    steps, end = run_until_end(core, clock)
    (miss,) = [e for s in steps for e in s.events if isinstance(e, FrameMissed)]
    assert isinstance(miss, FrameMissed)
    assert (miss.vsync, miss.missed_vsyncs, miss.frames_hit) == (a + 20, (a + 19,), (9,))
    flips = [e for s in steps for e in s.events if isinstance(e, FrameFlip)]
    assert [f.vsync for f in flips][-2:] == [a + 18, a + 20] and flips[-1].frame == 9
    assert (end.vsync, end.missed_refreshes, end.frames_shown) == (a + 21, 1, 10)


def test_the_trial_log_has_every_figure_of_the_trial() -> None:
    clock = VirtualClock(60.0, t0_s=1000.0)
    core, _ = _start(clock, end_frame=2, trial_id=17)
    clock.advance(0.25 * P)
    t_received = clock.now()
    at = clock.vsync_time(8)
    core.play(17, t_received=t_received, next_vsync=clock.next_vsync(), at=at)
    steps, end = run_until_end(core, clock)
    log = end.log
    assert (log.trial_id, log.stimulus_id, log.t_received, log.at) == (17, "grasp", t_received, at)
    assert (log.target_vsync, log.t_target) == (8, pytest.approx(at))
    assert (log.onset_vsync, log.t_onset) == (8, clock.vsync_time(8))
    assert [(f.vsync, f.t_flip, f.frame, f.position) for f in log.flips] == [
        (8 + r, clock.vsync_time(8 + r), r // 2, r // 2) for r in range(6)
    ]
    assert (log.end_vsync, log.t_end, log.reason) == (14, clock.vsync_time(14), "completed")
    assert log.misses == () and log.missed_refreshes == 0
    assert (log.fps, log.refresh_hz, log.hold_refreshes) == (30.0, 60.0, 2)
    assert log.duration_s == pytest.approx(6 * P)
    assert end.trial_id == 17 and end.frames_shown == 3


def test_resampled_playback_follows_the_nearest_vsync_schedule() -> None:
    clock = VirtualClock(60.0)
    core = make_core(StimulusInfo(stimulus_id="film", frame_count=5, fps=24.0), allow_resample=True)
    armed = core.arm("film", trial_id="t1")
    assert armed.warnings and armed.total_refreshes == 13  # 5 frames at 24 fps = 12.5 refreshes -> 13
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    steps, end = run_until_end(core, clock)
    assert shown_frames(steps) == [0, 0, 0, 1, 1, 2, 2, 2, 3, 3, 4, 4, 4]
    assert end.log.hold_refreshes is None


def test_photodiode_is_white_on_the_onset_and_toggles_at_every_frame_change() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock)
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    steps, _ = run_until_end(core, clock)
    trial = [s.plan for s in steps if s.plan.content == "frame"]
    assert [p.photodiode for p in trial] == [(p.position or 0) % 2 == 0 for p in trial]
    assert trial[0].photodiode and not trial[2].photodiode
    changes = [i for i in range(1, len(trial)) if trial[i].photodiode != trial[i - 1].photodiode]
    assert changes == [i for i in range(1, len(trial)) if trial[i].left_frame != trial[i - 1].left_frame]
    assert not steps[-1].plan.photodiode  # off outside trials


def test_on_end_hold_keeps_the_last_frame_after_a_completed_trial() -> None:
    clock = VirtualClock(60.0)
    core, _ = _start(clock, start_frame=6, end_frame=7, on_end="hold")
    core.play(t_received=clock.now(), next_vsync=clock.next_vsync())
    steps, end = run_until_end(core, clock)
    assert end.reason == "completed" and shown_frames(steps) == [6, 6, 7, 7]
    after = run(core, clock, 2)
    assert [(s.plan.content, s.plan.left_frame) for s in [steps[-1], *after]] == [("hold", 7)] * 3
    status = core.status()
    assert (status.state, status.frame, status.holding_stimulus_id) == ("idle", 7, "grasp")


def test_with_one_refresh_per_frame_a_late_flip_reports_the_late_frame_and_the_one_it_pushed_out() -> None:
    # 50 fps on a 50 Hz display (the paper's PAL fields): a frame that lands a vsync late takes the
    # only refresh of the next frame, which is never shown; both must be named by frame.missed.
    clock = VirtualClock(50.0)
    core = make_core(StimulusInfo(stimulus_id="pal", frame_count=10, fps=50.0), refresh_hz=50.0)
    run(core, clock, 3)
    core.arm("pal", trial_id="t1")
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    clock.inject_slow(clock.swaps + 4, 1)  # frame 4 lands on frame 5's vsync
    steps, end = run_until_end(core, clock)
    (miss,) = [e for s in steps for e in s.events if isinstance(e, FrameMissed)]
    assert isinstance(miss, FrameMissed)
    assert miss.frames_hit == (4, 5)
    shown = shown_frames(steps)
    assert shown == [0, 1, 2, 3, 4, 6, 7, 8, 9]
    assert set(shown) | set(miss.frames_hit) == set(range(10))  # nothing dropped unreported
    assert (end.frames_shown, end.missed_refreshes) == (9, 1)
