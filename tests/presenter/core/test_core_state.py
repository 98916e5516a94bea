"""The core's state machine: the states, what each command is allowed to do, and every refusal."""

from __future__ import annotations

import pytest

from presenter.core import CoreError, FixationState, StimulusInfo, TrialEnd, VirtualClock
from protocol import wire as msg
from tests.presenter.core.driver import make_core, refresh, run, run_until_end

GRASP = StimulusInfo(stimulus_id="grasp", frame_count=10, fps=30.0)
REACH = StimulusInfo(stimulus_id="reach", frame_count=4, fps=60.0)


def _code(info: pytest.ExceptionInfo[CoreError]) -> str:
    return info.value.code


def test_states_from_idle_through_loading_armed_playing_and_back() -> None:
    core = make_core()
    clock = VirtualClock(60.0)
    assert core.state == "idle"
    assert core.begin_load("grasp") == ()
    assert core.state == "loading"
    loaded = core.finish_load(GRASP)
    assert (loaded.stimulus_id, loaded.frame_count, loaded.fps) == ("grasp", 10, 30.0)
    assert core.state == "idle" and core.is_resident("grasp")
    core.arm("grasp", trial_id="t1")
    assert core.state == "armed"
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    assert core.state == "playing"
    run_until_end(core, clock)
    assert core.state == "idle" and core.is_resident("grasp")  # stays resident for the next trial


def test_loading_while_playing_keeps_playing_and_costs_no_refresh() -> None:
    core = make_core(GRASP)
    clock = VirtualClock(60.0)
    core.arm("grasp", trial_id="t1")
    core.play("t1", t_received=clock.now(), next_vsync=clock.next_vsync())
    run(core, clock, 3)
    core.begin_load("reach")
    assert core.state == "playing"
    run(core, clock, 3)
    core.finish_load(REACH)
    assert core.state == "playing"
    steps, end = run_until_end(core, clock)
    assert end.missed_refreshes == 0 and end.frames_shown == 10
    assert core.status().missed_refreshes == 0
    core.arm("reach", trial_id="t1")  # the stimulus loaded during the trial is ready for the next one
    assert core.state == "armed"


def test_arm_refusals() -> None:
    core = make_core(GRASP)
    clock = VirtualClock(60.0)
    with pytest.raises(CoreError, match=r"^arm trial 't1': stimulus 'nope' is not loaded; loaded: grasp$") as info:
        core.arm("nope", trial_id="t1")
    assert _code(info) == "not_loaded"
    core.begin_load("reach")
    with pytest.raises(CoreError, match=r"^arm trial 't1': stimulus 'reach' is not loaded; it is still loading$"):
        core.arm("reach", trial_id="t1")
    core.arm("grasp", trial_id=7)
    core.play(t_received=0.0, next_vsync=clock.next_vsync())
    with pytest.raises(CoreError) as info:
        core.arm("grasp", trial_id=8)
    assert str(info.value) == "arm trial 8 ('grasp'): trial 7 is playing; stop it or wait for its trial.end"
    assert _code(info) == "busy"


def test_arm_reports_the_schedule_for_the_reply() -> None:
    core = make_core(GRASP)
    armed = core.arm("grasp", trial_id="t1", start_frame=2, end_frame=5, loops=3, on_end="hold")
    assert armed == msg.ArmResult(trial_id="t1", stimulus="grasp", start_frame=2, end_frame=5, frames=4, loops=3,
                                  refreshes_per_frame=2.0, total_refreshes=24, duration_s=armed.duration_s)  # fmt: skip
    assert armed.duration_s == pytest.approx(0.4) and armed.warnings == ()  # the reply, as the protocol has it
    again = core.arm("grasp", trial_id="t2")  # arming again replaces what was armed
    assert core.status().armed == again


def test_play_refusals() -> None:
    core = make_core(GRASP)
    clock = VirtualClock(60.0)
    with pytest.raises(CoreError, match=r"^play: nothing is armed; arm a loaded stimulus first$") as info:
        core.play("t1", t_received=0.0, next_vsync=clock.next_vsync())
    assert _code(info) == "not_armed"
    core.arm("grasp", trial_id="t1")
    with pytest.raises(CoreError, match=r"^play trial 't0': the armed trial is 't1'$") as info:
        core.play("t0", t_received=0.0, next_vsync=clock.next_vsync())
    assert _code(info) == "not_armed" and core.state == "armed"  # the refusal changed nothing
    core.play("t1", t_received=0.0, next_vsync=clock.next_vsync())
    with pytest.raises(CoreError, match=r"^play: trial 't1' is playing$") as info:
        core.play(t_received=0.0, next_vsync=clock.next_vsync())
    assert _code(info) == "busy"


def test_a_trial_disarms_so_each_trial_is_armed_again() -> None:
    core = make_core(GRASP)
    clock = VirtualClock(60.0)
    core.arm("grasp", trial_id="t1")
    core.play(t_received=0.0, next_vsync=clock.next_vsync())
    run_until_end(core, clock)
    with pytest.raises(CoreError, match="nothing is armed"):
        core.play(t_received=clock.now(), next_vsync=clock.next_vsync())


def test_stop_with_nothing_playing_changes_nothing_and_blank_disarms() -> None:
    core = make_core(GRASP)
    clock = VirtualClock(60.0)
    assert core.stop() is None and core.state == "idle"
    core.arm("grasp", trial_id="t1")
    assert core.stop() is None and core.state == "armed"  # stop stops trials; it leaves the arming
    assert core.blank() is None and core.state == "idle"  # blank disarms
    core.arm("grasp", trial_id="t2")
    core.play(t_received=0.0, next_vsync=clock.next_vsync())
    run(core, clock, 2)
    assert core.blank() == "t2" and core.state == "idle"
    (end,) = refresh(core, clock).of(TrialEnd)
    assert isinstance(end, TrialEnd) and end.reason == "stopped"


def test_load_and_unload_refusals() -> None:
    core = make_core(GRASP)
    clock = VirtualClock(60.0)
    with pytest.raises(CoreError, match=r"^load 'grasp': it is already loaded; unload it first to reload$") as info:
        core.begin_load("grasp")
    assert _code(info) == "bad_state"
    core.begin_load("reach")
    with pytest.raises(CoreError, match=r"^load 'reach': it is already loading$") as info:
        core.begin_load("reach")
    assert _code(info) == "busy"
    with pytest.raises(CoreError, match=r"^unload 'reach': it is still loading$"):
        core.unload("reach")
    with pytest.raises(CoreError, match=r"^unload 'nope': not loaded; loaded: grasp$") as info:
        core.unload("nope")
    assert _code(info) == "not_loaded"
    with pytest.raises(CoreError, match=r"^finish_load 'nope': no load of it is in progress$"):
        core.finish_load(StimulusInfo(stimulus_id="nope", frame_count=1, fps=60.0))
    with pytest.raises(CoreError, match=r"^fail_load 'nope': no load of it is in progress$"):
        core.fail_load("nope")
    core.arm("grasp", trial_id="t1")
    with pytest.raises(CoreError, match=r"^unload 'grasp': it is armed; stop \(disarm\) or arm another first$"):
        core.unload("grasp")
    core.play("t1", t_received=0.0, next_vsync=clock.next_vsync())
    with pytest.raises(CoreError, match=r"^unload 'grasp': trial 't1' is playing it; stop first$") as info:
        core.unload("grasp")
    assert _code(info) == "busy"


def test_a_failed_load_leaves_what_was_resident_untouched() -> None:
    core = make_core(GRASP)
    core.begin_load("reach")
    core.fail_load("reach")
    assert core.state == "idle"
    assert [s.stimulus_id for s in core.status().resident] == ["grasp"]


def test_a_bad_rate_is_refused_at_load_when_the_rate_is_known_and_at_arm_otherwise() -> None:
    core = make_core()
    with pytest.raises(CoreError, match=r"^stimulus 'movie' at 24 fps on a 60 Hz display: 2\.5") as info:
        core.begin_load("movie", fps=24.0)
    assert _code(info) == "bad_rate" and core.state == "idle"  # nothing started loading
    core.begin_load("movie")  # a foreign movie: the rate is known only once decoded
    core.finish_load(StimulusInfo(stimulus_id="movie", frame_count=48, fps=24.0))
    with pytest.raises(CoreError, match=r"or `allow_resample = true` in the rig file's \[display\] table$"):
        core.arm("movie", trial_id="t1")


def test_resample_rigs_accept_with_a_warning_for_the_reply() -> None:
    core = make_core(allow_resample=True)
    (warning,) = core.begin_load("movie", fps=24.0)
    assert "2.5 refreshes per frame; resampled to the nearest vsync" in warning
    core.finish_load(StimulusInfo(stimulus_id="movie", frame_count=48, fps=24.0))
    armed = core.arm("movie", trial_id="t1")
    assert armed.warnings == (warning,)
    assert armed.refreshes_per_frame == 2.5 and armed.total_refreshes == 120 and armed.duration_s == 2.0


def test_plan_and_record_must_alternate() -> None:
    core = make_core()
    clock = VirtualClock(60.0)
    with pytest.raises(CoreError, match=r"^record_flip at t=0\.016667 s: no plan was made for it$") as info:
        core.record_flip(clock.swap())
    assert _code(info) == "bad_state"
    core.plan(clock.next_vsync())
    with pytest.raises(CoreError, match=r"^plan\(vsync 2\): the previous plan was not flipped yet$"):
        core.plan(clock.next_vsync())


def test_fixation_values_are_checked_and_apply_from_the_next_vsync() -> None:
    core = make_core()
    clock = VirtualClock(60.0)
    with pytest.raises(CoreError, match=r"^fixation x = 1\.5; allowed -1\.\.1 \(normalised, centre 0\)$") as info:
        core.fixation.changed(x=1.5)
    assert _code(info) == "out_of_range"
    with pytest.raises(CoreError, match=r"^fixation radius = 0\.0; allowed 0 < radius <= 0\.5"):
        core.fixation.changed(radius=0.0)
    with pytest.raises(CoreError, match=r"^fixation luminance = nan; allowed 0\.\.1$"):
        FixationState(luminance=float("nan"))
    assert not refresh(core, clock).plan.fixation.visible
    core.set_fixation(core.fixation.changed(visible=True, x=-0.5, y=0.25, luminance=0.8, dim_luminance=0.2))
    shown = refresh(core, clock).plan.fixation
    assert (shown.visible, shown.x, shown.y, shown.luminance, shown.dimmed) == (True, -0.5, 0.25, 0.8, False)
    core.set_fixation(core.fixation.changed(dimmed=True))
    dimmed = refresh(core, clock).plan.fixation
    assert (dimmed.dimmed, dimmed.dim_luminance, dimmed.x, dimmed.y) == (True, 0.2, -0.5, 0.25)


def test_status_reports_what_a_late_subscriber_needs() -> None:
    core = make_core(GRASP, REACH)
    clock = VirtualClock(60.0)
    core.begin_load("other")
    core.arm("grasp", trial_id="t9", start_frame=2)
    core.play("t9", t_received=0.0, next_vsync=clock.next_vsync())
    run(core, clock, 4)
    status = core.status()
    assert status.state == "playing" and status.trial_id == "t9" and status.playing_stimulus_id == "grasp"
    assert [s.stimulus_id for s in status.resident] == ["grasp", "reach"] and status.loading == ("other",)
    assert status.last_vsync == 4 and status.last_t_flip == clock.vsync_time(4) and status.flips == 4
    assert status.armed is None  # play consumed the arming


def test_unload_frees_a_held_stimulus_and_blanks() -> None:
    core = make_core(GRASP)
    clock = VirtualClock(60.0)
    core.arm("grasp", trial_id="t1")
    core.play("t1", t_received=0.0, next_vsync=clock.next_vsync())
    run(core, clock, 3)
    core.stop(then="hold")
    ended = refresh(core, clock)
    assert ended.plan.content == "hold" and ended.of(TrialEnd)
    assert core.status().holding_stimulus_id == "grasp"
    core.unload("grasp")
    assert refresh(core, clock).plan.content == "blank"
    assert core.status().holding_stimulus_id is None
