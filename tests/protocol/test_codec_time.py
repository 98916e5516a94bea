"""The clock-sync round trip's lean path: the same bytes as the full codec, the same requests and
replies accepted, and everything else handed back (None) for the full codec to decode or refuse."""

from __future__ import annotations

import json
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.errors import ErrorCode, ValidationError
from protocol.wire import (
    MAX_MESSAGE_BYTES,
    MAX_SAFE_INT,
    MAX_TIME_S,
    ErrorInfo,
    ErrorReply,
    OkReply,
    Request,
    Status,
    Time,
    TimeResult,
    decode_reply,
    decode_request,
    encode_reply,
    encode_request,
    encode_time_reply,
    encode_time_request,
    time_reply,
    time_request_id,
)

ids = st.integers(-MAX_SAFE_INT, MAX_SAFE_INT) | st.sampled_from([-MAX_SAFE_INT, 0, MAX_SAFE_INT])
times = st.floats(0.0, MAX_TIME_S, allow_nan=False) | st.sampled_from([0.0, MAX_TIME_S, 12345.678901234])
scalars = st.none() | st.booleans() | st.integers(-(2**60), 2**60) | st.floats(allow_nan=False) | st.text(max_size=6)
# Objects shaped like a `time` request or reply, with every value and key drawn from what might go wrong.
request_like = st.fixed_dictionaries(
    {"v": st.sampled_from([1, 2, 1.0, True, "1"]), "id": ids | scalars, "cmd": st.sampled_from(["time", "status", 1])},
    optional={"extra": scalars, "t": scalars},
)
reply_like = st.fixed_dictionaries(
    {
        "v": st.sampled_from([1, 2, 1.0, True]),
        "id": st.sampled_from([7, 8, "7", 7.0, None]),
        "ok": st.sampled_from([True, False, 1, None]),
        "result": st.fixed_dictionaries({}, optional={"t": times | scalars, "x": scalars}) | scalars,
    },
    optional={"error": scalars, "extra": scalars},
)


@given(ids)
def test_a_time_request_is_written_and_read_as_the_full_codec_does(request_id: int) -> None:
    full = encode_request(Request(id=request_id, command=Time()))
    assert encode_time_request(request_id) == full
    assert time_request_id(full) == request_id


@given(ids, times)
def test_a_time_reply_is_written_and_read_as_the_full_codec_does(request_id: int, t: float) -> None:
    full = encode_reply(OkReply(id=request_id, result=TimeResult(t=t)))
    assert encode_time_reply(request_id, t) == full
    assert time_reply(full, request_id) == TimeResult(t=t)


@given(request_like)
def test_a_request_the_lean_path_takes_is_a_time_request_the_full_codec_takes(obj: dict[str, Any]) -> None:
    data = json.dumps(obj, separators=(",", ":")).encode()
    request_id = time_request_id(data)
    try:
        decoded = decode_request(data)
    except ValidationError:
        assert request_id is None
        return
    if request_id is not None:
        assert decoded == Request(id=request_id, command=Time())
    else:  # what it hands back is anything but a time request with an integer id
        assert not (isinstance(decoded.command, Time) and type(decoded.id) is int)


@given(reply_like)
def test_a_reply_the_lean_path_takes_is_the_ok_reply_the_full_codec_takes(obj: dict[str, Any]) -> None:
    data = json.dumps(obj, separators=(",", ":")).encode()
    result = time_reply(data, 7)
    try:
        decoded = decode_reply(data, Time)
    except ValidationError:
        assert result is None
        return
    if result is not None:
        assert decoded == OkReply(id=7, result=result)
    else:
        assert not (isinstance(decoded, OkReply) and decoded.id == 7 and type(decoded.id) is int)


@pytest.mark.parametrize(
    "data",
    [
        b'{"v":1,"id":"a","cmd":"time"}',  # a text id: the full codec reads it
        b'{"v":1,"id":1.0,"cmd":"time"}',  # refused by the full codec (an integer is expected)
        b'{"v":1,"id":true,"cmd":"time"}',
        b'{"v":1,"id":9007199254740992,"cmd":"time"}',  # past the largest safe integer
        b'{"v":2,"id":1,"cmd":"time"}',
        b'{"v":1,"id":1,"cmd":"time","x":1}',
        b'{"v":1,"id":1,"id":2,"cmd":"time"}',  # a key twice: the full codec refuses it
        b'{"v":1,"id":1,"cmd":"status"}',
        b'{"v":1,"id":1,"cmd":"time"',
        b"\xff\xfe",
        b'{"v":1,"id":1,"cmd":"time"}' + b" " * MAX_MESSAGE_BYTES,  # oversize: the full codec says so
    ],
)
def test_anything_else_goes_to_the_full_decoder(data: bytes) -> None:
    assert time_request_id(data) is None
    assert time_request_id(memoryview(data)) is None  # how the transport hands on an oversize body


@pytest.mark.parametrize(
    "data",
    [
        encode_reply(OkReply(id=8, result=TimeResult(t=1.0))),  # another request's (stale) reply
        encode_reply(ErrorReply(id=7, error=ErrorInfo(code=ErrorCode.BAD_STATE, message="no"))),
        b'{"v":1,"id":7,"ok":true,"result":{"t":-1.0}}',
        b'{"v":1,"id":7,"ok":true,"result":{"t":1e13}}',
        b'{"v":1,"id":7,"ok":true,"result":{"t":"1"}}',
        b'{"v":1,"id":7,"ok":true,"result":{"t":1.0,"u":2}}',
        b'{"v":1,"id":7,"ok":true,"result":{"t":1.0,"t":2.0}}',
        b'{"v":1,"id":7,"ok":true,"result":{"t":1.0},"error":{}}',
        b'{"v":2,"id":7,"ok":true,"result":{"t":1.0}}',
        b'{"v":1,"id":"7","ok":true,"result":{"t":1.0}}',
        b"not json",
    ],
)
def test_any_other_reply_goes_to_the_full_decoder(data: bytes) -> None:
    assert time_reply(data, 7) is None


def test_an_integer_time_is_read_as_a_float_as_the_full_codec_does() -> None:
    data = b'{"v":1,"id":7,"ok":true,"result":{"t":5}}'
    assert time_reply(data, 7) == TimeResult(t=5.0) == decode_reply(data, Time).result  # type: ignore[union-attr]


@pytest.mark.parametrize("t", [-1.0, float("nan"), float("inf"), MAX_TIME_S * 2, 3])
def test_a_time_the_protocol_does_not_allow_is_left_to_the_full_encoder(t: float) -> None:
    assert encode_time_reply(1, t) is None


def test_an_impossible_request_id_is_refused_as_the_full_encoder_refuses_it() -> None:
    with pytest.raises(ValidationError, match="id"):
        encode_time_request(MAX_SAFE_INT + 1)


def test_other_commands_keep_the_full_codec() -> None:
    data = encode_request(Request(id=3, command=Status()))
    assert time_request_id(data) is None and decode_request(data).command == Status()
