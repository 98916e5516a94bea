"""One presenter per endpoint: an ipc path a live presenter serves is refused before binding (ZeroMQ
would take it over silently), a stopped one's socket file is replaced, a plain file is never deleted,
and tipc (which several processes may bind) is refused."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import pytest
import zmq

from presenter.service.errors import ServiceError
from presenter.service.transport import ZmqTransport

WAIT_MS = 5_000  # a handshake bound, never reached when things work


@pytest.fixture
def first(tmp_path: Path) -> Iterator[ZmqTransport]:
    bound = ZmqTransport.bind(f"ipc://{tmp_path}/commands", f"ipc://{tmp_path}/events")
    yield bound
    bound.close()


def answers(transport: ZmqTransport) -> bool:
    """A controller connecting to the endpoint reaches this transport."""
    with zmq.Context() as context, context.socket(zmq.DEALER) as dealer:
        dealer.setsockopt(zmq.LINGER, 0)
        dealer.connect(transport.commands_endpoint)
        dealer.send(b"ping")
        for _ in range(WAIT_MS // 10):
            if transport.wait(0.01) and (incoming := transport.receive()) is not None:
                return incoming.body == b"ping"
        return False


def test_an_ipc_path_a_live_presenter_serves_is_refused_and_the_first_keeps_it(
    tmp_path: Path, first: ZmqTransport
) -> None:
    with pytest.raises(ServiceError) as refused:
        ZmqTransport.bind(first.commands_endpoint, f"ipc://{tmp_path}/other-events")
    text = str(refused.value)
    assert text.startswith(f"cannot bind the commands (ROUTER) socket to 'ipc://{tmp_path}/commands': a running "
                           "process listens on")  # fmt: skip
    assert "stop it or choose another endpoint" in text and "\n" not in text
    with pytest.raises(ServiceError, match=r"the events \(PUB\) socket to 'ipc://.*/events': a running process"):
        ZmqTransport.bind(f"ipc://{tmp_path}/other-commands", first.events_endpoint)
    assert not (tmp_path / "other-events").exists() and not (tmp_path / "other-commands").exists()
    assert answers(first)


def test_a_stopped_presenters_socket_file_is_replaced(tmp_path: Path) -> None:
    stale = tmp_path / "commands"
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as dead:
        dead.bind(str(stale))  # the file stays when the socket closes, as a killed presenter's does
    assert stale.is_socket()
    transport = ZmqTransport.bind(f"ipc://{stale}", f"ipc://{tmp_path}/events")
    try:
        assert answers(transport)
    finally:
        transport.close()


def test_a_path_that_is_not_a_socket_is_refused_and_kept(tmp_path: Path) -> None:
    data = tmp_path / "results.csv"
    data.write_text("precious\n", encoding="utf-8")
    with pytest.raises(ServiceError, match=r"'.*results\.csv' exists and is not a socket \(binding would delete it\)"):
        ZmqTransport.bind(f"ipc://{data}", f"ipc://{tmp_path}/events")
    assert data.read_text(encoding="utf-8") == "precious\n"


def test_abstract_ipc_and_tcp_refuse_a_second_binder_and_tipc_is_refused(first: ZmqTransport) -> None:
    name = f"ipc://@mirrorstim-test-{id(first)}"
    abstract = ZmqTransport.bind(name, "tcp://127.0.0.1:*")
    try:
        with pytest.raises(ServiceError, match="Address already in use"):
            ZmqTransport.bind(name, "tcp://127.0.0.1:*")
    finally:
        abstract.close()
    with pytest.raises(ServiceError, match="tipc addresses can be bound by several presenters at once"):
        ZmqTransport.bind("tipc://{5560,0,0}", "tcp://127.0.0.1:*")
