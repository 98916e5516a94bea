"""Peers that cost memory without a request are bounded: a connection stalled in the middle of a frame
is dropped by the heartbeat (its half frame freed), a subscriber that never reads holds at most the
per-subscriber high-water mark, and the memory of connections that went is given back."""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator

import pytest
import zmq

from benchmarks.peer_floods import silent_subscribers, stall
from presenter.service import transport as transport_module
from presenter.service.transport import ZmqTransport

ANY_PORT = "tcp://127.0.0.1:*"
WAIT_S = 60.0  # a bound on waiting for the heartbeat, never a timing asserted


@pytest.fixture
def transport() -> Iterator[ZmqTransport]:
    bound = ZmqTransport.bind(ANY_PORT, ANY_PORT)
    yield bound
    bound.close()


def _until_departed(transport: ZmqTransport, count: int) -> None:
    deadline = time.monotonic() + WAIT_S
    while transport.departed < count:
        assert time.monotonic() < deadline, f"{transport.departed} of {count} connections dropped in {WAIT_S:g} s"
        transport.wait(0.05)  # the refresh's idle wait, then its allowance (which takes the departures)
        transport.allow(1 << 20)


def _read_until_closed(conn: socket.socket) -> None:
    """Read what the presenter sends (its greeting, heartbeats) until it closes; a timeout fails."""
    conn.settimeout(WAIT_S)
    try:
        while conn.recv(4096):
            pass
    except ConnectionResetError:  # closed with data unread: closed all the same
        return


def test_connections_stalled_in_a_frame_are_dropped_by_the_heartbeat(transport: ZmqTransport) -> None:
    with stall(transport.commands_endpoint, 5) as stalled:
        _until_departed(transport, 5)
        for conn in stalled:
            _read_until_closed(conn)
    assert transport.receive() is None  # none of the half frames became a request


def test_a_silent_subscriber_is_bounded_and_its_leaving_is_taken_up(transport: ZmqTransport) -> None:
    pub = transport._pub  # noqa: SLF001 - the option is the bound under test
    assert pub.getsockopt(zmq.SNDHWM) == transport_module.EVENT_QUEUE
    assert pub.getsockopt(zmq.HEARTBEAT_IVL) == transport_module.HEARTBEAT_IVL_MS
    with silent_subscribers(transport.events_endpoint, 3):
        for _ in range(3 * transport_module.EVENT_QUEUE):
            transport.publish(b"frame", b"x" * 200)  # never blocks: past the mark PUB drops for them
    _until_departed(transport, 3)
