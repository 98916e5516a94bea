"""`PresenterCore`: the presenter's state machine and per-refresh planner, pure Python over plain data.

States (`PresenterCore.state`, highest applicable first):

    playing  a trial is scheduled or on screen (from `play` until its last frame's plan)
    armed    a resident stimulus is armed with its range and loops; `play` starts it
    loading  no trial, nothing armed, a load is in progress
    idle     none of the above (stimuli may be resident)

Loading is not exclusive: `begin_load`/`finish_load` are accepted in every state (the service decodes
in worker threads), so loading one stimulus while another plays never stalls the loop. Refusals are
`CoreError`s with a code: `arm` while playing is `busy`, `play` before `arm` (or with another trial id
than the armed one) is `not_armed`, `arm` of a stimulus that is not resident is `not_loaded`, `unload`
of the armed or playing stimulus is `busy`. `stop` and `blank` with nothing playing succeed and change
nothing else (a controller's stop racing a trial's natural end is not an error).

The scheduler (`presenter.core.scheduler`) calls, once per refresh and in this order: commands
(`play`, `stop`, ... with `t_received = clock.now()`), `plan(target)` for the vsync the next swap lands
on, `record_flip(flip)`; commands that arrive after the plan act on the next one. To draw ahead it asks
what a plan will be before it is made: `peek(target)` (what `plan` will return if no command comes
first) and `peek_onset(target)` (the armed trial's first frame, were it played now); both change
nothing, and every plan, peeked or made, comes from the same code. A command takes effect on the next
plan: `play` now starts on that vsync, `stop` blanks (or holds) on it, fixation changes appear on it.
`play(at=t)` starts on the vsync nearest `t` (the first whose predicted time is >= t - period/2; see
`VsyncTarget.vsync_for`); an `at` already past starts on the next vsync and says so in the reply's
warnings. `arm` and `play` return the protocol's results (`protocol.wire.ArmResult`,
`PlayResult`), which the service answers as they are. `play` consumes the arming: each trial is armed,
then played. How a trial's frames follow the vsync count, and how missed refreshes are attributed, is
`presenter.core.trial`'s docstring.

`arm`, `play`, `stop` and `blank` take the controller that asks (`by`): a trial belongs to the one
that armed it, and another may play, stop or blank it only by naming it, or arm over it only where
`CoreConfig.allow_takeover` (`presenter.core.owner` has the rules); `status().owner` says whose it is.

Its parts: `stimuli` (what is resident and loading), `arming` (a trial armed and started),
`planning` (the plan of the next vsync), `trial` (one trial's run), `vsync` (the flip count).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from presenter.core.arming import Armed, arm_trial, start_trial
from presenter.core.clock import Flip, VsyncTarget
from presenter.core.errors import BAD_STATE, BUSY, NOT_ARMED, NOT_LOADED, CoreError
from presenter.core.events import CoreEvent, StimulusLoaded
from presenter.core.frame_plan import FixationState, FramePlan, TrialId
from presenter.core.owner import Controller, check_owner
from presenter.core.planning import Hold, Step, frame_plan, next_step
from presenter.core.schedule import FrameRate, check_rate
from presenter.core.stimuli import Stimuli, StimulusInfo
from presenter.core.trial import OnEnd, TrialRun
from presenter.core.vsync import VsyncTracker
from protocol import wire as msg

__all__ = ["CoreConfig", "CoreStatus", "PresenterCore", "State"]

State = Literal["idle", "loading", "armed", "playing"]


@dataclass(frozen=True, slots=True, kw_only=True)
class CoreConfig:
    """What the core takes from the rig (`presenter.rig.core_config` builds it)."""

    refresh_hz: float
    allow_resample: bool = False
    allow_takeover: bool = False  # `arm` may replace another controller's armed trial
    fixation: FixationState = field(default_factory=FixationState)


@dataclass(frozen=True, slots=True, kw_only=True)
class CoreStatus:
    state: State
    resident: tuple[StimulusInfo, ...]
    loading: tuple[str, ...]
    armed: msg.ArmResult | None  # what `arm` answered, until the trial is played or disarmed
    trial_id: TrialId | None  # the trial playing (or scheduled)
    playing_stimulus_id: str | None
    frame: int | None  # the stimulus frame on screen (a trial's or a held one); None when blank
    holding_stimulus_id: str | None
    fixation: FixationState
    last_vsync: int | None
    last_t_flip: float | None
    flips: int
    missed_refreshes: int  # all missed refreshes since start, in trials or not
    owner: Controller | None = None  # whose the playing (else the armed) trial is


@dataclass(frozen=True, slots=True, kw_only=True)
class _Inflight:
    plan: FramePlan
    run: TrialRun | None  # the trial whose frame the plan shows
    ending: tuple[TrialRun, ...]  # trials whose frames leave the screen with this plan


class PresenterCore:
    """See the module docstring. Not thread-safe: one thread (the GL thread) calls it."""

    def __init__(self, config: CoreConfig) -> None:
        self._config = config
        self._tracker = VsyncTracker(1.0 / config.refresh_hz)
        self._stimuli = Stimuli()
        self._armed: Armed | None = None
        self._run: TrialRun | None = None
        self._stopping: list[TrialRun] = []
        self._hold: Hold | None = None
        self._fixation = config.fixation
        self._inflight: _Inflight | None = None
        self._last_plan: FramePlan | None = None

    # --- state ------------------------------------------------------------------------------------

    @property
    def state(self) -> State:
        if self._run is not None:
            return "playing"
        if self._armed is not None:
            return "armed"
        return "loading" if self._stimuli.loading else "idle"

    @property
    def fixation(self) -> FixationState:
        return self._fixation

    def is_resident(self, stimulus_id: str) -> bool:
        return self._stimuli.get(stimulus_id) is not None

    def status(self) -> CoreStatus:
        run = self._run
        return CoreStatus(
            state=self.state,
            resident=self._stimuli.resident,
            loading=self._stimuli.loading,
            armed=None if self._armed is None else self._armed.result,
            trial_id=None if run is None else run.trial_id,
            playing_stimulus_id=None if run is None else run.stimulus_id,
            frame=None if self._last_plan is None else self._last_plan.left_frame,  # on screen once it flipped
            holding_stimulus_id=None if self._hold is None else self._hold.stimulus_id,
            fixation=self._fixation,
            last_vsync=self._tracker.last_vsync,
            last_t_flip=self._tracker.last_t_flip,
            flips=self._tracker.flips,
            missed_refreshes=self._tracker.missed_total,
            owner=run.owner if run is not None else None if self._armed is None else self._armed.owner,
        )

    # --- loading ----------------------------------------------------------------------------------

    def frame_rate(self, stimulus_id: str, fps: float) -> FrameRate:
        """The rate check for this rig; CoreError `bad_rate` when it cannot be shown."""
        return check_rate(
            stimulus_id=stimulus_id,
            fps=fps,
            refresh_hz=self._config.refresh_hz,
            allow_resample=self._config.allow_resample,
        )

    def begin_load(self, stimulus_id: str, *, fps: float | None = None) -> tuple[str, ...]:
        """Accept a load (in any state); `fps`, when known before decoding, is checked up front.

        Returns the rate warnings for the reply.
        """
        self._stimuli.check_new(stimulus_id)
        warning = None if fps is None else self.frame_rate(stimulus_id, fps).warning
        self._stimuli.begin(stimulus_id)
        return () if warning is None else (warning,)

    def finish_load(self, info: StimulusInfo) -> StimulusLoaded:
        """The decoder and the GPU upload are done: the stimulus is resident."""
        return self._stimuli.finish(info)

    def fail_load(self, stimulus_id: str) -> None:
        """A load failed (the service reports why); what was resident before is untouched."""
        self._stimuli.fail(stimulus_id)

    def unload(self, stimulus_id: str) -> None:
        """Forget a resident stimulus (the service frees its textures after this returns)."""
        if self._stimuli.is_loading(stimulus_id):
            raise CoreError(f"unload {stimulus_id!r}: it is still loading", code=BUSY)
        if not self.is_resident(stimulus_id):
            raise CoreError(f"unload {stimulus_id!r}: not loaded; loaded: {self._stimuli.names()}", code=NOT_LOADED)
        if self._run is not None and self._run.stimulus_id == stimulus_id:
            raise CoreError(
                f"unload {stimulus_id!r}: trial {self._run.trial_id!r} is playing it; stop first", code=BUSY
            )
        if self._armed is not None and self._armed.schedule.stimulus_id == stimulus_id:
            raise CoreError(f"unload {stimulus_id!r}: it is armed; stop (disarm) or arm another first", code=BUSY)
        self._stimuli.remove(stimulus_id)
        if self._hold is not None and self._hold.stimulus_id == stimulus_id:
            self._hold = None
        for run in self._stopping:
            if run.stimulus_id == stimulus_id:
                run.on_end = "blank"  # its textures are gone: it cannot be held

    # --- trials -----------------------------------------------------------------------------------

    def arm(
        self,
        stimulus_id: str,
        *,
        trial_id: TrialId,
        start_frame: int = 0,
        end_frame: int | None = None,
        loops: int = 1,
        on_end: OnEnd = "blank",
        by: Controller | None = None,
    ) -> msg.ArmResult:
        """Prepare the next trial of controller `by` (replaces what it armed); refused while a trial
        plays, and over another controller's armed trial unless the config allows takeover.

        `end_frame` is inclusive (None: the last frame); `on_end` is what the screen shows after the
        trial completes: the background, or its last frame held.
        """
        if self._run is not None:
            raise CoreError(
                f"arm trial {trial_id!r} ({stimulus_id!r}): trial {self._run.trial_id!r} is playing; "
                "stop it or wait for its trial.end",
                code=BUSY,
            )
        armed = self._armed
        if armed is not None and armed.owner is not None and by is not None and not armed.owner.same(by):
            if not self._config.allow_takeover:
                raise CoreError(
                    f"arm trial {trial_id!r} ({stimulus_id!r}): trial {armed.trial_id!r} is armed by "
                    f"{armed.owner.describe(by)}; only that connection may replace it (another may blank it, "
                    f"naming trial_id {armed.trial_id!r}), unless the rig allows takeover",
                    code=BUSY,
                )
        info = self._stimuli.get(stimulus_id)
        if info is None:
            why = "it is still loading" if self._stimuli.is_loading(stimulus_id) else f"loaded: {self._stimuli.names()}"
            raise CoreError(f"arm trial {trial_id!r}: stimulus {stimulus_id!r} is not loaded; {why}", code=NOT_LOADED)
        rate = self.frame_rate(stimulus_id, info.fps)
        self._armed = arm_trial(
            info, rate, trial_id=trial_id, start_frame=start_frame, end_frame=end_frame, loops=loops, on_end=on_end,
            by=by,
        )  # fmt: skip
        return self._armed.result

    def play(
        self,
        trial_id: TrialId | None = None,
        *,
        t_received: float,
        next_vsync: VsyncTarget,
        at: float | None = None,
        by: Controller | None = None,
    ) -> msg.PlayResult:
        """Start the armed trial on `next_vsync` (now) or on the vsync for `at`; consumes the arming.

        `trial_id`, when given, must be the armed trial's (a guard against playing the wrong trial);
        another controller than the one that armed it must give it.
        """
        if self._run is not None:
            raise CoreError(f"play: trial {self._run.trial_id!r} is playing", code=BUSY)
        if self._armed is None:
            raise CoreError("play: nothing is armed; arm a loaded stimulus first", code=NOT_ARMED)
        armed = self._armed
        if trial_id is not None and trial_id != armed.trial_id:
            raise CoreError(f"play trial {trial_id!r}: the armed trial is {armed.trial_id!r}", code=NOT_ARMED)
        check_owner("play", armed.trial_id, armed.owner, by=by, named=trial_id)
        self._run, result = start_trial(armed, t_received=t_received, next_vsync=next_vsync, at=at)
        self._armed = None
        return result

    def stop(
        self,
        *,
        t_received: float | None = None,
        then: OnEnd = "blank",
        trial_id: TrialId | None = None,
        by: Controller | None = None,
    ) -> TrialId | None:
        """End the playing (or scheduled) trial on the next vsync, then show the background or hold
        its last frame. Returns the stopped trial's id; None (and no change) when none plays, or when
        `trial_id` names another trial than the one playing (it ended already). Another controller
        than the one that armed it must name it."""
        run = self._run
        if run is None or (trial_id is not None and trial_id != run.trial_id):
            return None
        check_owner("stop", run.trial_id, run.owner, by=by, named=trial_id)
        run.stop(then=then, t_received=t_received)
        self._stopping.append(run)
        self._run = None
        return run.trial_id

    def blank(
        self, *, t_received: float | None = None, trial_id: TrialId | None = None, by: Controller | None = None
    ) -> TrialId | None:
        """Background only from the next vsync: stops a playing trial, disarms, drops a held frame.

        Returns the stopped trial's id, None when none played. Another controller's armed or playing
        trial must be named (`trial_id`), or nothing changes (`not_owner`).
        """
        current = self._run if self._run is not None else self._armed
        if current is not None:
            check_owner("blank", current.trial_id, current.owner, by=by, named=trial_id)
        self._hold = None
        self._armed = None
        return self.stop(t_received=t_received, then="blank")

    def set_fixation(self, fixation: FixationState) -> None:
        """Show this fixation spot from the next vsync (e.g. `core.fixation.changed(dimmed=True)`)."""
        self._fixation = fixation

    # --- the frame path -----------------------------------------------------------------------------

    def plan(self, target: VsyncTarget) -> FramePlan:
        """What to draw for the vsync the next swap will land on."""
        if self._inflight is not None:
            raise CoreError(f"plan(vsync {target.vsync}): the previous plan was not flipped yet", code=BAD_STATE)
        step = self._next_step(target)
        self._stopping.clear()
        if step.completed:
            self._run = None
        for done in step.ending:
            done.end_plan_vsync = target.vsync
        self._hold = step.hold
        if step.run is not None:
            step.run.planned(step.plan)
        self._inflight = _Inflight(plan=step.plan, run=step.run, ending=step.ending)
        self._last_plan = step.plan
        return step.plan

    def peek(self, target: VsyncTarget) -> FramePlan:
        """What `plan(target)` will return if no command comes first and, while a plan is in flight
        (`target` is then a later vsync), that plan flips on its vsync. Changes nothing: the scheduler
        draws it ahead, and draws again should the real plan differ."""
        return self._next_step(target).plan

    def peek_onset(self, target: VsyncTarget) -> FramePlan | None:
        """What `plan(target)` will return if the armed trial is played now to start on `target`
        (its first frame); None when nothing is armed. Changes nothing."""
        if self._armed is None:
            return None
        return frame_plan(self._armed.trial_id, self._armed.schedule, target, 0, onset=True, fixation=self._fixation)

    def record_flip(self, flip: Flip) -> tuple[CoreEvent, ...]:
        """The planned frame reached the screen; returns the events to publish, in order."""
        inflight = self._inflight
        if inflight is None:
            raise CoreError(f"record_flip at t={flip.t_flip:.6f} s: no plan was made for it", code=BAD_STATE)
        self._inflight = None
        counted = self._tracker.count(flip, planned_vsync=inflight.plan.vsync)
        events: list[CoreEvent] = []
        for done in inflight.ending:
            events.extend(done.finish(counted))
        if inflight.run is not None:
            events.extend(inflight.run.record(counted, inflight.plan))
        return tuple(events)

    def _next_step(self, target: VsyncTarget) -> Step:
        """The plan for `target` and what making it changes, computed without changing anything."""
        return next_step(target, run=self._run, stopping=self._stopping, hold=self._hold, fixation=self._fixation)
