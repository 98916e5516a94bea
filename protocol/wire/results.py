"""The `result` of each command's ok reply: one class per command (`Command.RESULT` names it).

Field specs are in the annotations (see `protocol.schema`). PROTOCOL.md documents each of them; keep
the two in step.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Annotated, Literal

from protocol.errors import ErrorCode, ValidationError
from protocol.schema.compound_specs import Maybe, Nested, TupleOf
from protocol.schema.specs import Bool, Choice, Int, Text
from protocol.schema.stimulus_values import MAX_EYE_SIDE, STIMULUS_ID, LayoutKind
from protocol.wire.fields import (
    COUNT,
    FIX_RADIUS,
    FRAME_COUNT,
    FRAME_INDEX,
    ID,
    LAYOUT,
    MAX_LIST_ITEMS,
    MAX_LOOPS,
    MESSAGE_TEXT,
    NAME,
    RATE_HZ,
    SCREEN_COORD,
    TIME_S,
    UNIT,
    VSYNC,
    Message,
    TrialId,
)

__all__ = [
    "ArmResult",
    "BlankResult",
    "CatalogResult",
    "FixationState",
    "HelloResult",
    "ListedStimulus",
    "LoadResult",
    "PlayResult",
    "PresenterState",
    "RescanResult",
    "Result",
    "ShutdownResult",
    "StatusResult",
    "StopResult",
    "TimeResult",
    "UnloadResult",
]

LoadState = Literal["loading", "loaded"]
PresenterState = Literal["idle", "loading", "armed", "playing"]
RescanState = Literal["started", "running"]

WARNINGS = TupleOf(MESSAGE_TEXT, 64)
OWNER_NAME = Text(0, 64)  # a controller's hello name; "" for one that gave none
STIMULUS_IDS = TupleOf(STIMULUS_ID, MAX_LIST_ITEMS)
EYE_SIDE = Int(1, MAX_EYE_SIDE)  # pixels of one eye's picture


class Result(Message):
    """Base of the `result` payloads of ok replies."""

    __slots__ = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class HelloResult(Result):
    """Who answered: the presenter's software and rig, its refresh rate and its clock now."""

    software: Annotated[str, NAME]
    rig: Annotated[str, NAME]
    refresh_hz: Annotated[float, RATE_HZ]
    t: Annotated[float, TIME_S]


@dataclass(frozen=True, slots=True, kw_only=True)
class TimeResult(Result):
    """The presenter clock at the moment it processed the `time` command."""

    t: Annotated[float, TIME_S]


@dataclass(frozen=True, slots=True, kw_only=True)
class ListedStimulus(Message):
    """One stimulus as the `catalog` command lists it (not a `catalog.toml` entry: that is
    `protocol.stimulus.CatalogEntry`); `ok` false (with `error`) for an entry that cannot be read or
    verified, whose `frames` and `fps` are null where they are not known."""

    stimulus: Annotated[str, STIMULUS_ID]
    frames: Annotated[int | None, Maybe(FRAME_COUNT)]
    fps: Annotated[float | None, Maybe(RATE_HZ)]
    loaded: Annotated[bool, Bool()]
    ok: Annotated[bool, Bool()] = True
    error: Annotated[str | None, Maybe(MESSAGE_TEXT)] = None
    layout: Annotated[LayoutKind | None, Maybe(LAYOUT)] = None  # how the eyes are stored
    eye_width: Annotated[int | None, Maybe(EYE_SIDE)] = None  # one eye's picture, pixels
    eye_height: Annotated[int | None, Maybe(EYE_SIDE)] = None
    duration_s: Annotated[float | None, Maybe(TIME_S)] = None  # frames / fps

    def check(self) -> None:
        if self.ok == (self.error is not None) or (self.ok and (self.frames is None or self.fps is None)):
            allowed = "ok true with frames and fps and error null, or ok false with an error"
            raise ValidationError(
                f"catalog entry {self.stimulus!r}: ok = {self.ok}, error = {self.error!r}, frames = {self.frames!r}, "
                f"fps = {self.fps!r}: expected {allowed}",
                code=ErrorCode.OUT_OF_RANGE,
                field="error",
                allowed=allowed,
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class CatalogResult(Result):
    """The stimuli the presenter lists, from the `catalog` command's `start`: as many as fit one reply.
    `total` counts them all; `next` is the `start` of the next page (null: this was the last)."""

    stimuli: Annotated[tuple[ListedStimulus, ...], TupleOf(Nested(ListedStimulus), MAX_LIST_ITEMS)]
    total: Annotated[int, COUNT] = 0
    next: Annotated[int | None, Maybe(COUNT)] = None


@dataclass(frozen=True, slots=True, kw_only=True)
class RescanResult(Result):
    """`started`: the catalog is being read again; `running`: a rescan was running already. Either way
    a `catalog.rescanned` event follows."""

    state: Annotated[RescanState, Choice(typing.get_args(RescanState))]


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadResult(Result):
    """`loading`: decoding started, a `stimulus.loaded` event follows; `loaded`: it already was."""

    stimulus: Annotated[str, STIMULUS_ID]
    state: Annotated[LoadState, Choice(typing.get_args(LoadState))]


@dataclass(frozen=True, slots=True, kw_only=True)
class UnloadResult(Result):
    """The stimulus whose frames were released, and how many bytes of GPU memory that freed."""

    stimulus: Annotated[str, STIMULUS_ID]
    bytes_freed: Annotated[int, COUNT]


@dataclass(frozen=True, slots=True, kw_only=True)
class ArmResult(Result):
    """The armed trial: its frame range (end resolved), refreshes per frame and in all, duration, warnings."""

    trial_id: Annotated[TrialId, ID]
    stimulus: Annotated[str, STIMULUS_ID]
    start_frame: Annotated[int, FRAME_INDEX]
    end_frame: Annotated[int, FRAME_INDEX]
    frames: Annotated[int, FRAME_COUNT]
    loops: Annotated[int, Int(1, MAX_LOOPS)]
    refreshes_per_frame: Annotated[float, RATE_HZ]
    total_refreshes: Annotated[int, COUNT]
    duration_s: Annotated[float, TIME_S]
    warnings: Annotated[tuple[str, ...], WARNINGS] = ()

    def check(self) -> None:
        span = self.end_frame - self.start_frame + 1
        if span != self.frames:
            allowed = f"end_frame - start_frame + 1 = {span}"
            raise ValidationError(
                f"arm result field 'frames' = {self.frames} for frames {self.start_frame}..{self.end_frame}: "
                f"expected {allowed}",
                code=ErrorCode.OUT_OF_RANGE,
                field="frames",
                allowed=allowed,
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class PlayResult(Result):
    """When the armed trial will start: its first frame's vsync and that vsync's predicted flip time.

    `late` is true when `at` had already passed (the trial then starts on the next vsync); `warnings`
    says so in words.
    """

    trial_id: Annotated[TrialId, ID]
    t_receipt: Annotated[float, TIME_S]
    target_vsync: Annotated[int, VSYNC]
    t_target: Annotated[float, TIME_S]
    late: Annotated[bool, Bool()] = False
    warnings: Annotated[tuple[str, ...], WARNINGS] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class StopResult(Result):
    """The trial stopped (null when none played) and the vsync from which the screen is blank/held."""

    trial_id: Annotated[TrialId | None, Maybe(ID)]
    target_vsync: Annotated[int, VSYNC]


@dataclass(frozen=True, slots=True, kw_only=True)
class BlankResult(Result):
    """The vsync from which the screen shows only the background (and overlays)."""

    target_vsync: Annotated[int, VSYNC]


@dataclass(frozen=True, slots=True, kw_only=True)
class FixationState(Result):
    """The fixation spot as it is now: the `fixation` command's result and part of `status`."""

    visible: Annotated[bool, Bool()]
    x: Annotated[float, SCREEN_COORD]
    y: Annotated[float, SCREEN_COORD]
    radius: Annotated[float, FIX_RADIUS]
    luminance: Annotated[float, UNIT]
    dim_luminance: Annotated[float, UNIT]
    dimmed: Annotated[bool, Bool()]


@dataclass(frozen=True, slots=True, kw_only=True)
class StatusResult(Result):
    """Everything a late subscriber needs: state, the current trial and frame, loads, fixation."""

    state: Annotated[PresenterState, Choice(typing.get_args(PresenterState))]
    t: Annotated[float, TIME_S]
    vsync: Annotated[int | None, Maybe(VSYNC)]
    refresh_hz: Annotated[float, RATE_HZ]
    trial_id: Annotated[TrialId | None, Maybe(ID)]
    stimulus: Annotated[str | None, Maybe(STIMULUS_ID)]
    frame: Annotated[int | None, Maybe(FRAME_INDEX)]
    loaded: Annotated[tuple[str, ...], STIMULUS_IDS]
    loading: Annotated[tuple[str, ...], STIMULUS_IDS]
    missed_refreshes: Annotated[int, COUNT]
    fixation: Annotated[FixationState, Nested(FixationState)]
    owner: Annotated[str | None, Maybe(OWNER_NAME)] = None


@dataclass(frozen=True, slots=True, kw_only=True)
class ShutdownResult(Result):
    """Empty: the presenter acknowledged and will exit after this reply."""
