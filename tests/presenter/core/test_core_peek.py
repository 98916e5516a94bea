"""`PresenterCore.peek` and `peek_onset`: a plan known before it is made, without changing anything."""

from __future__ import annotations

from presenter.core import FramePlan, PresenterCore, StimulusInfo, VirtualClock, VsyncTarget
from tests.presenter.core.driver import make_core, refresh

GRASP = StimulusInfo(stimulus_id="grasp", frame_count=4, fps=30.0)  # held 2 refreshes at 60 Hz
P = 1 / 60


def _next(clock: VirtualClock, plan: FramePlan) -> VsyncTarget:
    vsync = plan.vsync + 1
    return VsyncTarget(vsync=vsync, t_predicted=clock.vsync_time(vsync), period_s=P)


def _run_peeking(core: PresenterCore, clock: VirtualClock, refreshes: int) -> list[tuple[FramePlan, FramePlan | None]]:
    """Each refresh's plan beside what `peek` said for it one refresh earlier (None on the first)."""
    pairs: list[tuple[FramePlan, FramePlan | None]] = []
    peeked: FramePlan | None = None
    for _ in range(refreshes):
        plan = core.plan(clock.next_vsync())
        pairs.append((plan, peeked))
        peeked = core.peek(_next(clock, plan))
        core.record_flip(clock.swap())
    return pairs


def test_peek_foretells_every_frame_of_a_trial_and_the_blank_after_it() -> None:
    clock = VirtualClock(60.0)
    core = make_core(GRASP)
    refresh(core, clock)
    core.arm("grasp", trial_id="t", loops=2)
    core.play("t", t_received=clock.now(), next_vsync=clock.next_vsync())
    pairs = _run_peeking(core, clock, 19)  # 16 trial refreshes, then blank
    assert pairs[0][1] is None  # the first refresh here: nothing was peeked before it
    for plan, peeked in pairs[1:]:
        assert peeked == plan
    frames = [plan for plan, _ in pairs if plan.content == "frame"]
    assert [plan.left_frame for plan in frames] == [0, 0, 1, 1, 2, 2, 3, 3] * 2
    assert frames[0].onset and not any(plan.onset for plan in frames[1:])
    assert [plan.content for plan, _ in pairs[16:]] == ["blank"] * 3


def test_peek_foretells_the_frame_a_trial_ends_on_held() -> None:
    clock = VirtualClock(60.0)
    core = make_core(GRASP)
    refresh(core, clock)
    core.arm("grasp", trial_id="t", end_frame=1, on_end="hold")
    core.play("t", t_received=clock.now(), next_vsync=clock.next_vsync())
    pairs = _run_peeking(core, clock, 7)  # 4 trial refreshes, then frame 1 held
    assert all(peeked == plan for plan, peeked in pairs[1:])
    assert [(plan.content, plan.left_frame, plan.photodiode) for plan, _ in pairs[4:]] == [("hold", 1, False)] * 3


def test_peek_foretells_a_timed_onset_in_the_refresh_before_it() -> None:
    clock = VirtualClock(60.0)
    core = make_core(GRASP)
    refresh(core, clock)
    core.arm("grasp", trial_id="t")
    core.play("t", t_received=clock.now(), next_vsync=clock.next_vsync(), at=clock.vsync_time(6))
    pairs = _run_peeking(core, clock, 5)  # vsyncs 2-6
    onset, peeked = pairs[-1]
    assert (onset.vsync, onset.onset, onset.left_frame) == (6, True, 0)
    assert peeked == onset
    assert [plan.content for plan, _ in pairs[:-1]] == ["blank"] * 4  # vsyncs 2-5, foretold as blank
    assert all(peeked == plan for plan, peeked in pairs[1:])


def test_peek_changes_nothing() -> None:
    def trial(peek_times: int) -> list[FramePlan]:
        clock = VirtualClock(60.0)
        core = make_core(GRASP)
        refresh(core, clock)
        core.arm("grasp", trial_id="t", start_frame=1)
        core.play("t", t_received=clock.now(), next_vsync=clock.next_vsync(), at=clock.vsync_time(3))
        plans = []
        for _ in range(12):
            plan = core.plan(clock.next_vsync())
            for _ in range(peek_times):
                core.peek(_next(clock, plan))
                core.peek(VsyncTarget(vsync=plan.vsync + 5, t_predicted=0.0, period_s=P))
            plans.append(plan)
            core.record_flip(clock.swap())
        return plans

    assert trial(peek_times=3) == trial(peek_times=0)


def test_after_a_stop_or_a_missed_vsync_the_plan_differs_from_the_peek() -> None:
    clock = VirtualClock(60.0)
    core = make_core(GRASP)
    refresh(core, clock)
    core.arm("grasp", trial_id="t")
    core.play("t", t_received=clock.now(), next_vsync=clock.next_vsync())
    plan = core.plan(clock.next_vsync())
    core.record_flip(clock.swap())
    plan = core.plan(clock.next_vsync())
    peeked = core.peek(_next(clock, plan))
    assert peeked is not None and peeked.left_frame == 1
    clock.inject_slow(clock.swaps, 1)  # this plan lands a vsync late: the next plan is for a later one
    core.record_flip(clock.swap())
    later = core.plan(clock.next_vsync())
    assert later.vsync == peeked.vsync + 1 and later != peeked
    peeked = core.peek(_next(clock, later))
    core.record_flip(clock.swap())
    core.stop(t_received=clock.now())
    assert peeked.content == "frame" and core.peek(clock.next_vsync()).content == "blank"  # the stop is seen
    assert core.plan(clock.next_vsync()).content == "blank"


def test_peek_onset_is_the_armed_trials_first_frame_and_play_plans_exactly_it() -> None:
    clock = VirtualClock(60.0)
    core = make_core(GRASP)
    refresh(core, clock)
    assert core.peek_onset(clock.next_vsync()) is None  # nothing armed
    core.arm("grasp", trial_id="t", start_frame=2)
    target = clock.next_vsync()
    onset = core.peek_onset(target)
    assert onset is not None and (onset.left_frame, onset.position, onset.onset, onset.photodiode) == (2, 0, True, True)
    assert core.peek(target).content == "blank"  # until a play comes
    core.play("t", t_received=clock.now(), next_vsync=target)
    assert core.peek(target) == onset and core.plan(target) == onset
