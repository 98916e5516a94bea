"""The wire messages between an experiment controller and the presenter, as typed frozen dataclasses.

    Request(id, command)        controller -> presenter, one JSON frame   {"v": 1, "id": .., "cmd": .., ...}
    OkReply(id, result)         presenter -> controller                   {"v": 1, "id": .., "ok": true, "result": {..}}
    ErrorReply(id, error)       presenter -> controller                   {"v": 1, "id": .., "ok": false, "error": {..}}
    Event subclasses            presenter -> subscribers, two frames      topic, {"v": 1, "seq": .., "t": .., ...}

Commands (`COMMANDS`, name -> class) live in `protocol.wire.commands`, their results in
`protocol.wire.results`, events (`EVENTS`, topic -> class) in `protocol.wire.events`, the shared field
specs in `protocol.wire.fields`; this module holds the envelopes and the name tables, and `protocol.wire`
gathers them all. Every message validates its fields when constructed, so a message built in Python
obeys the same ranges as one decoded by `protocol.wire.codec`. Times are float seconds on the
presenter's monotonic clock. PROTOCOL.md is the reference for other languages.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from protocol.errors import ErrorCode, ValidationError
from protocol.schema.compound_specs import Maybe
from protocol.schema.records import prepare, show
from protocol.schema.specs import EnumOf, Text
from protocol.wire.commands import (
    Arm,
    Blank,
    Command,
    Fixation,
    Hello,
    ListCatalog,
    Load,
    Play,
    Rescan,
    Shutdown,
    Status,
    Stop,
    Time,
    Unload,
)
from protocol.wire.events import (
    CatalogRescanned,
    Event,
    FrameMissed,
    FrameShown,
    LogEvent,
    StimulusLoaded,
    TrialEnd,
    TrialOnset,
)
from protocol.wire.fields import ID, MESSAGE_TEXT, Message
from protocol.wire.results import Result

__all__ = [
    "COMMANDS",
    "EVENTS",
    "PROTOCOL_VERSION",
    "TOPICS",
    "ErrorInfo",
    "ErrorReply",
    "OkReply",
    "Reply",
    "Request",
    "RequestId",
]

PROTOCOL_VERSION = 1

RequestId = int | str

COMMANDS: dict[str, type[Command]] = {
    command.CMD: command
    for command in (Hello, Time, ListCatalog, Rescan, Load, Unload, Arm, Play, Stop, Blank, Fixation, Status, Shutdown)
}
EVENTS: dict[str, type[Event]] = {
    event.TOPIC: event
    for event in (TrialOnset, FrameShown, FrameMissed, TrialEnd, StimulusLoaded, CatalogRescanned, LogEvent)
}
TOPICS: tuple[str, ...] = tuple(EVENTS)

_FIELD_PATH = Text(0, 256)
_ALLOWED = Text(0, 2048, lines=True)


@dataclass(frozen=True, slots=True, kw_only=True)
class Request:
    """A command with the controller's request id (echoed in the reply)."""

    id: RequestId
    command: Command

    def __post_init__(self) -> None:
        ID.coerce(self.id, "id")
        if not isinstance(self.command, Command):
            raise ValidationError(
                f"Request.command = {show(self.command)}: expected a Command",
                code=ErrorCode.BAD_TYPE,
                field="cmd",
                allowed="a Command",
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class ErrorInfo(Message):
    """The `error` of an error reply: what went wrong, which field, what is allowed."""

    code: Annotated[ErrorCode, EnumOf(ErrorCode)]
    message: Annotated[str, MESSAGE_TEXT]
    field: Annotated[str, _FIELD_PATH] = ""
    allowed: Annotated[str, _ALLOWED] = ""

    @classmethod
    def from_error(cls, error: ValidationError) -> ErrorInfo:
        """The error of a refused message, cut and escaped to fit the reply's limits."""
        try:
            code = ErrorCode(error.code)
        except ValueError:
            code = ErrorCode.INTERNAL
        return cls(
            code=code,
            message=_fit(str(error) or error.code, MESSAGE_TEXT),
            field=_fit(error.field, _FIELD_PATH),
            allowed=_fit(error.allowed, _ALLOWED),
        )


def _fit(text: str, spec: Text) -> str:
    """`text` if the spec takes it, else its escaped repr (no control characters) cut to the limit."""
    try:
        spec.coerce(text, "")
    except ValidationError:
        text = repr(text)[1:-1]
    return text if len(text) <= spec.max_len else text[: spec.max_len - 3] + "..."


@dataclass(frozen=True, slots=True, kw_only=True)
class OkReply:
    """The command was accepted; `result` is the command's result class (see `Command.RESULT`)."""

    id: RequestId
    result: Result

    def __post_init__(self) -> None:
        ID.coerce(self.id, "id")


@dataclass(frozen=True, slots=True, kw_only=True)
class ErrorReply:
    """The command was refused. `id` is None when the request's id could not be read."""

    id: RequestId | None
    error: ErrorInfo

    def __post_init__(self) -> None:
        Maybe(ID).coerce(self.id, "id")


Reply = OkReply | ErrorReply


prepare(*COMMANDS.values(), *(command.RESULT for command in COMMANDS.values()), *EVENTS.values(), ErrorInfo)
