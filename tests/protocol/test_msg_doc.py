"""PROTOCOL.md against the code: every command, result, event, field and error code is documented
in its own section, and the example exchange decodes (the presenter's lines byte for byte)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from protocol.errors import ErrorCode, ValidationError
from protocol.schema import Nested, TupleOf, fields_of
from protocol.stimulus import LAYOUTS
from protocol.wire import (
    COMMANDS,
    EVENTS,
    MAX_MESSAGE_BYTES,
    PROTOCOL_VERSION,
    Command,
    Message,
    decode_event,
    decode_reply,
    decode_request,
    encode_event,
    encode_reply,
    error_reply,
)

DOC = (Path(__file__).resolve().parents[2] / "protocol" / "PROTOCOL.md").read_text(encoding="utf-8")


def section(name: str) -> str:
    """The text under the `### `name`` heading, up to the next heading."""
    match = re.search(rf"^### `{re.escape(name)}`\n(.*?)(?=^##)", DOC + "\n##", flags=re.S | re.M)
    if match is None:
        raise AssertionError(f"PROTOCOL.md has no section '### `{name}`'")
    return match.group(1)


def field_names(cls: type[Message]) -> set[str]:
    """The fields of a message and of the messages nested in it."""
    names = set()
    for info in fields_of(cls):
        names.add(info.name)
        spec = info.spec.inner if isinstance(info.spec, TupleOf) else info.spec
        if isinstance(spec, Nested) and cls.__name__ != "StatusResult":  # status documents fixation by reference
            names |= field_names(spec.message_type)
    return names


def undocumented(text: str, names: set[str]) -> list[str]:
    return sorted(name for name in names if f"`{name}`" not in text)


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_its_fields_and_its_result_are_documented(name: str) -> None:
    text = section(name)
    command = COMMANDS[name]
    assert undocumented(text, field_names(command)) == [], f"command {name}: fields missing from PROTOCOL.md"
    assert undocumented(text, field_names(command.RESULT)) == [], f"command {name}: result fields missing"
    assert "Result" in text


@pytest.mark.parametrize("topic", list(EVENTS))
def test_every_event_and_its_fields_are_documented(topic: str) -> None:
    names = field_names(EVENTS[topic]) - {"seq", "t"}  # common to all events, documented once
    assert undocumented(section(topic), names) == [], f"event {topic}: fields missing from PROTOCOL.md"


def test_the_common_parts_are_documented() -> None:
    assert undocumented(DOC, {code.value for code in ErrorCode}) == []
    assert undocumented(DOC, set(LAYOUTS)) == []
    assert (
        undocumented(
            DOC, {"seq", "t", "v", "id", "cmd", "ok", "result", "error", "code", "message", "field", "allowed"}
        )
        == []
    )
    assert f"**{MAX_MESSAGE_BYTES} bytes**" in DOC
    assert f"version {PROTOCOL_VERSION}" in DOC.splitlines()[0]


def test_the_doc_checker_notices_a_missing_field() -> None:
    assert undocumented("`a` and `b`", {"a", "b", "c"}) == ["c"]
    with pytest.raises(AssertionError, match="no section"):
        section("teleport")


def test_the_example_exchange_decodes_and_shows_the_presenters_exact_bytes() -> None:
    block = re.search(r"```jsonl\n(.*?)```", DOC, flags=re.S)
    assert block is not None
    sent: dict[object, type[Command]] = {}
    refused: dict[object, bytes] = {}
    seen_commands, seen_topics = set(), set()
    for line in block.group(1).splitlines():
        kind, _, rest = line.partition(": ")
        if kind == "C":
            try:
                request = decode_request(rest.encode())
            except ValidationError as exc:  # a refusal the codec makes: the reply must be exactly its error
                refused[exc.request_id] = encode_reply(error_reply(exc))
                continue
            sent[request.id] = type(request.command)
            seen_commands.add(request.command.CMD)
        elif kind == "P":
            request_id = re.search(r'"id":([^,]+)', rest)
            assert request_id is not None
            answered = int(request_id.group(1))
            if answered in refused:
                assert rest.encode() == refused.pop(answered)
                continue
            reply = decode_reply(rest.encode(), sent[answered])
            assert encode_reply(reply) == rest.encode(), f"not the presenter's encoding: {rest}"
        elif kind == "E":
            topic, _, body = rest.partition(" ")
            event = decode_event(topic.encode(), body.encode())
            assert encode_event(event) == (topic.encode(), body.encode()), f"not the presenter's encoding: {rest}"
            seen_topics.add(topic)
        else:
            raise AssertionError(f"example line neither C:, P: nor E: {line!r}")
    assert seen_topics == set(EVENTS)
    assert refused == {}
    assert len(seen_commands) >= 8
