"""A served presenter says what it refuses at the default log level: a malformed request, an oversize
one and a refused command are a WARNING line each on its stderr (naming the controller and its address)
and a `log` event for controllers; a flood of them is a line a second whose counts add up to it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import zmq

from protocol.wire import MAX_MESSAGE_BYTES, LogEvent
from tests.e2e.served import ServedPresenter
from tests.presenter.service.catalog_files import write_catalog, write_rig

pytestmark = pytest.mark.slow

WAIT_MS = 10_000  # a handshake bound on replies, never reached when things work
FLOOD = 300


def test_refusals_are_warning_lines_and_log_events_and_a_flood_is_counted(tmp_path: Path) -> None:
    presenter = ServedPresenter.start(write_rig(tmp_path), write_catalog(tmp_path / "catalog"), tmp_path / "logs")
    context = zmq.Context()
    dealer = context.socket(zmq.DEALER)
    dealer.setsockopt(zmq.LINGER, 0)
    try:
        with presenter.connect("watcher") as watcher:
            dealer.connect(presenter.commands)
            dealer.send(b'{"v":1,"id":1,"cmd":"hello","client":"rude"}')
            assert dealer.poll(WAIT_MS) and b'"ok":true' in dealer.recv()
            dealer.send(b'{"v":1,"id":2,"cmd":"play"}')  # nothing armed
            dealer.send(b'{"v":1,"id":3,"cmd":"load","stimulus":' + b"x" * MAX_MESSAGE_BYTES + b"}")
            for k in range(FLOOD):
                dealer.send(b'{"v":1,"id":%d,"cmd":' % (k + 10))  # cut short: not JSON
            for _ in range(FLOOD + 2):
                assert dealer.poll(WAIT_MS) and b'"ok":false' in dealer.recv()
            first = watcher.wait_event(LogEvent, timeout_s=10, match=lambda e: e.message.startswith("refused play"))
            assert first.level == "warning" and re.search(
                r"from controller 'rude' \(connection [0-9a-f]+\) at 127\.0\.0\.1 \(not_armed\): ", first.message
            )
            assert "(not_armed)" in first.message
            watcher.shutdown()
        status, _, err = presenter.finish()
    finally:
        dealer.close()
        context.term()
        presenter.kill()
    assert status == 0, err[-2000:]
    lines = [line for line in err.splitlines() if "refused " in line]
    assert all(line.startswith("WARNING presenter.service.server: refused ") for line in lines), lines
    assert len([line for line in lines if "refused play from controller 'rude' (connection " in line]) == 1
    assert len([line for line in lines if "(oversize)" in line]) == 1
    flood = [line for line in lines if "(bad_json)" in line]
    counts = [int(m[1]) if (m := re.search(r"\((\d+) such in the last [\d.]+ s\)$", line)) else 1 for line in flood]
    assert sum(counts) == FLOOD and len(flood) < 10, flood  # a line a second, not a line a request
