"""Refused requests are said: one WARNING line and one `log` event each, naming the controller, what
was refused and why; a flood gives a line a second with the count, and the count a flood leaves
unsaid is said once its second is over."""

from __future__ import annotations

import logging
import re

import pytest

from presenter.service.throttle import Throttle
from presenter.service.transport import Incoming
from protocol import wire as msg
from protocol.wire import MAX_MESSAGE_BYTES
from tests.presenter.service.test_owners import A, B, ask, make_service


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _service(clock: _Clock):  # type: ignore[no-untyped-def]
    service, transport = make_service()
    service.refusals._throttle = Throttle(now=clock)  # the throttle on a clock the test moves
    return service, transport


def _said(transport) -> list[str]:  # type: ignore[no-untyped-def]
    return [e.message for e in transport.of(msg.LogEvent) if e.message.startswith("refused ")]


def test_each_kind_of_refusal_is_one_warning_line_and_one_log_event(caplog: pytest.LogCaptureFixture) -> None:
    service, transport = _service(_Clock())
    caplog.set_level(logging.WARNING)
    assert ask(service, transport, A, msg.Hello(client="task-a"), 1)["ok"]
    assert not ask(service, transport, A, msg.Play(), 2)["ok"]  # nothing armed
    transport.send(b'{"v":1,"id":3,"cmd":', sender=B)  # not JSON
    transport.send(b'{"v":1,"id":4,"cmd":"play","x":' + b"1" * MAX_MESSAGE_BYTES + b"}", sender=B)
    transport.send_frames(Incoming(envelope=(b"odd",), body=b"", refused="a request with 9 frames before its body"))
    service.refresh()
    said = _said(transport)
    assert said == [r.getMessage() for r in caplog.records if r.getMessage().startswith("refused ")]
    assert all(r.levelno == logging.WARNING for r in caplog.records if r.getMessage().startswith("refused "))
    assert len(said) == 4, said
    assert said[0].startswith(f"refused play from controller 'task-a' (connection {A.hex()}) (not_armed): ")
    unnamed = f"a controller that gave no hello name (connection {B.hex()})"
    assert said[1].startswith(f"refused a request from {unnamed} (bad_json): ")
    assert said[2].startswith(f"refused a request from {unnamed} (oversize): ")
    assert said[3].startswith("refused a request from ") and "(bad_envelope): a request with 9 frames" in said[3]


def test_a_flood_is_a_line_a_second_with_the_count_and_the_rest_is_said_after_it(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = _Clock()
    service, transport = _service(clock)
    caplog.set_level(logging.WARNING)
    for k in range(300):  # 300 refused plays within half a second
        transport.send(msg.Play(), request_id=k, sender=A)
        if k % 100 == 99:
            service.refresh()
            clock.t += 0.2
    assert not ask(service, transport, B, msg.Arm(stimulus="nope", trial_id="b"), 1)["ok"]  # said at once
    clock.t += 0.5
    service.refresh()  # the flood's second is over: its count is said
    service.refresh()
    said = _said(transport)
    flood = [line for line in said if "refused play" in line]
    assert len(flood) == 2 and "(not_armed)" in flood[0] and not re.search(r"\(\d+ such", flood[0])
    assert re.search(r"\(299 such in the last 1\.1 s\)$", flood[1]), flood[1]
    assert [line for line in said if "refused arm" in line] == [said[1]]  # in between, at once
    assert len([r for r in caplog.records if r.getMessage().startswith("refused ")]) == 3
    assert service.refusals.total == 301
