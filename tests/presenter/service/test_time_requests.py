"""`time`, the clock-sync request, is answered as it is read: the bytes the full path would send,
in every state, and only a presenter that is shutting down sends it the full way (to refuse it)."""

from __future__ import annotations

import pytest

from presenter.service.server import Service
from protocol import wire as msg
from protocol.wire import encode_reply
from tests.presenter.service import test_owners as owners
from tests.presenter.service.fakes import FakeTransport


def make_service() -> tuple[Service, FakeTransport, list[bytes]]:
    """test_owners' service, with each reply's bytes kept as sent."""
    service, transport = owners.make_service()
    sent: list[bytes] = []
    keep = transport.reply

    def reply(envelope: tuple[bytes, ...], body: bytes) -> None:
        sent.append(body)
        keep(envelope, body)

    transport.reply = reply  # type: ignore[method-assign]
    return service, transport, sent


def test_time_is_answered_as_read_with_the_bytes_the_full_path_writes(monkeypatch: pytest.MonkeyPatch) -> None:
    service, transport, sent = make_service()

    def full_path(*args: object, **kwargs: object) -> None:
        raise AssertionError("a time request went through the command handlers")

    monkeypatch.setattr(service.commands, "handle", full_path)
    now = service.clock.now()
    transport.send(msg.Time(), request_id=41)
    service.refresh()
    assert sent == [encode_reply(msg.OkReply(id=41, result=msg.TimeResult(t=now)))]


def test_time_is_answered_at_once_while_a_trial_is_armed_and_while_it_plays() -> None:
    service, transport, _ = make_service()
    transport.send(msg.Arm(stimulus="tp", trial_id="a", loops=10), request_id=1)
    transport.send(msg.Time(), request_id=2)
    service.refresh()
    states = [service.core.state]
    assert transport.reply_to(2)["ok"]
    transport.send(msg.Play(), request_id=3)
    transport.send(msg.Time(), request_id=4)
    service.refresh()
    service.refresh()
    states.append(service.core.state)
    assert states == ["armed", "playing"]
    assert transport.reply_to(4)["result"]["t"] >= transport.reply_to(2)["result"]["t"]
    assert [body["id"] for _, body in transport.replies] == [1, 2, 3, 4]  # in the order they came


def test_a_time_request_with_a_text_id_takes_the_full_path_to_the_same_answer() -> None:
    service, transport, sent = make_service()
    now = service.clock.now()
    transport.send(msg.Time(), request_id="sync-1")
    service.refresh()
    assert sent == [encode_reply(msg.OkReply(id="sync-1", result=msg.TimeResult(t=now)))]


def test_a_presenter_shutting_down_refuses_time_as_it_refuses_the_rest() -> None:
    service, transport, _ = make_service()
    service.request_shutdown()
    transport.send(msg.Time(), request_id=9)
    service.refresh()
    reply = transport.reply_to(9)
    assert reply["ok"] is False and reply["error"]["code"] == "bad_state"
    assert "shutting down" in reply["error"]["message"]
