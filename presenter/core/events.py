"""Event data the core returns for the service to publish, and the per-trial log.

Plain frozen dataclasses: the core never formats, sends or writes them. The service maps them onto
the protocol's events (`trial.onset`, `frame`, `frame.missed`, `trial.end`, `stimulus.loaded`) and
hands `TrialEnd.log` to the writer thread for `events.tsv`. Times are presenter seconds; vsyncs are
the clock's counts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from presenter.core.plan import TrialId

__all__ = [
    "CoreEvent",
    "EndReason",
    "FrameFlip",
    "FrameMissed",
    "StimulusLoaded",
    "TrialEnd",
    "TrialLog",
    "TrialOnset",
]

EndReason = Literal["completed", "stopped"]


@dataclass(frozen=True, slots=True, kw_only=True)
class StimulusLoaded:
    stimulus_id: str
    frame_count: int
    fps: float


@dataclass(frozen=True, slots=True, kw_only=True)
class TrialOnset:
    """The first frame of a trial reached the screen."""

    trial_id: TrialId
    stimulus_id: str
    t_received: float  # when the play command was received
    at: float | None  # the requested presenter time; None for "now"
    target_vsync: int  # the vsync the onset was scheduled for
    t_target: float  # its predicted time
    vsync: int  # the vsync the onset actually flipped on
    t_flip: float
    late_refreshes: int  # vsync - target_vsync (0: on target)


@dataclass(frozen=True, slots=True, kw_only=True)
class FrameFlip:
    """One refresh of a trial reached the screen (the `frame` topic: one per flip)."""

    trial_id: TrialId
    stimulus_id: str
    vsync: int
    t_flip: float
    planned_vsync: int  # the vsync it was drawn for; later than that means it came late
    frame: int  # stimulus frame index (both eyes)
    position: int  # index in the played sequence, across loops
    loop: int
    photodiode: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class FrameMissed:
    """Refreshes at which a trial's scheduled image did not reach the screen.

    `missed_vsyncs` are the vsyncs between the previous flip and this one (for a late onset: the vsyncs
    from the planned one up to the actual one); `frames_hit` the stimulus frames the schedule had for
    them, `positions_hit` the same as positions in the played sequence.
    """

    trial_id: TrialId
    stimulus_id: str
    vsync: int  # the flip that came after the gap
    t_flip: float
    missed_vsyncs: tuple[int, ...]
    frames_hit: tuple[int, ...]
    positions_hit: tuple[int, ...]

    @property
    def missed_refreshes(self) -> int:
        return len(self.missed_vsyncs)


@dataclass(frozen=True, slots=True, kw_only=True)
class TrialLog:
    """Everything that happened in one trial, from trigger receipt to end."""

    trial_id: TrialId
    stimulus_id: str
    start_frame: int
    end_frame: int  # inclusive
    loops: int
    fps: float
    refresh_hz: float
    hold_refreshes: int | None  # None when resampled
    t_received: float
    at: float | None
    target_vsync: int
    t_target: float
    onset_vsync: int | None  # None when stopped before the onset
    t_onset: float | None
    flips: tuple[FrameFlip, ...]  # every flip of the trial, as published on the `frame` topic
    misses: tuple[FrameMissed, ...]
    end_vsync: int  # the first vsync on which the trial's frames were no longer shown
    t_end: float
    reason: EndReason
    t_stop_received: float | None
    positions_planned: int  # positions the trial was to show (all loops)

    @property
    def missed_refreshes(self) -> int:
        return sum(miss.missed_refreshes for miss in self.misses)

    @property
    def frames_shown(self) -> int:
        """Distinct positions of the played sequence that reached the screen."""
        return len({flip.position for flip in self.flips})

    @property
    def duration_s(self) -> float:
        """From the onset flip to the end flip; 0 when the trial never started."""
        return 0.0 if self.t_onset is None else self.t_end - self.t_onset


@dataclass(frozen=True, slots=True, kw_only=True)
class TrialEnd:
    """The trial's frames left the screen (completed, or stopped/blanked by command)."""

    trial_id: TrialId
    stimulus_id: str
    reason: EndReason
    vsync: int
    t_end: float
    frames_shown: int
    missed_refreshes: int
    log: TrialLog


CoreEvent = StimulusLoaded | TrialOnset | FrameFlip | FrameMissed | TrialEnd
