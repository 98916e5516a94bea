"""The codec: exact wire form, round trips, and every refusal with its code, field and message."""

from __future__ import annotations

import json

import pytest

from protocol.errors import DecodeError, ErrorCode, ValidationError
from protocol.wire import (
    MAX_MESSAGE_BYTES,
    Arm,
    CatalogResult,
    ErrorInfo,
    ErrorReply,
    Fixation,
    FixationState,
    FrameMissed,
    Hello,
    ListCatalog,
    ListedStimulus,
    LogEvent,
    OkReply,
    Play,
    PlayResult,
    Request,
    Status,
    StatusResult,
    StimulusLoaded,
    Time,
    decode_event,
    decode_reply,
    decode_request,
    encode_event,
    encode_reply,
    encode_request,
    error_reply,
)

FIX = FixationState(visible=True, x=0.0, y=0.5, radius=0.02, luminance=1.0, dim_luminance=0.3, dimmed=True)


def req(**fields: object) -> bytes:
    return json.dumps({"v": 1, "id": 7, **fields}).encode()


def test_the_wire_form_of_a_request_reply_and_event() -> None:
    data = encode_request(Request(id="a1", command=Play(at=12.5)))
    assert data == b'{"v":1,"id":"a1","cmd":"play","trial_id":null,"at":12.5}'
    reply = encode_reply(
        OkReply(id="a1", result=PlayResult(trial_id=3, t_receipt=12.0, target_vsync=750, t_target=12.5))
    )
    assert reply == (
        b'{"v":1,"id":"a1","ok":true,"result":{"trial_id":3,"t_receipt":12.0,"target_vsync":750,'
        b'"t_target":12.5,"late":false,"warnings":[]}}'
    )
    refused = encode_reply(ErrorReply(id=None, error=ErrorInfo(code=ErrorCode.BAD_JSON, message="not JSON")))
    assert refused == (
        b'{"v":1,"id":null,"ok":false,"error":{"code":"bad_json","message":"not JSON","field":"","allowed":""}}'
    )
    missed = FrameMissed(seq=4, t=3.0, trial_id="x", vsync=180, t_flip=3.0, missed_refreshes=2, frames=(9,))
    assert encode_event(missed) == (
        b"frame.missed",
        b'{"v":1,"seq":4,"t":3.0,"trial_id":"x","vsync":180,"t_flip":3.0,"missed_refreshes":2,"frames":[9]}',
    )


def test_round_trips_keep_every_value_exactly() -> None:
    request = Request(
        id=-5,
        command=Arm(stimulus="grasp.v2_L-1", trial_id="trial 1", start_frame=3, end_frame=3, loops=1000, on_end="hold"),
    )
    assert decode_request(encode_request(request)) == request
    assert decode_request(req(cmd="fixation", x=1, radius=0.5)).command == Fixation(x=1.0, radius=0.5)
    status = StatusResult(
        state="playing",
        t=0.1 + 0.2,
        vsync=2**53 - 1,
        refresh_hz=59.94,
        trial_id=2**53 - 1,
        stimulus="grasp-01",
        frame=0,
        loaded=("a", "b"),
        loading=("c",),
        missed_refreshes=3,
        fixation=FIX,
    )
    assert decode_reply(encode_reply(OkReply(id="ü", result=status)), Status) == OkReply(id="ü", result=status)
    event = LogEvent(seq=0, t=5e-324, level="warning", message="ünïcode ✓\nsecond line\ttab")
    assert decode_event(*encode_event(event)) == event
    loaded = StimulusLoaded(seq=1, t=1.0, stimulus="s", ok=False, error_code=ErrorCode.LOAD_FAILED, error_message="m")
    decoded = decode_event(*encode_event(loaded))
    assert decoded == loaded and isinstance(decoded, StimulusLoaded) and decoded.error_code is ErrorCode.LOAD_FAILED


# raw request bytes -> (error class, code, field, message part, request_id)
REQUEST_REFUSALS: list[tuple[bytes, type[ValidationError], str, str, str, object]] = [
    (b"\xff\xfe{}", DecodeError, "bad_json", "", "request is not UTF-8: byte 0 is b'\\xff'", None),
    (b"", DecodeError, "bad_json", "", "request is not JSON: Expecting value at line 1 column 1", None),
    (b'{"v":1,', DecodeError, "bad_json", "", "request is not JSON: Expecting property name", None),
    (b"[1, 2]", DecodeError, "bad_json", "", "request is a JSON array: expected a JSON object", None),
    (b'"hello"', DecodeError, "bad_json", "", "request is a JSON string: expected a JSON object", None),
    (b"null", DecodeError, "bad_json", "", "request is a JSON null", None),
    (b'{"v":1,"id":1,"cmd":"play","at":NaN}', DecodeError, "bad_json", "", "NaN is not a JSON number", None),
    (
        b'{"v":1,"id":1,"cmd":"play","at":-Infinity}',
        DecodeError,
        "bad_json",
        "",
        "-Infinity is not a JSON number",
        None,
    ),
    (
        b'{"v":1,"id":1,"cmd":"play","at":1e999}',
        ValidationError,
        "out_of_range",
        "at",
        "field 'at' = inf: expected a finite number in [0, 1e+12], or null",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"play","at":1' + b"0" * 400 + b"}",
        ValidationError,
        "out_of_range",
        "at",
        "field 'at' = 1000000000",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"play","at":1' + b"0" * 5000 + b"}",
        DecodeError,
        "bad_json",
        "",
        "request holds a number literal too long to parse",
        None,
    ),
    (
        b'{"v":1,"id":1,"id":2,"cmd":"time"}',
        DecodeError,
        "bad_json",
        "id",
        "key 'id' appears twice in one JSON object",
        None,
    ),
    # The same key spelt with an escape is the same key.
    (b'{"v":1,"id":1,"\\u0069d":2,"cmd":"time"}', DecodeError, "bad_json", "id", "key 'id' appears twice", None),
    (b'{"v":1,"id":1,"cmd":"fixation","x":0.1,"x":0.2}', DecodeError, "bad_json", "x", "key 'x' appears twice", None),
    (b"[" * 20000 + b"]" * 20000, DecodeError, "bad_json", "", "request is nested too deeply to parse", None),
    (b'{"a":' * 10000 + b"1" + b"}" * 10000, DecodeError, "bad_json", "", "nested too deeply", None),
    (
        b" " * (MAX_MESSAGE_BYTES + 1),
        DecodeError,
        "oversize",
        "",
        f"request of {MAX_MESSAGE_BYTES + 1} bytes: more than the limit of 65536",
        None,
    ),
    (
        b'{"id":3,"cmd":"time"}',
        ValidationError,
        "bad_version",
        "v",
        "missing protocol version field 'v': expected 1",
        3,
    ),
    (
        b'{"v":2,"id":3,"cmd":"time"}',
        ValidationError,
        "bad_version",
        "v",
        "protocol version 'v' = 2: this side speaks version 1",
        3,
    ),
    (b'{"v":true,"id":3,"cmd":"time"}', ValidationError, "bad_version", "v", "protocol version 'v' = True", 3),
    (b'{"v":1.0,"id":3,"cmd":"time"}', ValidationError, "bad_version", "v", "protocol version 'v' = 1.0", 3),
    (b'{"v":1,"cmd":"time"}', ValidationError, "missing_field", "id", "missing field 'id'", None),
    (
        b'{"v":1,"id":1.5,"cmd":"time"}',
        ValidationError,
        "bad_type",
        "id",
        "field 'id' = 1.5: expected an integer in [-9007199254740991, 9007199254740991] or a string of 1 to 64",
        None,
    ),
    (b'{"v":1,"id":false,"cmd":"time"}', ValidationError, "bad_type", "id", "field 'id' = False", None),
    (b'{"v":1,"id":"","cmd":"time"}', ValidationError, "out_of_range", "id", "field 'id' = '' (0 characters)", None),
    (b'{"v":1,"id":[1],"cmd":"time"}', ValidationError, "bad_type", "id", "field 'id' = [1]", None),
    (b'{"v":1,"id":1}', ValidationError, "missing_field", "cmd", "missing field 'cmd'", 1),
    (b'{"v":1,"id":1,"cmd":5}', ValidationError, "bad_type", "cmd", "field 'cmd' = 5: expected a command name", 1),
    (
        b'{"v":1,"id":"r","cmd":"jump"}',
        ValidationError,
        "unknown_command",
        "cmd",
        "unknown command 'jump': expected one of hello, time, catalog, rescan, load, unload, arm, play, stop, blank, fixation, "
        "status, shutdown",
        "r",
    ),
    (
        b'{"v":1,"id":1,"cmd":"time","at":1}',
        ValidationError,
        "unknown_field",
        "at",
        "unknown field 'at' in 'time': allowed fields are offset, uncertainty",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"arm","stimulus":"a","trial_id":1,"loop":2}',
        ValidationError,
        "unknown_field",
        "loop",
        "unknown field 'loop' in 'arm': allowed fields are end_frame, loops, on_end, start_frame, stimulus, trial_id",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"arm","trial_id":1}',
        ValidationError,
        "missing_field",
        "stimulus",
        "missing field 'stimulus' in 'arm': expected an id of 1-128 letters",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"arm","stimulus":"a","trial_id":1,"loops":true}',
        ValidationError,
        "bad_type",
        "loops",
        "field 'loops' = True: expected an integer in [1, 1000000]",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"arm","stimulus":"a","trial_id":1,"start_frame":9,"end_frame":2}',
        ValidationError,
        "out_of_range",
        "end_frame",
        "field 'end_frame' = 2 is before start_frame = 9",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"fixation","radius":0.7}',
        ValidationError,
        "out_of_range",
        "radius",
        "field 'radius' = 0.7: expected a finite number in (0, 0.5], or null",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"hello","client":"\\ud800"}',
        ValidationError,
        "out_of_range",
        "client",
        "(lone surrogate)",
        1,
    ),
    (
        b'{"v":1,"id":1,"cmd":"load","stimulus":"a","layout":"row-interleaved"}',
        ValidationError,
        "missing_field",
        "left_rows",
        "load field 'left_rows' = None with layout = 'row-interleaved'",
        1,
    ),
]


@pytest.mark.parametrize(
    ("data", "error_type", "code", "field", "message", "request_id"),
    REQUEST_REFUSALS,
    ids=[repr(r[0][:40]) for r in REQUEST_REFUSALS],
)
def test_every_request_refusal_names_code_field_and_what_is_allowed(
    data: bytes, error_type: type[ValidationError], code: str, field: str, message: str, request_id: object
) -> None:
    with pytest.raises(ValidationError) as caught:
        decode_request(data)
    error = caught.value
    assert type(error) is error_type
    assert (error.code, error.field, error.request_id) == (code, field, request_id)
    assert message in str(error)
    assert error.allowed
    reply = error_reply(error)  # what a service sends back: always encodable, to the right request
    assert reply.id == request_id and reply.error.code == code
    assert decode_reply(encode_reply(reply), Time) == reply


def test_colons_inside_strings_do_not_hide_or_fake_a_duplicate_key() -> None:
    # The fast reader hands anything with more colons than keys to the strict one; both must agree.
    request = decode_request(b'{"v":1,"id":"a:b","cmd":"hello","client":"rig 3: left {\\"x\\":1}"}')
    assert request.id == "a:b" and request.command == Hello(client='rig 3: left {"x":1}')
    with pytest.raises(DecodeError, match="key 'client' appears twice"):
        decode_request(b'{"v":1,"id":1,"cmd":"hello","client":"a:b","client":"c"}')


def test_non_bytes_input_is_a_decode_error() -> None:
    with pytest.raises(DecodeError, match="request of type str: expected bytes"):
        decode_request('{"v":1}')  # type: ignore[arg-type]
    with pytest.raises(DecodeError, match="reply of type NoneType"):
        decode_reply(None, Time)  # type: ignore[arg-type]


REPLY_REFUSALS: list[tuple[bytes, str, str, str]] = [
    (b'{"v":1,"id":1,"result":{"t":1}}', "missing_field", "ok", "missing field 'ok'"),
    (b'{"v":1,"id":1,"ok":1,"result":{"t":1}}', "bad_type", "ok", "field 'ok' = 1: expected true or false"),
    (b'{"v":1,"id":1,"ok":true}', "missing_field", "result", "missing field 'result'"),
    (b'{"v":1,"id":1,"ok":true,"result":[]}', "bad_type", "result", "field 'result' = []: expected an object"),
    (
        b'{"v":1,"id":1,"ok":true,"result":{"t":1},"error":{}}',
        "unknown_field",
        "error",
        "unknown field 'error' in a reply with ok = true: allowed fields are v, id, ok, result",
    ),
    (b'{"v":1,"id":null,"ok":true,"result":{"t":1}}', "bad_type", "id", "field 'id' = None"),
    (b'{"v":1,"id":1,"ok":true,"result":{}}', "missing_field", "result.t", "missing field 'result.t' in TimeResult"),
    (b'{"v":1,"id":1,"ok":true,"result":{"t":1,"dt":2}}', "unknown_field", "result.dt", "unknown field 'result.dt'"),
    (
        b'{"v":1,"id":1,"ok":false,"error":{"code":"nope","message":"m"}}',
        "out_of_range",
        "error.code",
        "field 'error.code' = 'nope': expected one of 'bad_json'",
    ),
    (
        b'{"v":1,"id":1,"ok":false,"error":{"code":"busy"}}',
        "missing_field",
        "error.message",
        "missing field 'error.message'",
    ),
    (b'{"v":0,"id":1,"ok":true,"result":{"t":1}}', "bad_version", "v", "protocol version 'v' = 0"),
]


@pytest.mark.parametrize(
    ("data", "code", "field", "message"), REPLY_REFUSALS, ids=[r[0].decode()[:50] for r in REPLY_REFUSALS]
)
def test_every_reply_refusal(data: bytes, code: str, field: str, message: str) -> None:
    with pytest.raises(ValidationError) as caught:
        decode_reply(data, Time)
    assert (caught.value.code, caught.value.field) == (code, field)
    assert message in str(caught.value)
    assert caught.value.request_id == json.loads(data)["id"]


def test_nested_result_errors_carry_the_full_path() -> None:
    entry = {"stimulus": "a", "frames": 1, "fps": 50, "loaded": False}
    data = json.dumps({"v": 1, "id": 2, "ok": True, "result": {"stimuli": [entry, {**entry, "fps": -1}]}}).encode()
    with pytest.raises(ValidationError, match=r"field 'result.stimuli\[1\].fps' = -1") as caught:
        decode_reply(data, ListCatalog)
    assert caught.value.field == "result.stimuli[1].fps"
    fix = {"visible": True, "x": 0, "y": 0, "radius": 0.1, "luminance": 1, "dim_luminance": 0, "dimmed": False}
    status = {
        "state": "idle",
        "t": 0,
        "vsync": 0,
        "refresh_hz": 60,
        "trial_id": None,
        "stimulus": None,
        "frame": None,
        "loaded": [],
        "loading": [],
        "missed_refreshes": 0,
        "fixation": {**fix, "radius": 2},
    }
    with pytest.raises(ValidationError) as caught:
        decode_reply(json.dumps({"v": 1, "id": 2, "ok": True, "result": status}).encode(), Status)
    assert caught.value.field == "result.fixation.radius"


EVENT_REFUSALS: list[tuple[bytes, bytes, str, str, str]] = [
    (
        b"frames",
        b"{}",
        "unknown_topic",
        "topic",
        "unknown event topic b'frames': expected one of trial.onset, frame, frame.missed, trial.end, stimulus.loaded, "
        "catalog.rescanned, log",
    ),
    (b"x" * 100, b"{}", "unknown_topic", "topic", "event topic b'xxxx"),
    (b"\xff", b"{}", "unknown_topic", "topic", "unknown event topic b'\\xff'"),
    (b"log", b'{"seq":0,"t":1,"level":"info","message":"m"}', "bad_version", "v", "missing protocol version"),
    (b"log", b'{"v":1,"seq":0,"t":1,"level":"info"}', "missing_field", "message", "missing field 'message' in 'log'"),
    (b"log", b'{"v":1,"seq":-1,"t":1,"level":"info","message":"m"}', "out_of_range", "seq", "field 'seq' = -1"),
    (b"log", b'{"v":1,"t":1,"level":"info","message":"m"}', "missing_field", "seq", "missing field 'seq'"),
    (
        b"log",
        b'{"v":1,"seq":0,"t":1,"level":"info","message":"m","id":3}',
        "unknown_field",
        "id",
        "unknown field 'id' in 'log': allowed fields are level, message, seq, t",
    ),
    (b"log", b"{}" + b" " * MAX_MESSAGE_BYTES, "oversize", "", "event 'log' of 65538 bytes"),
]


@pytest.mark.parametrize(
    ("topic", "body", "code", "field", "message"), EVENT_REFUSALS, ids=[r[4][:40] for r in EVENT_REFUSALS]
)
def test_every_event_refusal(topic: bytes, body: bytes, code: str, field: str, message: str) -> None:
    with pytest.raises(ValidationError) as caught:
        decode_event(topic, body)
    assert (caught.value.code, caught.value.field) == (code, field)
    assert message in str(caught.value)


def test_encoding_refuses_messages_over_the_size_limit() -> None:
    entries = tuple(ListedStimulus(stimulus=f"{i:0>100}", frames=1, fps=50.0, loaded=False) for i in range(1000))
    with pytest.raises(ValidationError, match=r"encoding reply to request 1: \d+ bytes, more than the limit of 65536"):
        encode_reply(OkReply(id=1, result=CatalogResult(stimuli=entries)))
    fits = OkReply(id=1, result=CatalogResult(stimuli=entries[:250]))
    assert len(encode_reply(fits)) <= MAX_MESSAGE_BYTES
    big_log = LogEvent(seq=0, t=0.0, level="info", message="\u2603" * 4096)  # 3 bytes each in UTF-8
    assert len(encode_event(big_log)[1]) < MAX_MESSAGE_BYTES


def test_every_message_class_is_prepared_at_import() -> None:
    # A session's first `play` must not pay for type introspection inside the frame loop.
    from protocol.schema import records as schema
    from protocol.wire import COMMANDS, EVENTS

    classes = [*COMMANDS.values(), *(c.RESULT for c in COMMANDS.values()), *EVENTS.values(), ErrorInfo]
    assert all(c in schema._FIELDS for c in classes)
    assert FixationState in schema._FIELDS and ListedStimulus in schema._FIELDS  # nested ones too
