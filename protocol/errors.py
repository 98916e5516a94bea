"""The protocol package's exception tree.

    ProtocolError
    ├── ValidationError          a message or file whose fields break the schema
    │   │                        (carries code, field, allowed and the request id when known)
    │   └── DecodeError          bytes that are not a message at all (not UTF-8, not JSON, oversize)
    ├── StimulusFormatError      a stimulus manifest or catalog that cannot be read or is invalid
    │   ├── ChecksumMismatchError   decoded frames differ from the manifest (protocol.stimulus.checksum)
    │   └── UnknownStimulusError    a catalog lookup of an id it does not list (protocol.stimulus.catalog)
    ├── TagError                 no valid test-pattern tag in an image, or a tag that cannot be drawn
    └── ClientError              the controller client (`protocol.client`) could not do what was asked
        ├── CommandError         the presenter answered a command with an error reply
        └── RequestTimeoutError  no reply (or no awaited event) within the timeout

Every error message names what was attempted, the bad value and what is allowed.
"""

from __future__ import annotations

import enum

__all__ = [
    "ClientError",
    "CommandError",
    "DecodeError",
    "ErrorCode",
    "ProtocolError",
    "RequestTimeoutError",
    "StimulusFormatError",
    "TagError",
    "ValidationError",
]


class ErrorCode(enum.StrEnum):
    """Machine-readable error codes: the schema's refusals and the presenter's service-level errors."""

    # The codec and the schema (the message or file itself is wrong).
    BAD_JSON = "bad_json"  # not UTF-8, not JSON, not an object, nested too deep, duplicate key
    OVERSIZE = "oversize"  # longer than MAX_MESSAGE_BYTES
    BAD_ENVELOPE = "bad_envelope"  # more, or longer, frames before the body than a REQ or DEALER sends
    BAD_VERSION = "bad_version"  # "v" missing or not PROTOCOL_VERSION
    UNKNOWN_COMMAND = "unknown_command"
    UNKNOWN_TOPIC = "unknown_topic"
    UNKNOWN_FIELD = "unknown_field"
    MISSING_FIELD = "missing_field"
    BAD_TYPE = "bad_type"  # wrong JSON type (true is not a number, 1.0 is not an integer)
    OUT_OF_RANGE = "out_of_range"  # right type, value outside what is allowed
    # The service (the message is well formed but cannot be done now).
    UNKNOWN_STIMULUS = "unknown_stimulus"  # not in the catalog
    NOT_LOADED = "not_loaded"  # arm/unload of a stimulus that is not (yet) loaded
    NOT_ARMED = "not_armed"  # play without an armed trial, or with another trial id
    BUSY = "busy"  # in use: arm while a trial plays, unload of the armed or playing stimulus
    NOT_OWNER = "not_owner"  # play/stop/blank of another controller's trial without naming it
    NOT_ALLOWED = "not_allowed"  # the connection's CURVE key was removed from allowed_keys since it connected
    BAD_RATE = "bad_rate"  # the stimulus frame rate does not divide the refresh rate (arm)
    LOAD_FAILED = "load_failed"  # decoding or checksum verification failed
    BAD_STATE = "bad_state"  # the command is not allowed in the current state
    INTERNAL = "internal"  # a presenter bug; the message says what


class ProtocolError(Exception):
    """Base of every error raised by the protocol package."""


class ValidationError(ProtocolError):
    """A message that breaks the schema.

    `code` is one of `ErrorCode`'s values, `field` the dotted path of the offending
    field ("" for the message as a whole) and `allowed` a human-readable description of what is allowed.
    `request_id` is the id of the request the bad message belongs to, where the decoder could read one
    (so that a service can answer the right request), else None.
    """

    def __init__(
        self,
        message: str,
        *,
        code: str,
        field: str = "",
        allowed: str = "",
        request_id: int | str | None = None,
    ) -> None:
        super().__init__(message)
        self.code = code
        self.field = field
        self.allowed = allowed
        self.request_id = request_id


class DecodeError(ValidationError):
    """Bytes that cannot be decoded into a JSON object (not UTF-8, not JSON, oversize)."""


class StimulusFormatError(ProtocolError):
    """A stimulus manifest or catalog file that is missing, unreadable or invalid."""


class TagError(ProtocolError):
    """No valid test-pattern tag in an image, or a tag asked for with a bad eye, index or frame size.

    Raised by `protocol.testpattern`: nothing tag-like found, a wrong check value or structure, copies
    that disagree; never a wrong tag returned in its place.
    """


class ClientError(ProtocolError):
    """The controller client could not do what was asked (not connected, bad reply, ...)."""


class CommandError(ClientError):
    """The presenter refused a command: carries the error reply's code, message, field and allowed."""

    def __init__(
        self,
        message: str,
        *,
        cmd: str,
        request_id: int | str | None,
        code: str,
        reason: str,
        field: str = "",
        allowed: str = "",
    ) -> None:
        super().__init__(message)
        self.cmd = cmd
        self.request_id = request_id
        self.code = code
        self.reason = reason  # the presenter's own message, without the client's framing
        self.field = field
        self.allowed = allowed


class RequestTimeoutError(ClientError):
    """No reply to a request (or no awaited event) arrived within the timeout."""
