"""The protocol package's exception tree.

    ProtocolError
    ├── DecodeError          bytes that are not a message at all (not UTF-8, not JSON, oversize)
    ├── ValidationError      a message or file whose fields break the schema (carries code and field)
    └── StimulusFormatError  a stimulus manifest or catalog that cannot be read or is invalid

Every error message names what was attempted, the bad value and what is allowed.
"""

from __future__ import annotations

__all__ = ["DecodeError", "ProtocolError", "StimulusFormatError", "ValidationError"]


class ProtocolError(Exception):
    """Base of every error raised by the protocol package."""


class ValidationError(ProtocolError):
    """A message that breaks the schema.

    `code` is one of `protocol.messages.ErrorCode`'s values, `field` the dotted path of the offending
    field ("" for the message as a whole) and `allowed` a human-readable description of what is allowed.
    """

    def __init__(self, message: str, *, code: str, field: str = "", allowed: str = "") -> None:
        super().__init__(message)
        self.code = code
        self.field = field
        self.allowed = allowed


class DecodeError(ValidationError):
    """Bytes that cannot be decoded into a JSON object (not UTF-8, not JSON, oversize)."""


class StimulusFormatError(ProtocolError):
    """A stimulus manifest or catalog file that is missing, unreadable or invalid."""
