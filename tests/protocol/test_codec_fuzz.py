"""Property-based fuzzing of the codec (hypothesis, derandomized by the conftest profile).

Whatever the input, decoding raises nothing but ValidationError; every valid message round-trips
exactly (decode(encode(m)) == m and the bytes are stable). Valid messages are drawn from the field
specs themselves, then mutated: a dropped field, an added field, a field of another JSON type.
"""

from __future__ import annotations

import json
from typing import Any

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from protocol.errors import ErrorCode, ValidationError
from protocol.schema import Bool, Choice, EnumOf, Float, Int, IntOrText, Maybe, Nested, Spec, Text, TupleOf, fields_of
from protocol.schema import to_data as to_wire
from protocol.wire import (
    COMMANDS,
    EVENTS,
    TOPICS,
    Arm,
    ArmResult,
    CatalogRescanned,
    Command,
    ErrorInfo,
    ErrorReply,
    Event,
    Load,
    Message,
    OkReply,
    Request,
    StimulusLoaded,
    decode_event,
    decode_reply,
    decode_request,
    encode_event,
    encode_reply,
    encode_request,
)
from protocol.wire import ListedStimulus as CatalogEntry

pytestmark = pytest.mark.slow  # 2000 to 6000 cases a test: seconds each

MANY = 2000

json_scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=12)
)
json_values = st.recursive(
    json_scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=8,
)
small_json_values = st.recursive(json_scalars, lambda inner: st.lists(inner, max_size=2), max_leaves=3)


def value_for(spec: Spec) -> st.SearchStrategy[Any]:
    """Values a spec accepts (including its edges), as the Python side holds them."""
    if isinstance(spec, Int):
        return st.integers(spec.lo, spec.hi) | st.sampled_from([spec.lo, spec.hi])
    if isinstance(spec, Float):
        return st.floats(spec.lo, spec.hi, exclude_min=spec.lo_open, allow_nan=False) | st.just(spec.hi)
    if isinstance(spec, Bool):
        return st.booleans()
    if isinstance(spec, Text):
        if spec.pattern:
            return st.from_regex(spec.pattern, fullmatch=True)
        controls = "\t\n" if spec.lines else ""
        alphabet = st.characters(exclude_categories=("Cc", "Cs")) | st.sampled_from(controls or "a")
        return st.text(alphabet, min_size=spec.min_len, max_size=min(spec.max_len, 40))
    if isinstance(spec, Choice):
        return st.sampled_from(spec.options)
    if isinstance(spec, EnumOf):
        return st.sampled_from(list(spec.enum_type))
    if isinstance(spec, IntOrText):
        return value_for(spec.integer) | value_for(spec.text)
    if isinstance(spec, Maybe):
        return st.none() | value_for(spec.inner)
    if isinstance(spec, TupleOf):
        return st.lists(value_for(spec.inner), max_size=min(spec.max_items, 4)).map(tuple)
    if isinstance(spec, Nested):
        return message_of(spec.message_type)
    raise TypeError(f"no strategy for {spec!r}")


_MESSAGE_STRATEGIES: dict[type[Message], st.SearchStrategy[Any]] = {}


def message_of(cls: type[Message]) -> st.SearchStrategy[Any]:
    """Valid instances of a message class, drawn from its field specs (strategies built once per class)."""
    if cls not in _MESSAGE_STRATEGIES:
        fields = st.fixed_dictionaries({info.name: value_for(info.spec) for info in fields_of(cls)})
        _MESSAGE_STRATEGIES[cls] = fields.map(lambda kw: cls(**_satisfy_cross_field_rules(cls, kw)))
    return _MESSAGE_STRATEGIES[cls]


def _satisfy_cross_field_rules(cls: type[Message], fields: dict[str, Any]) -> dict[str, Any]:
    if cls in (Arm, ArmResult) and fields["end_frame"] is not None and fields["end_frame"] < fields["start_frame"]:
        fields["start_frame"], fields["end_frame"] = fields["end_frame"], fields["start_frame"]
    if cls is ArmResult:
        fields["frames"] = fields["end_frame"] - fields["start_frame"] + 1
    if cls is Load:
        options = (("left_rows", "row-interleaved", "even"), ("first_eye", "frame-sequential", "left"))
        for name, layout, default in options:
            fields[name] = (fields[name] or default) if fields["layout"] == layout else None
    if cls is CatalogEntry:
        fields["error"] = None if fields["ok"] else fields["error"] or "missing media file"
        if fields["ok"]:
            fields.update(frames=fields["frames"] or 1, fps=fields["fps"] or 50.0)
    if cls is CatalogRescanned:
        fields["error"] = None if fields["ok"] else fields["error"] or "catalog.toml: unreadable"
    if cls is StimulusLoaded:
        if fields["ok"]:
            fields.update(error_code=None, error_message=None)
            fields.update({k: v for k, v in (("frames", 1), ("fps", 50.0), ("bytes", 0)) if fields[k] is None})
        else:
            fields["error_code"] = fields["error_code"] or ErrorCode.LOAD_FAILED
            fields["error_message"] = fields["error_message"] or "failed"
    return fields


commands = st.sampled_from(list(COMMANDS.values())).flatmap(message_of)
events = st.sampled_from(list(EVENTS.values())).flatmap(message_of)
request_ids = value_for(IntOrText(Int(-(2**53 - 1), 2**53 - 1), Text(1, 64)))
requests = st.builds(lambda i, c: Request(id=i, command=c), request_ids, commands)


@st.composite
def replies(draw: st.DrawFn) -> tuple[type[Command], OkReply | ErrorReply]:
    command_type = draw(st.sampled_from(list(COMMANDS.values())))
    if draw(st.booleans()):
        return command_type, OkReply(id=draw(request_ids), result=draw(message_of(command_type.RESULT)))
    return command_type, ErrorReply(id=draw(st.none() | request_ids), error=draw(message_of(ErrorInfo)))


def decode_all_ways(data: bytes) -> None:
    """Feed the bytes to every decoder; only ValidationError may come out."""
    for decode in (
        lambda: decode_request(data),
        lambda: decode_reply(data, COMMANDS["status"]),
        lambda: decode_reply(data, COMMANDS["time"]),
        lambda: decode_event(b"log", data),
        lambda: decode_event(data[:20], data),
    ):
        try:
            decode()
        except ValidationError as exc:
            assert isinstance(exc.code, str) and exc.code in set(ErrorCode)
            assert isinstance(exc.field, str) and isinstance(exc.allowed, str)


@settings(max_examples=3 * MANY)
@given(st.binary(max_size=200))
def test_random_bytes_only_ever_raise_validation_error(data: bytes) -> None:
    decode_all_ways(data)


@settings(max_examples=MANY)
@given(json_values)
def test_random_json_only_ever_raises_validation_error(value: object) -> None:
    decode_all_ways(json.dumps(value).encode())


@settings(max_examples=MANY)
@given(
    st.sampled_from([*COMMANDS, "nope"]),
    st.dictionaries(
        st.sampled_from(
            [
                "v",
                "id",
                "stimulus",
                "trial_id",
                "at",
                "x",
                "loops",
                "client",
                "seq",
                "t",
                "level",
                "message",
                "ok",
                "result",
                "error",
            ]
        )
        | st.text(max_size=6),
        small_json_values,
        max_size=4,
    ),
)
def test_envelope_shaped_objects_decode_or_raise_validation_error(name: str, fields: dict[str, Any]) -> None:
    data = json.dumps({"v": 1, "id": 1, "cmd": name, **fields}).encode()
    decode_all_ways(data)
    try:
        request = decode_request(data)
    except ValidationError:
        return
    assert decode_request(encode_request(request)) == request


@settings(max_examples=MANY)
@given(requests)
def test_valid_requests_round_trip_exactly(request: Request) -> None:
    data = encode_request(request)
    decoded = decode_request(data)
    assert decoded == request
    assert encode_request(decoded) == data


@settings(max_examples=MANY)
@given(replies())
def test_valid_replies_round_trip_exactly(case: tuple[type[Command], OkReply | ErrorReply]) -> None:
    command_type, reply = case
    data = encode_reply(reply)
    assert decode_reply(data, command_type) == reply
    assert encode_reply(decode_reply(data, command_type)) == data


@settings(max_examples=MANY)
@given(events)
def test_valid_events_round_trip_exactly(event: Event) -> None:
    topic, body = encode_event(event)
    assert topic.decode() in TOPICS
    assert decode_event(topic, body) == event
    assert encode_event(decode_event(topic, body)) == (topic, body)


@settings(max_examples=MANY)
@given(requests, st.data())
def test_mutated_requests_are_refused_at_the_mutated_field(request: Request, data: st.DataObject) -> None:
    wire = json.loads(encode_request(request))
    infos = fields_of(type(request.command))
    kind = data.draw(st.sampled_from(["drop", "add", "retype", "envelope"]))
    if kind == "drop":
        required = [info.name for info in infos if info.required] + ["v", "id", "cmd"]
        name = data.draw(st.sampled_from(required))
        del wire[name]
        code = ErrorCode.BAD_VERSION if name == "v" else ErrorCode.MISSING_FIELD
        _assert_refused(wire, code, name)
    elif kind == "add":
        name = data.draw(st.text(min_size=1, max_size=8).filter(lambda k: k not in wire))
        wire[name] = data.draw(json_values)
        _assert_refused(wire, ErrorCode.UNKNOWN_FIELD, name)
    elif kind == "retype":
        assume(infos)
        name = data.draw(st.sampled_from([info.name for info in infos]))
        wire[name] = data.draw(json_values)
        _assert_refused_or_round_trips(wire, name)
    else:
        name = data.draw(st.sampled_from(["v", "id", "cmd"]))
        wire[name] = data.draw(json_values)
        _assert_refused_or_round_trips(wire, name)


@settings(max_examples=MANY)
@given(events, st.data())
def test_mutated_events_are_refused_or_still_valid(event: Event, data: st.DataObject) -> None:
    topic, body = encode_event(event)
    wire = json.loads(body)
    name = data.draw(st.sampled_from(sorted(wire)))
    if data.draw(st.booleans()):
        del wire[name]
    else:
        wire[name] = data.draw(json_values)
    mutated = json.dumps(wire).encode()
    try:
        decoded = decode_event(topic, mutated)
    except ValidationError:
        return
    assert decode_event(*encode_event(decoded)) == decoded


def _assert_refused(wire: dict[str, Any], code: ErrorCode, field: str) -> None:
    try:
        decode_request(json.dumps(wire).encode())
    except ValidationError as exc:
        assert (exc.code, exc.field) == (code, field), str(exc)
        return
    raise AssertionError(f"accepted {wire}")


# A field whose new value is of the right type can break a rule that names another field.
RELATED = {"start_frame": {"end_frame"}, "layout": {"left_rows", "first_eye"}}


def _assert_refused_or_round_trips(wire: dict[str, Any], field: str) -> None:
    try:
        request = decode_request(json.dumps(wire).encode())
    except ValidationError as exc:
        if field == "cmd" and isinstance(wire["cmd"], str) and wire["cmd"] in COMMANDS:
            return  # another valid command: the old fields may not fit it
        assert exc.field.startswith(field) or exc.field in RELATED.get(field, set()), str(exc)
        return
    assert decode_request(encode_request(request)) == request
    if field not in ("v", "id", "cmd"):
        assert to_wire(request.command)[field] == wire[field]  # accepted means kept (an int may become a float)
