"""Reading one JSON object from bytes, the way the codec must: strict, bounded, and fast when it can.

`read_object` refuses, with a `DecodeError` saying exactly what is wrong: data that is not bytes, more
than the size limit, not UTF-8, not JSON, NaN/Infinity, nesting too deep, a key twice in one object
(JSON readers disagree which one wins), integer literals too long to parse, anything but an object.
msgspec's reader (`FAST_DECODER`) takes what is certainly well formed; the json module reads the rest
again, to name the fault.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any, NoReturn

import msgspec

from protocol.errors import DecodeError, ErrorCode
from protocol.schema.records import show

__all__ = ["FAST_DECODER", "read_object"]

FAST_DECODER = msgspec.json.Decoder()


def read_object(data: object, what: str, *, max_bytes: int) -> dict[str, object]:
    """One JSON object from at most `max_bytes` bytes, or DecodeError; `what` names the data in messages."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise DecodeError(
            f"{what} of type {type(data).__name__}: expected bytes",
            code=ErrorCode.BAD_JSON,
            allowed="bytes holding a UTF-8 JSON object",
        )
    size = data.nbytes if isinstance(data, memoryview) else len(data)
    if size > max_bytes:  # before any copy: a refused megabyte costs nothing
        raise DecodeError(
            f"{what} of {size} bytes: more than the limit of {max_bytes}",
            code=ErrorCode.OVERSIZE,
            allowed=f"at most {max_bytes} bytes",
        )
    raw = bytes(data)
    # The fast reader takes what is certainly well formed; anything it refuses, anything not an object,
    # and any object that might name a key twice (fewer keys than colons: a duplicate, or a colon
    # inside a string) is read again by the strict reader, which says exactly what is wrong.
    try:
        obj = FAST_DECODER.decode(raw)
    except (msgspec.MsgspecError, RecursionError):
        return _parse_strictly(raw, what)
    if type(obj) is not dict or raw.count(b":") != _count_keys(obj):
        return _parse_strictly(raw, what)
    return obj


def _count_keys(value: dict[str, object] | list[object]) -> int:
    """How many object keys `value` holds, nested ones included."""
    count = 0
    if type(value) is dict:
        count = len(value)
        items: Iterable[object] = value.values()
    else:
        items = value
    for item in items:
        if type(item) is dict or type(item) is list:
            count += _count_keys(item)
    return count


def _parse_strictly(raw: bytes, what: str) -> dict[str, object]:
    """One JSON object from bytes with the json module, refusing duplicate keys, or DecodeError."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DecodeError(
            f"{what} is not UTF-8: byte {exc.start} is {raw[exc.start : exc.start + 1]!r}",
            code=ErrorCode.BAD_JSON,
            allowed="a UTF-8 JSON object",
        ) from None
    try:
        obj = json.loads(text, object_pairs_hook=_object_without_duplicates, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise DecodeError(
            f"{what} is not JSON: {exc.msg} at line {exc.lineno} column {exc.colno}",
            code=ErrorCode.BAD_JSON,
            allowed="a UTF-8 JSON object",
        ) from None
    except RecursionError:
        raise DecodeError(
            f"{what} is nested too deeply to parse",
            code=ErrorCode.BAD_JSON,
            allowed="a JSON object nested at most a few levels",
        ) from None
    except ValueError:  # an integer literal longer than Python's int_max_str_digits (4300)
        raise DecodeError(
            f"{what} holds a number literal too long to parse",
            code=ErrorCode.BAD_JSON,
            allowed="a UTF-8 JSON object with numbers of ordinary length",
        ) from None
    if not isinstance(obj, dict):
        raise DecodeError(
            f"{what} is a JSON {_json_kind(obj)}: expected a JSON object",
            code=ErrorCode.BAD_JSON,
            allowed="a JSON object",
        )
    return obj


def _object_without_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    obj = dict(pairs)
    if len(obj) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise DecodeError(
                    f"key {show(key)} appears twice in one JSON object",
                    code=ErrorCode.BAD_JSON,
                    field=key,
                    allowed="each key at most once per object",
                )
            seen.add(key)
    return obj


def _refuse_constant(name: str) -> NoReturn:
    raise DecodeError(
        f"{name} is not a JSON number", code=ErrorCode.BAD_JSON, allowed="finite numbers (no NaN, Infinity, -Infinity)"
    )


def _json_kind(value: object) -> str:
    if isinstance(value, list):
        return "array"
    if isinstance(value, str):
        return "string"
    if isinstance(value, bool):
        return "boolean"
    if value is None:
        return "null"
    return "number"
