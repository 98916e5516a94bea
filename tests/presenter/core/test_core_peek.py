"""`PresenterCore.peek`: the next refresh's plan, known one refresh ahead, without changing anything."""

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


def test_peek_foretells_every_frame_of_a_trial_and_nothing_after_it() -> None:
    clock = VirtualClock(60.0)
    core = make_core(GRASP)
    refresh(core, clock)
    core.arm("grasp", trial_id="t", loops=2)
    core.play("t", t_received=clock.now(), next_vsync=clock.next_vsync())
    pairs = _run_peeking(core, clock, 19)  # 16 trial refreshes, then blank
    frames = [(plan, peeked) for plan, peeked in pairs if plan.content == "frame"]
    assert len(frames) == 16
    assert frames[0][1] is None  # the onset: nothing was playing the refresh before
    for plan, peeked in frames[1:]:
        assert peeked == plan
    assert [plan.left_frame for plan, _ in frames] == [0, 0, 1, 1, 2, 2, 3, 3] * 2
    assert [peeked for plan, peeked in pairs if plan.content == "blank"] == [None, None, None]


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
    assert all(peeked is None for _, peeked in pairs[:-1])  # vsyncs 2-5 are blank, foretold as nothing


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
    assert peeked is not None and core.plan(clock.next_vsync()).content == "blank"
    assert core.peek(VsyncTarget(vsync=99, t_predicted=0.0, period_s=P)) is None
