"""The commands a controller sends: one class per command.

Every command class names its wire name (`CMD`) and its result class (`RESULT`, in
`protocol.wire.results`); field specs are in the annotations (see `protocol.schema`). PROTOCOL.md
documents each of them; keep the two in step.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal

from protocol.errors import ErrorCode, ValidationError
from protocol.schema.compound_specs import Maybe
from protocol.schema.records import show
from protocol.schema.specs import Bool, Choice, Int
from protocol.schema.stimulus_values import EYES, ROW_PARITIES, STIMULUS_ID, Eye, LayoutKind, RowParity
from protocol.wire.fields import (
    CLOCK_OFFSET,
    COUNT,
    FIX_RADIUS,
    FRAME_INDEX,
    ID,
    LAYOUT,
    MAX_LOOPS,
    NAME,
    SCREEN_COORD,
    TIME_S,
    UNIT,
    Message,
    TrialId,
)
from protocol.wire.results import (
    ArmResult,
    BlankResult,
    CatalogResult,
    FixationState,
    HelloResult,
    LoadResult,
    PlayResult,
    RescanResult,
    Result,
    ShutdownResult,
    StatusResult,
    StopResult,
    TimeResult,
    UnloadResult,
)

__all__ = [
    "Arm",
    "Blank",
    "Command",
    "Fixation",
    "Hello",
    "ListCatalog",
    "Load",
    "OnEnd",
    "Play",
    "Rescan",
    "Shutdown",
    "Status",
    "Stop",
    "Time",
    "Unload",
]

OnEnd = Literal["blank", "hold"]

ON_END = Choice(typing.get_args(OnEnd))
LEFT_ROWS = Choice(ROW_PARITIES)
FIRST_EYE = Choice(EYES)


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
class ListCatalog(Command):
    """The `catalog` command: list the presenter's stimuli, from the `start`-th (a big catalog takes
    several replies). Not the catalog itself: that is `protocol.stimulus.Catalog`."""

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
    layout: Annotated[LayoutKind | None, Maybe(LAYOUT)] = None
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
