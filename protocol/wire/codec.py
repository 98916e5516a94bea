"""Encode and decode the wire messages: bytes <-> `protocol.wire` messages, validated.

    encode_request(Request) -> bytes          decode_request(bytes) -> Request
    encode_reply(OkReply | ErrorReply) -> bytes   decode_reply(bytes, CommandClass) -> OkReply | ErrorReply
    encode_event(Event) -> (topic, body)      decode_event(topic, body) -> Event
    error_reply(ValidationError) -> ErrorReply   (what a service sends back for a refused request)

The clock-sync round trip has a lean path beside these, for `time` requests with an integer id:
`encode_time_request(id)` writes one, `time_request_id(bytes)` reads it (None: anything else, for
`decode_request`), `encode_time_reply` answers it and `time_reply(bytes, id)` reads the answer
(None: anything else, for `decode_reply`).
They accept exactly what the full codec accepts for such a request or reply and write the same
bytes, at a fraction of its cost: a `time` round trip's length bounds the clock offset it measures.

Decoding never lets anything but `ValidationError` (or its subclass `DecodeError`) escape, whatever
the bytes: not UTF-8, not JSON, NaN/Infinity, nesting too deep, a key twice in one object (refused:
JSON readers disagree which one wins), integers too long to parse, not an object, oversize, a wrong
or missing version, unknown command/topic/field, missing field, wrong type, out of range. A request's
error carries `request_id` when the id could be read, so the service can answer the right request.
Encoding enforces the same size limit. The JSON written is compact UTF-8 with the envelope keys first.
"""

from __future__ import annotations

import typing
from typing import Any, NoReturn

import msgspec

from protocol.errors import ErrorCode, ValidationError
from protocol.schema.compound_specs import Maybe
from protocol.schema.records import from_data, show, to_data
from protocol.wire.commands import Command, Time
from protocol.wire.events import Event
from protocol.wire.fields import ID, MAX_SAFE_INT, MAX_TIME_S
from protocol.wire.json_object import FAST_DECODER, read_object
from protocol.wire.messages import (
    COMMANDS,
    EVENTS,
    PROTOCOL_VERSION,
    ErrorInfo,
    ErrorReply,
    OkReply,
    Reply,
    Request,
    RequestId,
)
from protocol.wire.results import TimeResult

__all__ = [
    "MAX_MESSAGE_BYTES",
    "decode_event",
    "decode_reply",
    "decode_request",
    "encode_event",
    "encode_reply",
    "encode_request",
    "encode_time_reply",
    "encode_time_request",
    "error_reply",
    "time_reply",
    "time_request_id",
]

MAX_MESSAGE_BYTES = 64 * 1024  # a command, reply or event body; larger ones are refused both ways
MAX_TOPIC_BYTES = 64

_REQUEST_ENVELOPE = frozenset({"v", "id", "cmd"})
_EVENT_ENVELOPE = frozenset({"v"})


# ------------------------------------------------------------------------------------------- encoding


def encode_request(request: Request) -> bytes:
    """The request as one JSON frame: {"v": 1, "id": .., "cmd": .., <fields>}."""
    body = {"v": PROTOCOL_VERSION, "id": request.id, "cmd": request.command.CMD}
    body.update(to_data(request.command))
    return _dump(body, f"request '{request.command.CMD}'")


def encode_reply(reply: Reply) -> bytes:
    """The reply as one JSON frame: ok with `result`, or not ok with `error`."""
    body: dict[str, Any] = {"v": PROTOCOL_VERSION, "id": reply.id}
    if isinstance(reply, OkReply):
        body.update(ok=True, result=to_data(reply.result))
    else:
        body.update(ok=False, error=to_data(reply.error))
    return _dump(body, f"reply to request {show(reply.id)}")


def encode_event(event: Event) -> tuple[bytes, bytes]:
    """The event as its two frames: topic and JSON body {"v": 1, "seq": .., "t": .., <fields>}."""
    body = {"v": PROTOCOL_VERSION}
    body.update(to_data(event))
    return event.TOPIC.encode("ascii"), _dump(body, f"event '{event.TOPIC}'")


def error_reply(error: ValidationError) -> ErrorReply:
    """The error reply for a refused request (to the request's id when the decoder could read it)."""
    return ErrorReply(id=error.request_id, error=ErrorInfo.from_error(error))


# msgspec writes compact UTF-8 JSON many times faster than the json module (a command's round trip is
# mostly codec). It would write NaN as null, but no message holds one: every float field is checked
# finite when the message is made (protocol.wire.fields), and only messages are encoded.
_ENCODER = msgspec.json.Encoder()


def _dump(body: dict[str, Any], what: str) -> bytes:
    data = _ENCODER.encode(body)
    if len(data) > MAX_MESSAGE_BYTES:
        raise ValidationError(
            f"encoding {what}: {len(data)} bytes, more than the limit of {MAX_MESSAGE_BYTES}",
            code=ErrorCode.OVERSIZE,
            allowed=f"at most {MAX_MESSAGE_BYTES} bytes",
        )
    return data


# ------------------------------------------------------------------------------------------- decoding


def decode_request(data: bytes | memoryview) -> Request:
    """A validated request, or ValidationError (with `request_id` set when the id was readable)."""
    obj = read_object(data, "request", max_bytes=MAX_MESSAGE_BYTES)
    request_id = _readable_id(obj)
    try:
        _check_version(obj)
        if request_id is None:  # missing or invalid: say which
            _require(obj, "id")
            ID.coerce(obj["id"], "id")
        _require(obj, "cmd")
        name = obj["cmd"]
        if not isinstance(name, str):
            _fail(f"field 'cmd' = {show(name)}: expected a command name", ErrorCode.BAD_TYPE, "cmd", _COMMAND_NAMES)
        command_type = COMMANDS.get(name)
        if command_type is None:
            _fail(
                f"unknown command {show(name)}: expected one of {_COMMAND_NAMES}",
                ErrorCode.UNKNOWN_COMMAND,
                "cmd",
                _COMMAND_NAMES,
            )
        command = from_data(command_type, obj, envelope=_REQUEST_ENVELOPE)
        return Request(id=typing.cast(RequestId, request_id), command=command)
    except ValidationError as exc:
        exc.request_id = request_id
        raise


def decode_reply(data: bytes, command_type: type[Command]) -> Reply:
    """A validated reply to a `command_type` request (its result decoded as `command_type.RESULT`)."""
    obj = read_object(data, "reply", max_bytes=MAX_MESSAGE_BYTES)
    request_id = _readable_id(obj)
    try:
        _check_version(obj)
        _require(obj, "id")
        _require(obj, "ok")
        ok = obj["ok"]
        if not isinstance(ok, bool):
            _fail(f"field 'ok' = {show(ok)}: expected true or false", ErrorCode.BAD_TYPE, "ok", "true or false")
        payload = "result" if ok else "error"
        for key in obj:
            if key not in ("v", "id", "ok", payload):
                allowed = f"v, id, ok, {payload}"
                _fail(
                    f"unknown field {show(key)} in a reply with ok = {str(ok).lower()}: allowed fields are {allowed}",
                    ErrorCode.UNKNOWN_FIELD,
                    key,
                    allowed,
                )
        _require(obj, payload)
        body = obj[payload]
        if not isinstance(body, dict):
            _fail(f"field '{payload}' = {show(body)}: expected an object", ErrorCode.BAD_TYPE, payload, "an object")
        if ok:
            if request_id is None:  # missing or invalid: say which
                ID.coerce(obj["id"], "id")
            result = from_data(command_type.RESULT, body, path="result")
            return OkReply(id=typing.cast(RequestId, request_id), result=result)
        Maybe(ID).coerce(obj["id"], "id")
        return ErrorReply(id=typing.cast("RequestId | None", obj["id"]), error=from_data(ErrorInfo, body, path="error"))
    except ValidationError as exc:
        exc.request_id = request_id
        raise


def decode_event(topic: bytes, body: bytes) -> Event:
    """A validated event from its two frames."""
    if not isinstance(topic, (bytes, bytearray, memoryview)) or len(topic) > MAX_TOPIC_BYTES:
        _fail(
            f"event topic {show(topic)}: expected one of {_TOPIC_NAMES} as bytes",
            ErrorCode.UNKNOWN_TOPIC,
            "topic",
            _TOPIC_NAMES,
        )
    event_type = EVENTS.get(bytes(topic).decode("ascii", errors="replace"))
    if event_type is None:
        _fail(
            f"unknown event topic {show(bytes(topic))}: expected one of {_TOPIC_NAMES}",
            ErrorCode.UNKNOWN_TOPIC,
            "topic",
            _TOPIC_NAMES,
        )
    obj = read_object(body, f"event '{event_type.TOPIC}'", max_bytes=MAX_MESSAGE_BYTES)
    _check_version(obj)
    return from_data(event_type, obj, envelope=_EVENT_ENVELOPE)


# ------------------------------------------------------------------------- the clock-sync round trip

# What the full codec checks, for the one shape each function takes: an object with exactly these
# keys (as many colons as keys: none named twice, none inside a string), the version, an integer id
# in range and, in a reply, a time in range. Anything else returns None and goes the full way.
_TIME_REQUEST_KEYS = frozenset({"v", "id", "cmd"})
_TIME_REQUEST_NULL_KEYS = _TIME_REQUEST_KEYS | {"offset", "uncertainty"}  # as the encoder writes Time()
_TIME_REPLY_KEYS = frozenset({"v", "id", "ok", "result"})


def time_request_id(data: bytes | memoryview) -> int | None:
    """The id of `data` if it is a `time` request with an integer id, else None (decode it in full)."""
    if not isinstance(data, bytes) or b'"time"' not in data:  # a memoryview: an oversize body
        return None  # the full decoder's alone: a body that cannot be a time request is read once
    obj = _object_with_keys(data, _TIME_REQUEST_KEYS) or _object_with_keys(data, _TIME_REQUEST_NULL_KEYS)
    if obj is None or obj["cmd"] != "time" or data.count(b":") != len(obj):
        return None
    if obj.get("offset") is not None or obj.get("uncertainty") is not None:
        return None  # an estimate for the session log: the full path records it
    request_id = obj["id"]
    if type(request_id) is not int or not -MAX_SAFE_INT <= request_id <= MAX_SAFE_INT:
        return None
    return request_id


def _object_with_keys(data: object, keys: frozenset[str]) -> dict[str, Any] | None:
    """`data` read as a JSON object of exactly `keys` in this protocol's version, else None."""
    if type(data) is not bytes or len(data) > MAX_MESSAGE_BYTES:
        return None
    try:
        obj = FAST_DECODER.decode(data)
    except (msgspec.MsgspecError, RecursionError):
        return None
    if type(obj) is not dict or obj.keys() != keys:
        return None
    version = obj["v"]
    return obj if type(version) is int and version == PROTOCOL_VERSION else None


def encode_time_request(request_id: int) -> bytes:
    """`time` request `request_id`: the bytes `encode_request` writes for it."""
    if type(request_id) is not int or not -MAX_SAFE_INT <= request_id <= MAX_SAFE_INT:
        return encode_request(Request(id=request_id, command=Time()))  # which says what is wrong
    return _ENCODER.encode(
        {"v": PROTOCOL_VERSION, "id": request_id, "cmd": "time", "offset": None, "uncertainty": None}
    )


def encode_time_reply(request_id: int, t: float) -> bytes | None:
    """The reply to `time` request `request_id` at presenter time `t`: the bytes `encode_reply` writes
    for it. None when `t` is not a time the protocol allows (answer through `encode_reply`, which says so)."""
    if type(t) is not float or not 0.0 <= t <= MAX_TIME_S:  # NaN fails the comparison
        return None
    return _ENCODER.encode({"v": PROTOCOL_VERSION, "id": request_id, "ok": True, "result": {"t": t}})


def time_reply(data: bytes, request_id: int) -> TimeResult | None:
    """The result in `data` if it is the ok reply to `time` request `request_id`, else None (decode it
    in full: an error, another id or anything malformed)."""
    obj = _object_with_keys(data, _TIME_REPLY_KEYS)
    if obj is None or obj["ok"] is not True or data.count(b":") != 5:
        return None
    result, reply_id = obj["result"], obj["id"]
    if type(reply_id) is not int or reply_id != request_id or type(result) is not dict or result.keys() != {"t"}:
        return None
    t = result["t"]
    if type(t) is int:
        t = float(t)
    if type(t) is not float or not 0.0 <= t <= MAX_TIME_S:
        return None
    return TimeResult(t=t)


_COMMAND_NAMES = ", ".join(COMMANDS)
_TOPIC_NAMES = ", ".join(EVENTS)


def _fail(message: str, code: ErrorCode, field: str, allowed: str) -> NoReturn:
    raise ValidationError(message, code=code, field=field, allowed=allowed)


def _require(obj: dict[str, object], key: str) -> None:
    if key not in obj:
        _fail(f"missing field '{key}'", ErrorCode.MISSING_FIELD, key, _ENVELOPE_ALLOWED[key])


_ENVELOPE_ALLOWED = {
    "id": ID.describe(),
    "cmd": _COMMAND_NAMES,
    "ok": "true or false",
    "result": "an object",
    "error": "an object",
}


def _check_version(obj: dict[str, object]) -> None:
    allowed = str(PROTOCOL_VERSION)
    if "v" not in obj:
        _fail(f"missing protocol version field 'v': expected {allowed}", ErrorCode.BAD_VERSION, "v", allowed)
    version = obj["v"]
    if type(version) is not int or version != PROTOCOL_VERSION:
        _fail(
            f"protocol version 'v' = {show(version)}: this side speaks version {allowed}",
            ErrorCode.BAD_VERSION,
            "v",
            allowed,
        )


def _readable_id(obj: dict[str, object]) -> RequestId | None:
    try:
        return typing.cast(RequestId, ID.coerce(obj.get("id"), "id"))
    except ValidationError:
        return None
