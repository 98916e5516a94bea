"""Which plan the next vsync gets, from the trials playing and ending and the frame held: pure functions.

    step = next_step(target, run=run, stopping=stopping, hold=hold, fixation=fixation)
    step.plan        # the FramePlan for `target`
    step.ending      # the trials whose frames leave the screen with it
    step.hold        # the frame held once the plan is made (a trial that ends with on_end="hold")

`PresenterCore.plan` makes the step (it then changes its state as the step says) and `peek` only
looks at it, so a plan drawn ahead and the plan made come from the same code. A trial whose last
frame was planned ends with the next plan (`completed`); a trial's onset still ahead shows what was
there before (the background or the held frame).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from presenter.core.clock import VsyncTarget
from presenter.core.frame_plan import FixationState, FramePlan, TrialId
from presenter.core.schedule import Schedule
from presenter.core.trial import TrialRun

__all__ = ["Hold", "Step", "frame_plan", "idle_plan", "next_step"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Hold:
    """A stimulus frame held on screen after its trial ended."""

    stimulus_id: str
    frame: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Step:
    """A plan and what making it changes."""

    plan: FramePlan
    run: TrialRun | None  # the trial whose frame the plan shows
    ending: tuple[TrialRun, ...]  # trials whose frames leave the screen with this plan
    hold: Hold | None  # the held frame once this plan is made
    completed: bool  # the running trial ends with this plan (its last frame was planned before)


def next_step(
    target: VsyncTarget, *, run: TrialRun | None, stopping: Sequence[TrialRun], hold: Hold | None,
    fixation: FixationState,
) -> Step:  # fmt: skip
    """The plan for `target` given the running trial, the trials stopped since the last plan and the
    frame held, and what making it changes; changes nothing itself."""
    ending = list(stopping)
    ahead = None if run is None else run.refresh_for(target.vsync)
    completed = False
    if run is not None and ahead is not None and ahead[0] >= run.schedule.total_refreshes:
        ending.append(run)
        run, completed = None, True
    for done in ending:
        if done.on_end == "hold" and done.last_planned is not None:
            hold = Hold(stimulus_id=done.stimulus_id, frame=done.last_planned[1])
    if run is None or ahead is None:  # no trial, or its onset is still ahead
        plan = idle_plan(target, hold, fixation)
        return Step(plan=plan, run=None, ending=tuple(ending), hold=hold, completed=completed)
    refresh, onset = ahead
    plan = frame_plan(run.trial_id, run.schedule, target, refresh, onset=onset, fixation=fixation)
    return Step(plan=plan, run=run, ending=tuple(ending), hold=None, completed=False)  # frames replace a hold


def frame_plan(
    trial_id: TrialId, schedule: Schedule, target: VsyncTarget, refresh: int, *, onset: bool, fixation: FixationState
) -> FramePlan:
    """The plan of a trial's `refresh`-th refresh (0: its first), shown on `target`."""
    position = schedule.position_at(refresh)
    frame = schedule.frame_of(position)
    return FramePlan(
        vsync=target.vsync,
        t_target=target.t_predicted,
        content="frame",
        stimulus_id=schedule.stimulus_id,
        trial_id=trial_id,
        left_frame=frame,
        right_frame=frame,
        position=position,
        loop=schedule.loop_of(position),
        onset=onset,
        photodiode=schedule.photodiode_at(refresh),
        fixation=fixation,
    )


def idle_plan(target: VsyncTarget, hold: Hold | None, fixation: FixationState) -> FramePlan:
    """The plan with no trial on screen: the background, or the held frame."""
    if hold is None:
        return FramePlan(vsync=target.vsync, t_target=target.t_predicted, content="blank", fixation=fixation)
    return FramePlan(
        vsync=target.vsync,
        t_target=target.t_predicted,
        content="hold",
        stimulus_id=hold.stimulus_id,
        left_frame=hold.frame,
        right_frame=hold.frame,
        fixation=fixation,
    )
