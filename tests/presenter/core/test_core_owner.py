"""Two controllers and one presenter: a trial belongs to the controller that armed it."""

from __future__ import annotations

import pytest

from presenter.core import Controller, CoreConfig, CoreError, PresenterCore, StimulusInfo, VirtualClock
from tests.presenter.core.driver import refresh, run_until_end

TP = StimulusInfo(stimulus_id="tp", frame_count=4, fps=30.0)
A = Controller(key=b"\x00a", name="task-a")
B = Controller(key=b"\x00b", name="console")
NAMELESS = Controller(key=b"\x00\x80\x01")


def make(*, allow_takeover: bool = False) -> tuple[PresenterCore, VirtualClock]:
    core = PresenterCore(CoreConfig(refresh_hz=60.0, allow_takeover=allow_takeover))
    core.begin_load("tp")
    core.finish_load(TP)
    clock = VirtualClock(60.0)
    refresh(core, clock)
    return core, clock


def refused(code: str, call: object, *args: object, **kwargs: object) -> str:
    with pytest.raises(CoreError) as caught:
        call(*args, **kwargs)  # type: ignore[operator]
    assert caught.value.code == code, caught.value
    return str(caught.value)


def test_arming_over_another_controllers_trial_is_busy_and_names_its_owner() -> None:
    core, _ = make()
    core.arm("tp", trial_id="A1", by=A)
    message = refused("busy", core.arm, "tp", trial_id="B1", by=B)
    assert (
        "trial 'A1' is armed by controller 'task-a' (connection 0061); only that connection may replace it" in message
    )
    assert "naming trial_id 'A1'" in message and "unless the rig allows takeover" in message
    status = core.status()
    assert status.armed is not None and status.armed.trial_id == "A1" and status.owner == A  # A1 still armed
    assert core.arm("tp", trial_id="A2", by=A).trial_id == "A2"  # its own controller may replace it
    core.arm("tp", trial_id="A3", by=Controller(key=A.key, name="renamed"))
    assert core.status().owner == Controller(key=A.key, name="renamed")


def test_a_rig_that_allows_takeover_lets_another_controller_arm_over_it() -> None:
    core, _ = make(allow_takeover=True)
    core.arm("tp", trial_id="A1", by=A)
    assert core.arm("tp", trial_id="B1", by=B).trial_id == "B1" and core.status().owner == B


def test_play_from_another_controller_needs_the_trial_id() -> None:
    core, clock = make()
    core.arm("tp", trial_id="B1", by=B)
    message = refused("not_owner", core.play, t_received=clock.now(), next_vsync=clock.next_vsync(), by=A)
    assert message == ("play: trial 'B1' belongs to controller 'console' (connection 0062), which armed it; another "
                       "connection may play it only by naming it (trial_id 'B1')")  # fmt: skip
    assert core.state == "armed"  # refused: nothing changed
    started = core.play("B1", t_received=clock.now(), next_vsync=clock.next_vsync(), by=A)
    assert started.trial_id == "B1" and core.status().owner == B  # still B's trial, played by A


def test_a_reconnected_controller_of_the_same_name_is_told_the_trial_is_its_old_connections() -> None:
    core, clock = make()
    core.arm("tp", trial_id="A1", by=A)
    again = Controller(key=b"\x00c", name="task-a")  # the same hello name on a new socket
    message = refused("not_owner", core.play, t_received=clock.now(), next_vsync=clock.next_vsync(), by=again)
    assert message == ("play: trial 'A1' belongs to controller 'task-a' on another connection (routing id 0061; "
                       "yours is 0063), which armed it; another connection may play it only by naming it "
                       "(trial_id 'A1'); a controller that reconnects gets a new connection: play it by naming it "
                       "(trial_id 'A1'), or wait for its end")  # fmt: skip
    busy = refused("busy", core.arm, "tp", trial_id="A2", by=again)
    assert "armed by controller 'task-a' on another connection (routing id 0061; yours is 0063)" in busy
    assert core.play("A1", t_received=clock.now(), next_vsync=clock.next_vsync(), by=again).trial_id == "A1"


def test_the_arming_controller_plays_without_naming_and_a_nameless_one_is_told_by_its_connection() -> None:
    core, clock = make()
    core.arm("tp", trial_id=7, by=NAMELESS)
    message = refused("not_owner", core.play, t_received=clock.now(), next_vsync=clock.next_vsync(), by=A)
    assert "belongs to a controller that gave no hello name (connection 008001)" in message
    assert core.play(t_received=clock.now(), next_vsync=clock.next_vsync(), by=NAMELESS).trial_id == 7


def test_stop_and_blank_of_another_controllers_trial_need_its_id() -> None:
    core, clock = make()
    core.arm("tp", trial_id="A1", by=A, loops=100)
    core.play(t_received=clock.now(), next_vsync=clock.next_vsync(), by=A)
    refresh(core, clock)
    assert "stop: trial 'A1' belongs to controller 'task-a'" in refused("not_owner", core.stop, by=B)
    assert "blank: trial 'A1' belongs to controller 'task-a'" in refused("not_owner", core.blank, by=B)
    assert core.stop(trial_id="A0", by=B) is None  # not the trial playing (one that ended): nothing to stop
    assert core.state == "playing"
    assert core.stop(trial_id="A1", by=B) == "A1"
    _, end = run_until_end(core, clock)
    assert (end.trial_id, end.reason) == ("A1", "stopped")
    core.arm("tp", trial_id="A2", by=A)
    refused("not_owner", core.blank, by=B)  # an armed trial is protected too
    assert core.blank(trial_id="A2", by=B) is None and core.state == "idle"  # disarmed, nothing played


def test_the_presenter_itself_may_do_anything_and_its_trials_belong_to_no_one() -> None:
    core, clock = make()
    core.arm("tp", trial_id="A1", by=A, loops=100)
    core.play(t_received=clock.now(), next_vsync=clock.next_vsync(), by=A)
    assert core.stop() == "A1"  # shutdown stops whatever plays
    run_until_end(core, clock)
    core.arm("tp", trial_id="sys")
    assert core.status().owner is None
    core.arm("tp", trial_id="B1", by=B)  # nobody's trial: anyone may replace it
    assert core.status().owner == B
    core.blank()
    core.arm("tp", trial_id="sys2")
    assert core.play(t_received=clock.now(), next_vsync=clock.next_vsync(), by=B).trial_id == "sys2"
