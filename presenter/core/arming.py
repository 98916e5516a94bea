"""A trial armed, and a trial started from its arming: the schedule, and the protocol's answers.

    armed = arm_trial(info, rate, trial_id="t1", start_frame=0, end_frame=None, loops=1, on_end="blank", by=None)
    armed.result                   # protocol.wire.ArmResult, what `arm` answers
    run, result = start_trial(armed, t_received=now, next_vsync=target, at=None)   # TrialRun, PlayResult

`PresenterCore.arm` and `.play` check the state and the owner; these build what they keep and answer.
`play(at=t)` starts on the vsync nearest `t` (`VsyncTarget.vsync_for`); an `at` already past starts on
the next vsync and says so in the answer's warnings.
"""

from __future__ import annotations

from dataclasses import dataclass

from presenter.core.clock import VsyncTarget
from presenter.core.frame_plan import TrialId
from presenter.core.owner import Controller
from presenter.core.schedule import FrameRate, Schedule, make_schedule
from presenter.core.stimuli import StimulusInfo
from presenter.core.trial import OnEnd, TrialRun
from protocol import wire as msg

__all__ = ["Armed", "arm_trial", "start_trial"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Armed:
    """The next trial, armed: what it will show, what `arm` answered, who armed it."""

    schedule: Schedule
    result: msg.ArmResult
    on_end: OnEnd
    owner: Controller | None  # the controller that armed it (None: the presenter itself)

    @property
    def trial_id(self) -> TrialId:
        return self.result.trial_id


def arm_trial(
    info: StimulusInfo, rate: FrameRate, *, trial_id: TrialId, start_frame: int, end_frame: int | None, loops: int,
    on_end: OnEnd, by: Controller | None,
) -> Armed:  # fmt: skip
    """The arming of a trial of the resident stimulus `info` at the rig's `rate` (the range and loops
    are checked by `make_schedule`)."""
    schedule = make_schedule(
        stimulus_id=info.stimulus_id,
        rate=rate,
        frame_count=info.frame_count,
        start_frame=start_frame,
        end_frame=end_frame,
        loops=loops,
    )
    result = msg.ArmResult(
        trial_id=trial_id,
        stimulus=info.stimulus_id,
        start_frame=schedule.start_frame,
        end_frame=schedule.end_frame,
        frames=schedule.frames_per_loop,
        loops=schedule.loops,
        refreshes_per_frame=float(rate.refreshes_per_frame),  # the mean where resampled
        total_refreshes=schedule.total_refreshes,
        duration_s=schedule.duration_s,
        warnings=() if rate.warning is None else (rate.warning,),
    )
    return Armed(schedule=schedule, result=result, on_end=on_end, owner=by)


def start_trial(
    armed: Armed, *, t_received: float, next_vsync: VsyncTarget, at: float | None
) -> tuple[TrialRun, msg.PlayResult]:
    """The run of the armed trial from `next_vsync` (now) or from the vsync for `at`, and `play`'s answer."""
    target = next_vsync.vsync
    warnings: tuple[str, ...] = ()
    if at is not None:
        wanted = next_vsync.vsync_for(at)
        if wanted < target:
            warnings = (
                f"play trial {armed.trial_id!r} at {at:.6f} s: already past (its vsync {wanted} was at "
                f"{next_vsync.time_of(wanted):.6f} s); starting on the next vsync {target} at "
                f"{next_vsync.t_predicted:.6f} s",
            )
        target = max(target, wanted)
    run = TrialRun(
        trial_id=armed.trial_id,
        schedule=armed.schedule,
        t_received=t_received,
        at=at,
        target_vsync=target,
        t_target=next_vsync.time_of(target),
        on_end=armed.on_end,
        owner=armed.owner,
    )
    result = msg.PlayResult(
        trial_id=armed.trial_id,
        t_receipt=t_received,
        target_vsync=target,
        t_target=next_vsync.time_of(target),
        late=bool(warnings),
        warnings=warnings,
    )
    return run, result
