"""One trial in flight: its onset, its schedule against the vsync count, and its log.

Timing policy (what a lab can rely on):
- The onset is the first refresh planned on or after the target vsync. The schedule is then anchored
  on the vsync the onset actually flipped on, so a late onset never shortens frame 0.
- After the onset the schedule is locked to the vsync grid: the frame on screen at vsync v is the one
  scheduled for `v - onset_vsync` refreshes after the onset. A missed refresh therefore shortens the
  frames it hits (with one refresh per frame, drops them) instead of shifting the rest of the trial,
  and the trial ends on time. Every missed refresh is reported with the frames it hit.
"""

from __future__ import annotations

from typing import Literal

from presenter.core.errors import BAD_STATE, CoreError
from presenter.core.events import CoreEvent, EndReason, FlipLog, FrameFlip, FrameMissed, TrialEnd, TrialLog, TrialOnset
from presenter.core.frame_plan import FramePlan, TrialId
from presenter.core.owner import Controller
from presenter.core.schedule import Schedule
from presenter.core.vsync import CountedFlip

__all__ = ["OnEnd", "TrialRun"]

OnEnd = Literal["blank", "hold"]  # what the screen shows after a trial: background, or its last frame


class TrialRun:
    """The mutable record of one trial; the core owns it, events and the log are frozen snapshots."""

    __slots__ = (
        "_anchor",
        "_flips",
        "_misses",
        "at",
        "end_plan_vsync",
        "last_planned",
        "on_end",
        "onset_vsync",
        "owner",
        "reason",
        "schedule",
        "t_onset",
        "t_received",
        "t_stop_received",
        "t_target",
        "target_vsync",
        "trial_id",
    )

    def __init__(
        self,
        *,
        trial_id: TrialId,
        schedule: Schedule,
        t_received: float,
        at: float | None,
        target_vsync: int,
        t_target: float,
        on_end: OnEnd,
        owner: Controller | None = None,
    ) -> None:
        self.trial_id = trial_id
        self.owner = owner  # the controller that armed it (None: the presenter itself)
        self.schedule = schedule
        self.t_received = t_received
        self.at = at
        self.target_vsync = target_vsync
        self.t_target = t_target
        self._anchor: int | None = None  # the onset's vsync: provisional when planned, actual once flipped
        self.onset_vsync: int | None = None
        self.t_onset: float | None = None
        self.last_planned: tuple[int, int] | None = None  # (position, frame) of the last frame planned
        self.end_plan_vsync: int | None = None  # the vsync of the first plan without this trial
        self.reason: EndReason = "completed"
        self.on_end: OnEnd = on_end
        self.t_stop_received: float | None = None
        self._flips = FlipLog(trial_id=trial_id, stimulus_id=schedule.stimulus_id)
        self._misses: list[FrameMissed] = []

    @property
    def stimulus_id(self) -> str:
        return self.schedule.stimulus_id

    def refresh_for(self, vsync: int) -> tuple[int, bool] | None:
        """The trial refresh (0 = onset) a plan for `vsync` shows, and whether it is the onset; None
        while the onset is still ahead. With the onset's plan in flight, as if it flips on its vsync."""
        if self._anchor is None:
            return (0, True) if vsync >= self.target_vsync else None
        return vsync - self._anchor, False

    def planned(self, plan: FramePlan) -> None:
        """A plan for one of this trial's frames was made: the first anchors the schedule (provisionally,
        until it has flipped: `record` anchors it on the vsync it flipped on)."""
        if self._anchor is None:
            self._anchor = plan.vsync
        if plan.position is not None and plan.left_frame is not None:
            self.last_planned = (plan.position, plan.left_frame)

    def stop(self, *, then: OnEnd, t_received: float | None) -> None:
        self.reason = "stopped"
        self.on_end = then
        self.t_stop_received = t_received

    def record(self, flip: CountedFlip, plan: FramePlan) -> list[CoreEvent]:
        """Bookkeeping for a flip that showed this trial's `plan`; returns its events."""
        if plan.position is None or plan.left_frame is None:
            raise CoreError(
                f"trial {self.trial_id!r}: record() needs a frame plan, got {plan.content!r}", code=BAD_STATE
            )
        events: list[CoreEvent] = []
        if plan.onset:
            self._anchor = flip.vsync
            self.onset_vsync = flip.vsync
            self.t_onset = flip.t_flip
            events.append(
                TrialOnset(
                    trial_id=self.trial_id,
                    stimulus_id=self.stimulus_id,
                    t_received=self.t_received,
                    at=self.at,
                    target_vsync=self.target_vsync,
                    t_target=self.t_target,
                    vsync=flip.vsync,
                    t_flip=flip.t_flip,
                    late_refreshes=flip.vsync - self.target_vsync,
                )
            )
            late = tuple(range(plan.vsync, flip.vsync))
            if late:
                events.append(self._missed(flip, late, (plan.position,)))
        elif flip.missed:
            # The image drawn for a missed vsync lands on this flip's vsync, so the frame scheduled
            # here loses (some or all of) its refreshes too: it is hit as well, and reported, never
            # dropped in silence.
            hit = self._positions_at(flip.missed)
            here = self._positions_at((flip.vsync,))
            hit += tuple(p for p in here if p != plan.position and p not in hit)
            events.append(self._missed(flip, flip.missed, hit))
        shown = FrameFlip(
            trial_id=self.trial_id,
            stimulus_id=self.stimulus_id,
            vsync=flip.vsync,
            t_flip=flip.t_flip,
            planned_vsync=plan.vsync,
            frame=plan.left_frame,
            position=plan.position,
            loop=self.schedule.loop_of(plan.position),
            photodiode=plan.photodiode,
            dimmed=plan.fixation.visible and plan.fixation.dimmed,
        )
        self._flips.append(shown)
        events.append(shown)
        return events

    def finish(self, flip: CountedFlip) -> list[CoreEvent]:
        """The flip on which this trial's frames left the screen; returns its events, TrialEnd last."""
        end_plan = flip.vsync if self.end_plan_vsync is None else self.end_plan_vsync
        events: list[CoreEvent] = []
        if self.onset_vsync is not None:
            missed = tuple(vsync for vsync in flip.missed if vsync < end_plan)
            if missed:
                events.append(self._missed(flip, missed, self._positions_at(missed)))
        log = TrialLog(
            trial_id=self.trial_id,
            stimulus_id=self.stimulus_id,
            start_frame=self.schedule.start_frame,
            end_frame=self.schedule.end_frame,
            loops=self.schedule.loops,
            fps=self.schedule.rate.fps,
            refresh_hz=self.schedule.rate.refresh_hz,
            hold_refreshes=self.schedule.rate.hold_refreshes,
            t_received=self.t_received,
            at=self.at,
            target_vsync=self.target_vsync,
            t_target=self.t_target,
            onset_vsync=self.onset_vsync,
            t_onset=self.t_onset,
            flips=self._flips.seal(),
            misses=tuple(self._misses),
            end_vsync=flip.vsync,
            t_end=flip.t_flip,
            reason=self.reason,
            t_stop_received=self.t_stop_received,
            positions_planned=self.schedule.positions,
            controller=_controller_name(self.owner),
        )
        events.append(
            TrialEnd(
                trial_id=self.trial_id,
                stimulus_id=self.stimulus_id,
                reason=self.reason,
                vsync=flip.vsync,
                t_end=flip.t_flip,
                frames_shown=log.frames_shown,
                missed_refreshes=log.missed_refreshes,
                log=log,
            )
        )
        return events

    def _positions_at(self, vsyncs: tuple[int, ...]) -> tuple[int, ...]:
        """The positions the schedule had for these vsyncs (within the trial), each once, in order."""
        anchor = self.onset_vsync
        if anchor is None:
            return ()
        total = self.schedule.total_refreshes
        positions = (self.schedule.position_at(v - anchor) for v in vsyncs if 0 <= v - anchor < total)
        return tuple(dict.fromkeys(positions))

    def _missed(self, flip: CountedFlip, missed: tuple[int, ...], positions: tuple[int, ...]) -> FrameMissed:
        event = FrameMissed(
            trial_id=self.trial_id,
            stimulus_id=self.stimulus_id,
            vsync=flip.vsync,
            t_flip=flip.t_flip,
            missed_vsyncs=missed,
            frames_hit=tuple(self.schedule.frame_of(p) for p in positions),
            positions_hit=positions,
        )
        self._misses.append(event)
        return event


def _controller_name(owner: Controller | None) -> str:
    """How the log names a trial's owner: its hello name, else its connection; "" for the presenter's own."""
    if owner is None:
        return ""
    return owner.name or f"connection {owner.key.hex()}"
