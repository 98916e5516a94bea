"""The events the presenter publishes: one class per topic.

Every event carries `seq` (per topic: 0 for the first event of that topic since the presenter started,
then +1 for each; the publisher sets it, so a subscriber sees gaps) and `t` (presenter time when the
event was published). Field specs are in the annotations (see `protocol.schema`).
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal

from protocol.errors import ErrorCode, ValidationError
from protocol.schema.compound_specs import Maybe, TupleOf
from protocol.schema.specs import Bool, Choice, EnumOf, Int
from protocol.schema.stimulus_values import STIMULUS_ID
from protocol.wire.fields import (
    COUNT,
    FRAME_COUNT,
    FRAME_INDEX,
    ID,
    MAX_LIST_ITEMS,
    MAX_LOOPS,
    MAX_SAFE_INT,
    MESSAGE_TEXT,
    RATE_HZ,
    TIME_S,
    VSYNC,
    Message,
    TrialId,
)

__all__ = [
    "CatalogRescanned",
    "EndReason",
    "Event",
    "FrameMissed",
    "FrameShown",
    "LogEvent",
    "LogLevel",
    "StimulusLoaded",
    "TrialEnd",
    "TrialOnset",
]

EndReason = Literal["completed", "stopped", "error"]
LogLevel = Literal["debug", "info", "warning", "error"]
STIMULUS_IDS = TupleOf(STIMULUS_ID, MAX_LIST_ITEMS)


@dataclass(frozen=True, slots=True, kw_only=True)
class Event(Message):
    """Base of the events. `TOPIC` is the first ZeroMQ frame of the event."""

    TOPIC: ClassVar[str]
    seq: Annotated[int, COUNT]
    t: Annotated[float, TIME_S]


@dataclass(frozen=True, slots=True, kw_only=True)
class TrialOnset(Event):
    """A trial's first frame flipped: when `play` arrived, which vsync was targeted, which one it got."""

    TOPIC: ClassVar[str] = "trial.onset"
    trial_id: Annotated[TrialId, ID]
    stimulus: Annotated[str, STIMULUS_ID]
    t_receipt: Annotated[float, TIME_S]
    at: Annotated[float | None, Maybe(TIME_S)]
    target_vsync: Annotated[int, VSYNC]
    t_target: Annotated[float, TIME_S]
    vsync: Annotated[int, VSYNC]
    t_flip: Annotated[float, TIME_S]


@dataclass(frozen=True, slots=True, kw_only=True)
class FrameShown(Event):
    """One refresh of a playing trial: which stimulus frame (of which loop) flipped at which vsync.

    `position` counts the frames of the played sequence across loops (0 = the trial's first frame).
    """

    TOPIC: ClassVar[str] = "frame"
    trial_id: Annotated[TrialId, ID]
    frame: Annotated[int, FRAME_INDEX]
    loop: Annotated[int, Int(0, MAX_LOOPS - 1)]
    position: Annotated[int, COUNT]
    vsync: Annotated[int, VSYNC]
    t_flip: Annotated[float, TIME_S]


@dataclass(frozen=True, slots=True, kw_only=True)
class FrameMissed(Event):
    """A flip landed `missed_refreshes` vsyncs late (at `vsync`); `frames` were held too long or skipped."""

    TOPIC: ClassVar[str] = "frame.missed"
    trial_id: Annotated[TrialId, ID]
    vsync: Annotated[int, VSYNC]
    t_flip: Annotated[float, TIME_S]
    missed_refreshes: Annotated[int, Int(1, MAX_SAFE_INT)]
    frames: Annotated[tuple[int, ...], TupleOf(FRAME_INDEX, MAX_LIST_ITEMS)]


@dataclass(frozen=True, slots=True, kw_only=True)
class TrialEnd(Event):
    """A trial ended: frames shown, refreshes missed, why; `vsync`/`t_end`: the first refresh without it."""

    TOPIC: ClassVar[str] = "trial.end"
    trial_id: Annotated[TrialId, ID]
    stimulus: Annotated[str, STIMULUS_ID]
    frames_shown: Annotated[int, COUNT]
    missed_refreshes: Annotated[int, COUNT]
    vsync: Annotated[int, VSYNC]
    t_end: Annotated[float, TIME_S]
    reason: Annotated[EndReason, Choice(typing.get_args(EndReason))]


@dataclass(frozen=True, slots=True, kw_only=True)
class StimulusLoaded(Event):
    """A `load` finished: on success the frame count, rate and GPU bytes; on failure an error code/message."""

    TOPIC: ClassVar[str] = "stimulus.loaded"
    stimulus: Annotated[str, STIMULUS_ID]
    ok: Annotated[bool, Bool()]
    frames: Annotated[int | None, Maybe(FRAME_COUNT)] = None
    fps: Annotated[float | None, Maybe(RATE_HZ)] = None
    bytes: Annotated[int | None, Maybe(COUNT)] = None
    error_code: Annotated[ErrorCode | None, Maybe(EnumOf(ErrorCode))] = None
    error_message: Annotated[str | None, Maybe(MESSAGE_TEXT)] = None

    def check(self) -> None:
        present = {name: getattr(self, name) is not None for name in _LOAD_FIELDS + _ERROR_FIELDS}
        if self.ok:
            rules = [(name, "a value when ok is true", not present[name]) for name in _LOAD_FIELDS]
            rules += [(name, "null when ok is true", present[name]) for name in _ERROR_FIELDS]
        else:
            rules = [(name, "a value when ok is false", not present[name]) for name in _ERROR_FIELDS]
        for name, allowed, broken in rules:
            if broken:
                raise ValidationError(
                    f"stimulus.loaded field '{name}' = {getattr(self, name)!r} with ok = {self.ok}: expected {allowed}",
                    code=ErrorCode.OUT_OF_RANGE,
                    field=name,
                    allowed=allowed,
                )


_LOAD_FIELDS = ("frames", "fps", "bytes")
_ERROR_FIELDS = ("error_code", "error_message")


@dataclass(frozen=True, slots=True, kw_only=True)
class CatalogRescanned(Event):
    """A rescan of the catalog finished (the `rescan` command, or `serve --watch` seeing a change).

    `ok` false: the catalog file could not be read (`error` says why) and the previous catalog stays.
    `added`, `removed`, `changed` and `broken` list stimulus ids (at most 4096 each; ids that do not
    fit one event come in several in a row); `stimuli` counts the entries that can be served now.
    """

    TOPIC: ClassVar[str] = "catalog.rescanned"
    ok: Annotated[bool, Bool()]
    stimuli: Annotated[int, COUNT]
    added: Annotated[tuple[str, ...], STIMULUS_IDS] = ()
    removed: Annotated[tuple[str, ...], STIMULUS_IDS] = ()
    changed: Annotated[tuple[str, ...], STIMULUS_IDS] = ()
    broken: Annotated[tuple[str, ...], STIMULUS_IDS] = ()
    error: Annotated[str | None, Maybe(MESSAGE_TEXT)] = None

    def check(self) -> None:
        if self.ok == (self.error is not None):
            allowed = "ok true with error null, or ok false with an error"
            raise ValidationError(
                f"catalog.rescanned: ok = {self.ok}, error = {self.error!r}: expected {allowed}",
                code=ErrorCode.OUT_OF_RANGE,
                field="error",
                allowed=allowed,
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class LogEvent(Event):
    """A line of the presenter's log that controllers should see (warnings, errors, notices)."""

    TOPIC: ClassVar[str] = "log"
    level: Annotated[LogLevel, Choice(typing.get_args(LogLevel))]
    message: Annotated[str, MESSAGE_TEXT]
