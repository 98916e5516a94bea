"""The core's refusal: a command that the state machine or the frame schedule cannot accept.

    PresenterError (presenter.errors)
    └── CoreError   carries `code`, a plain string the service copies into the error reply

Each code is one of the protocol's error codes (`protocol.wire.ErrorCode`; a test checks them):
`not_loaded` (no such resident stimulus), `not_armed` (play before arm), `busy` (the thing is in use:
arm while playing, unload the armed stimulus, load what is already loading), `bad_state` (the command
makes no sense now: stop while idle, load what is already resident), `bad_rate` (the stimulus frame
rate does not divide the refresh rate), `out_of_range` (a start/end frame, loop count or fixation value
outside its range), `not_owner` (play, stop or blank of another controller's trial without naming it;
see `presenter.core.owner`). Dropped frames and late triggers are never raised: they are reported in events.
"""

from __future__ import annotations

from typing import Final, Literal

from presenter.errors import PresenterError

__all__ = [
    "BAD_RATE",
    "BAD_STATE",
    "BUSY",
    "NOT_ARMED",
    "NOT_LOADED",
    "NOT_OWNER",
    "OUT_OF_RANGE",
    "CoreError",
    "CoreErrorCode",
]

CoreErrorCode = Literal["not_loaded", "not_armed", "busy", "bad_state", "bad_rate", "out_of_range", "not_owner"]

NOT_LOADED: Final = "not_loaded"
NOT_ARMED: Final = "not_armed"
BUSY: Final = "busy"
BAD_STATE: Final = "bad_state"
BAD_RATE: Final = "bad_rate"
OUT_OF_RANGE: Final = "out_of_range"
NOT_OWNER: Final = "not_owner"


class CoreError(PresenterError):
    """A command refused by the core; `code` says why in one word, the message says it in full;
    `field` and `allowed` (may be empty) name what to change and to what (the error reply's)."""

    def __init__(self, message: str, *, code: CoreErrorCode, field: str = "", allowed: str = "") -> None:
        super().__init__(message)
        self.code: CoreErrorCode = code
        self.field = field
        self.allowed = allowed
