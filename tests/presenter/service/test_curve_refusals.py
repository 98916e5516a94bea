"""CURVE refusals are logged at WARNING, with the key's fingerprint, at most a line a second per key."""

from __future__ import annotations

import logging

import pytest

from presenter.service.curve import KeyCheck, RefusalLog, fingerprint

ALLOWED = b"A" * 40
INTRUDER = b"B" * 40


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_a_flood_of_refusals_gives_a_count_per_second_not_a_line_per_handshake(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = _Clock()
    check = KeyCheck(frozenset({ALLOWED}), RefusalLog(now=clock))
    caplog.set_level(logging.WARNING, logger="presenter.service.curve")
    assert check.callback("*", ALLOWED)
    for _ in range(500):
        assert not check.callback("*", INTRUDER)
        clock.t += 0.001  # 500 handshakes in half a second
    clock.t += 0.6
    assert not check.callback("*", INTRUDER)
    lines = [r.getMessage() for r in caplog.records]
    name = fingerprint(INTRUDER)
    assert lines == [
        f"CURVE refused controller key fingerprint {name} (a key not in allowed_keys): 1 handshake",
        f"CURVE refused controller key fingerprint {name} (a key not in allowed_keys): 500 handshakes in the "
        "last 1.1 s",
    ]
    assert all(r.levelno == logging.WARNING for r in caplog.records) and check.refusals.refused == 501
    assert len(name) == 16 and INTRUDER.decode() not in lines[0]


def test_a_refusal_names_the_peer_address_and_waits_for_the_service_loop_to_publish_it(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = _Clock()
    check = KeyCheck(frozenset({ALLOWED}), RefusalLog(now=clock))
    caplog.set_level(logging.WARNING, logger="presenter.service.curve")
    name = fingerprint(INTRUDER)
    for peer in ("10.0.0.7", "10.0.0.7", "10.0.0.8"):  # one host twice within the second, then another
        check.peer = peer
        assert not check.callback("*", INTRUDER)
    first = f"CURVE refused controller key fingerprint {name} from 10.0.0.7 (a key not in allowed_keys): 1 handshake"
    other = f"CURVE refused controller key fingerprint {name} from 10.0.0.8 (a key not in allowed_keys): 1 handshake"
    assert [r.getMessage() for r in caplog.records] == [first, other]
    assert check.refusals.take() == [first, other] and check.refusals.take() == []
    clock.t += 1.5  # the host's second handshake, unsaid until its second is over
    check.refusals.flush()
    assert check.refusals.take() == [
        f"CURVE refused controller key fingerprint {name} from 10.0.0.7 (a key not in allowed_keys): 1 handshake "
        "in the last 1.5 s"
    ]
