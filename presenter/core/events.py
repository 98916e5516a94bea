"""Event data the core returns for the service to publish, and the per-trial log.

Plain frozen dataclasses: the core never formats, sends or writes them. The service maps them onto
the protocol's events (`trial.onset`, `frame`, `frame.missed`, `trial.end`, `stimulus.loaded`) and
hands `TrialEnd.log` to the writer thread for `events.tsv`. Times are presenter seconds; vsyncs are
the clock's counts.
"""

from __future__ import annotations

from array import array
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Literal, overload

from presenter.core.errors import BAD_STATE, CoreError
from presenter.core.frame_plan import TrialId

__all__ = [
    "CoreEvent",
    "EndReason",
    "FlipLog",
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
    dimmed: bool = False  # the fixation spot was dimmed on this flip


class FlipLog(Sequence[FrameFlip]):
    """A trial's flips in order, kept as columns of numbers; items are read back as `FrameFlip`s.

    A 10-minute trial at 60 Hz has 36,000 flips. As objects they would stay tracked by Python's
    garbage collector until the log is written and dropped, and each full collection between trials
    would walk them (13 ms measured on the development VM, a missed refresh); arrays of numbers are
    not walked at all. `frames_shown` is counted as flips are added: positions never go back in a
    trial (the schedule follows the vsync count), so a position not seen before is greater than the last.
    """

    __slots__ = ("_dimmed", "_frame", "_loop", "_photodiode", "_planned", "_position", "_sealed", "_shown",
                 "_t_flip", "_vsync", "stimulus_id", "trial_id")  # fmt: skip

    def __init__(self, *, trial_id: TrialId, stimulus_id: str) -> None:
        self.trial_id = trial_id
        self.stimulus_id = stimulus_id
        self._vsync = array("q")
        self._t_flip = array("d")
        self._planned = array("q")
        self._frame = array("q")
        self._position = array("q")
        self._loop = array("q")
        self._photodiode = array("b")
        self._dimmed = array("b")
        self._shown = 0
        self._sealed = False

    @property
    def frames_shown(self) -> int:
        """Distinct positions of the played sequence among the flips."""
        return self._shown

    def append(self, flip: FrameFlip) -> None:
        if self._sealed:
            raise CoreError(f"trial {self.trial_id!r}: its flip log is sealed (the trial ended)", code=BAD_STATE)
        if not self._position or flip.position > self._position[-1]:
            self._shown += 1
        self._vsync.append(flip.vsync)
        self._t_flip.append(flip.t_flip)
        self._planned.append(flip.planned_vsync)
        self._frame.append(flip.frame)
        self._position.append(flip.position)
        self._loop.append(flip.loop)
        self._photodiode.append(flip.photodiode)
        self._dimmed.append(flip.dimmed)

    def seal(self) -> FlipLog:
        """No more flips: the trial has ended and hands its log on (without a copy, which for a long
        trial costs a refresh's worth of page faults); returns the log."""
        self._sealed = True
        return self

    def __len__(self) -> int:
        return len(self._vsync)

    @overload
    def __getitem__(self, index: int) -> FrameFlip: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[FrameFlip, ...]: ...

    def __getitem__(self, index: int | slice) -> FrameFlip | tuple[FrameFlip, ...]:
        if isinstance(index, slice):
            return tuple(self._item(i) for i in range(*index.indices(len(self))))
        return self._item(range(len(self))[index])  # range indexing: negative indices, IndexError

    def __iter__(self) -> Iterator[FrameFlip]:
        return (self._item(i) for i in range(len(self)))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FlipLog):
            return NotImplemented
        return (self.trial_id, self.stimulus_id) == (other.trial_id, other.stimulus_id) and all(
            getattr(self, name) == getattr(other, name)
            for name in ("_vsync", "_t_flip", "_planned", "_frame", "_position", "_loop", "_photodiode", "_dimmed")
        )

    __hash__ = None  # type: ignore[assignment]  # appended to while the trial runs

    def __repr__(self) -> str:
        return f"FlipLog(trial_id={self.trial_id!r}, stimulus_id={self.stimulus_id!r}, flips={len(self)})"

    def _item(self, i: int) -> FrameFlip:
        return FrameFlip(
            trial_id=self.trial_id,
            stimulus_id=self.stimulus_id,
            vsync=self._vsync[i],
            t_flip=self._t_flip[i],
            planned_vsync=self._planned[i],
            frame=self._frame[i],
            position=self._position[i],
            loop=self._loop[i],
            photodiode=bool(self._photodiode[i]),
            dimmed=bool(self._dimmed[i]),
        )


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
    flips: FlipLog  # every flip of the trial, as published on the `frame` topic
    misses: tuple[FrameMissed, ...]
    end_vsync: int  # the first vsync on which the trial's frames were no longer shown
    t_end: float
    reason: EndReason
    t_stop_received: float | None
    positions_planned: int  # positions the trial was to show (all loops)
    controller: str = ""  # who armed it: its hello name, its connection when it gave none ("" for the presenter)

    @property
    def missed_refreshes(self) -> int:
        return sum(miss.missed_refreshes for miss in self.misses)

    @property
    def frames_shown(self) -> int:
        """Distinct positions of the played sequence that reached the screen."""
        return self.flips.frames_shown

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
