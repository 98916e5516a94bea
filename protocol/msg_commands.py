"""The commands a controller sends, and the `result` of each command's ok reply.

Every command class names its wire name (`CMD`) and its result class (`RESULT`); field specs are in the
annotations (see `protocol.schema`). PROTOCOL.md documents each of them; keep the two in step.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal

from protocol.errors import ValidationError
from protocol.msg_schema import (
    CLOCK_OFFSET,
    COUNT,
    FIX_RADIUS,
    FRAME_COUNT,
    FRAME_INDEX,
    ID,
    MAX_LIST_ITEMS,
    MAX_LOOPS,
    MESSAGE_TEXT,
    NAME,
    RATE_HZ,
    SCREEN_COORD,
    STIMULUS_ID,
    TIME_S,
    UNIT,
    VSYNC,
    ErrorCode,
    Message,
)
from protocol.schema import show
from protocol.specs import Bool, Choice, Int, Maybe, Nested, Text, TupleOf
from protocol.stimulus_model import EYES, LAYOUTS, MAX_EYE_SIDE, ROW_PARITIES, Eye, RowParity
from protocol.stimulus_model import LayoutKind as Layout

__all__ = [
    "LAYOUTS",
    "Arm",
    "ArmResult",
    "Blank",
    "BlankResult",
    "Catalog",
    "CatalogEntry",
    "CatalogResult",
    "Command",
    "Fixation",
    "FixationState",
    "Hello",
    "HelloResult",
    "Layout",
    "Load",
    "LoadResult",
    "OnEnd",
    "Play",
    "PlayResult",
    "PresenterState",
    "Rescan",
    "RescanResult",
    "Result",
    "Shutdown",
    "ShutdownResult",
    "Status",
    "StatusResult",
    "Stop",
    "StopResult",
    "Time",
    "TimeResult",
    "TrialId",
    "Unload",
    "UnloadResult",
]

TrialId = int | str
OnEnd = Literal["blank", "hold"]
LoadState = Literal["loading", "loaded"]
PresenterState = Literal["idle", "loading", "armed", "playing"]

ON_END = Choice(typing.get_args(OnEnd))
LAYOUT = Choice(LAYOUTS)
LEFT_ROWS = Choice(ROW_PARITIES)
FIRST_EYE = Choice(EYES)
WARNINGS = TupleOf(MESSAGE_TEXT, 64)
OWNER_NAME = Text(0, 64)  # a controller's hello name; "" for one that gave none
STIMULUS_IDS = TupleOf(STIMULUS_ID, MAX_LIST_ITEMS)
EYE_SIDE = Int(1, MAX_EYE_SIDE)  # pixels of one eye's picture
RescanState = Literal["started", "running"]


# ---------------------------------------------------------------------------------------------- results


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
class CatalogEntry(Message):
    """One stimulus of the presenter's catalog; `ok` false (with `error`) for an entry that cannot be
    read or verified, whose `frames` and `fps` are null where they are not known."""

    stimulus: Annotated[str, STIMULUS_ID]
    frames: Annotated[int | None, Maybe(FRAME_COUNT)]
    fps: Annotated[float | None, Maybe(RATE_HZ)]
    loaded: Annotated[bool, Bool()]
    ok: Annotated[bool, Bool()] = True
    error: Annotated[str | None, Maybe(MESSAGE_TEXT)] = None
    layout: Annotated[Layout | None, Maybe(LAYOUT)] = None  # how the eyes are stored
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

    stimuli: Annotated[tuple[CatalogEntry, ...], TupleOf(Nested(CatalogEntry), MAX_LIST_ITEMS)]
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


# --------------------------------------------------------------------------------------------- commands


class Command(Message):
    """Base of the commands. `CMD` is the wire name, `RESULT` the class of its ok reply's result."""

    __slots__ = ()
    CMD: ClassVar[str]
    RESULT: ClassVar[type[Result]]


@dataclass(frozen=True, slots=True, kw_only=True)
class Hello(Command):
    """Introduce the controller (its name goes into the presenter's log)."""

    CMD: ClassVar[str] = "hello"
    RESULT: ClassVar[type[Result]] = HelloResult
    client: Annotated[str, NAME]


@dataclass(frozen=True, slots=True, kw_only=True)
class Time(Command):
    """Read the presenter clock (clock synchronisation). `offset` (with `uncertainty`), when given, is
    the controller's estimate from earlier round trips (`t_presenter = t_local + offset`), which the
    presenter records in its session log so that the lab can align its times."""

    CMD: ClassVar[str] = "time"
    RESULT: ClassVar[type[Result]] = TimeResult
    offset: Annotated[float | None, Maybe(CLOCK_OFFSET)] = None
    uncertainty: Annotated[float | None, Maybe(TIME_S)] = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Catalog(Command):
    """List the catalog's stimuli, from the `start`-th (a big catalog takes several replies)."""

    CMD: ClassVar[str] = "catalog"
    RESULT: ClassVar[type[Result]] = CatalogResult
    start: Annotated[int, COUNT] = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Rescan(Command):
    """Read the catalog folder again (new, changed and removed entries); a `catalog.rescanned` event
    says what changed."""

    CMD: ClassVar[str] = "rescan"
    RESULT: ClassVar[type[Result]] = RescanResult


@dataclass(frozen=True, slots=True, kw_only=True)
class Load(Command):
    """Decode a catalog stimulus onto the GPU. The optional fields override its manifest (foreign movies):

    `layout` with `left_rows` (row-interleaved only, required there) or `first_eye` (frame-sequential
    only, required there), and `swap_eyes`. None keeps the manifest's value.
    """

    CMD: ClassVar[str] = "load"
    RESULT: ClassVar[type[Result]] = LoadResult
    stimulus: Annotated[str, STIMULUS_ID]
    layout: Annotated[Layout | None, Maybe(LAYOUT)] = None
    left_rows: Annotated[RowParity | None, Maybe(LEFT_ROWS)] = None
    first_eye: Annotated[Eye | None, Maybe(FIRST_EYE)] = None
    swap_eyes: Annotated[bool | None, Maybe(Bool())] = None

    def check(self) -> None:
        for name, spec, layout in _LAYOUT_OPTIONS:
            value = getattr(self, name)
            if (value is None) != (self.layout == layout):
                continue
            needed = value is None
            allowed = f"{spec.describe()} with layout '{layout}'" if needed else f"null unless layout is '{layout}'"
            raise ValidationError(
                f"load field '{name}' = {show(value)} with layout = {show(self.layout)}: expected {allowed}",
                code=ErrorCode.MISSING_FIELD if needed else ErrorCode.OUT_OF_RANGE,
                field=name,
                allowed=allowed,
            )


_LAYOUT_OPTIONS = (("left_rows", LEFT_ROWS, "row-interleaved"), ("first_eye", FIRST_EYE, "frame-sequential"))


@dataclass(frozen=True, slots=True, kw_only=True)
class Unload(Command):
    """Release a loaded stimulus's frames."""

    CMD: ClassVar[str] = "unload"
    RESULT: ClassVar[type[Result]] = UnloadResult
    stimulus: Annotated[str, STIMULUS_ID]


@dataclass(frozen=True, slots=True, kw_only=True)
class Arm(Command):
    """Prepare a trial: frames start_frame..end_frame (inclusive; None = last), `loops` times."""

    CMD: ClassVar[str] = "arm"
    RESULT: ClassVar[type[Result]] = ArmResult
    stimulus: Annotated[str, STIMULUS_ID]
    trial_id: Annotated[TrialId, ID]
    start_frame: Annotated[int, FRAME_INDEX] = 0
    end_frame: Annotated[int | None, Maybe(FRAME_INDEX)] = None
    loops: Annotated[int, Int(1, MAX_LOOPS)] = 1
    on_end: Annotated[OnEnd, ON_END] = "blank"

    def check(self) -> None:
        if self.end_frame is not None and self.end_frame < self.start_frame:
            allowed = f"an integer in [{self.start_frame}, {FRAME_INDEX.hi}] (at or after start_frame), or null"
            raise ValidationError(
                f"field 'end_frame' = {self.end_frame} is before start_frame = {self.start_frame}: expected {allowed}",
                code=ErrorCode.OUT_OF_RANGE,
                field="end_frame",
                allowed=allowed,
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class Play(Command):
    """Start the armed trial at the first vsync after processing (`at` None) or at the vsync nearest `at`."""

    CMD: ClassVar[str] = "play"
    RESULT: ClassVar[type[Result]] = PlayResult
    trial_id: Annotated[TrialId | None, Maybe(ID)] = None
    at: Annotated[float | None, Maybe(TIME_S)] = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Stop(Command):
    """Stop the playing trial at the next vsync, then show the background (`blank`) or the last frame.
    `trial_id` names the trial (required to stop another controller's)."""

    CMD: ClassVar[str] = "stop"
    RESULT: ClassVar[type[Result]] = StopResult
    then: Annotated[OnEnd, ON_END] = "blank"
    trial_id: Annotated[TrialId | None, Maybe(ID)] = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Blank(Command):
    """Stop whatever plays, disarm, and show the background from the next vsync. `trial_id` names the
    armed or playing trial (required when it is another controller's)."""

    CMD: ClassVar[str] = "blank"
    RESULT: ClassVar[type[Result]] = BlankResult
    trial_id: Annotated[TrialId | None, Maybe(ID)] = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Fixation(Command):
    """Change the fixation spot; every field is optional (null = keep the current value)."""

    CMD: ClassVar[str] = "fixation"
    RESULT: ClassVar[type[Result]] = FixationState
    visible: Annotated[bool | None, Maybe(Bool())] = None
    x: Annotated[float | None, Maybe(SCREEN_COORD)] = None
    y: Annotated[float | None, Maybe(SCREEN_COORD)] = None
    radius: Annotated[float | None, Maybe(FIX_RADIUS)] = None
    luminance: Annotated[float | None, Maybe(UNIT)] = None
    dim_luminance: Annotated[float | None, Maybe(UNIT)] = None
    dimmed: Annotated[bool | None, Maybe(Bool())] = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Status(Command):
    """Read the presenter's current state."""

    CMD: ClassVar[str] = "status"
    RESULT: ClassVar[type[Result]] = StatusResult


@dataclass(frozen=True, slots=True, kw_only=True)
class Shutdown(Command):
    """Ask the presenter to close its log and exit."""

    CMD: ClassVar[str] = "shutdown"
    RESULT: ClassVar[type[Result]] = ShutdownResult
