"""The ZeroMQ edge over tcp loopback: envelopes, never blocking, dead controllers, bind errors, and what
one request or a flood may cost (envelopes refused unread, the per-refresh allowance)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest
import zmq

from presenter.service import transport as transport_module
from presenter.service.errors import ServiceError
from presenter.service.transport import ZmqTransport
from protocol.errors import ValidationError
from protocol.wire import decode_request

ANY_PORT = "tcp://127.0.0.1:*"
WAIT_S = 5.0  # a handshake bound, never reached when things work


@pytest.fixture
def transport() -> Iterator[ZmqTransport]:
    bound = ZmqTransport.bind(ANY_PORT, ANY_PORT)
    yield bound
    bound.close()


class Controllers:
    """Controller-side sockets, all closed after the test."""

    def __init__(self) -> None:
        self.context: Controllers = zmq.Context()
        self.sockets: list[zmq.Socket[bytes]] = []

    def socket(self, kind: int, endpoint: str) -> zmq.Socket[bytes]:
        sock = self.context.socket(kind)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(endpoint)
        self.sockets.append(sock)
        return sock

    def close(self) -> None:
        for sock in self.sockets:
            sock.close(linger=0)
        self.context.term()


@pytest.fixture
def context() -> Iterator[Controllers]:
    controllers = Controllers()
    yield controllers
    controllers.close()


def _socket(context: Controllers, kind: int, endpoint: str) -> zmq.Socket[bytes]:
    return context.socket(kind, endpoint)


def _receive(transport: ZmqTransport):  # type: ignore[no-untyped-def]
    assert transport.wait(WAIT_S)
    incoming = transport.receive()
    assert incoming is not None
    return incoming


def test_binds_loopback_and_reports_the_ports_it_got(transport: ZmqTransport) -> None:
    for endpoint in (transport.commands_endpoint, transport.events_endpoint):
        assert endpoint.startswith("tcp://127.0.0.1:") and not endpoint.endswith(":*")
    assert transport.commands_endpoint != transport.events_endpoint


def test_dealer_and_req_controllers_each_get_their_own_reply(transport: ZmqTransport, context: Controllers) -> None:
    dealer = _socket(context, zmq.DEALER, transport.commands_endpoint)
    req = _socket(context, zmq.REQ, transport.commands_endpoint)
    dealer.send(b"from dealer")
    req.send(b"from req")
    seen = {}
    for _ in range(2):
        incoming = _receive(transport)
        seen[incoming.body] = incoming
        transport.reply(incoming.envelope, b"re: " + incoming.body)
    assert len(seen[b"from dealer"].envelope) == 1  # identity only
    assert seen[b"from req"].envelope[1:] == (b"",)  # identity and REQ's empty delimiter
    assert dealer.poll(int(WAIT_S * 1000)) and dealer.recv_multipart() == [b"re: from dealer"]
    assert req.poll(int(WAIT_S * 1000)) and req.recv() == b"re: from req"


def test_receive_never_blocks_and_wait_times_out(transport: ZmqTransport) -> None:
    assert transport.receive() is None
    assert transport.wait(0.0) is False
    assert transport.wait(0.0004) is False  # below zmq's millisecond: a non-blocking check


def test_wait_sees_every_command_and_sleeps_while_none_comes(
    transport: ZmqTransport, context: Controllers, monkeypatch: pytest.MonkeyPatch
) -> None:
    dealer = _socket(context, zmq.DEALER, transport.commands_endpoint)
    dealer.send(b"first")
    dealer.send(b"second")
    assert _receive(transport).body == b"first"
    # The second came while nothing waited: the socket's descriptor need not signal it again, so a
    # wait that slept on the descriptor would sleep until its timeout. It must see it without sleeping.
    with monkeypatch.context() as patched:
        patched.setattr(transport_module.select, "select", _no_sleep)
        assert transport.wait(0.0004) is True and transport.wait(WAIT_S) is True
    assert _receive(transport).body == b"second"
    cpu = time.thread_time()
    assert transport.wait(0.2) is False
    assert time.thread_time() - cpu < 0.05  # it slept: a descriptor left signalled would make it spin
    sender = threading.Timer(0.05, dealer.send, args=(b"third",))  # the dealer is not used here meanwhile
    sender.start()
    try:
        assert transport.wait(60.0) is True  # woken by the command, not by the timeout
    finally:
        sender.join()
    assert _receive(transport).body == b"third"


def _no_sleep(*args: object) -> None:
    raise AssertionError("the wait slept while a command was waiting")


def test_spin_times_out_empty_and_sees_a_command_that_is_waiting(transport: ZmqTransport, context: Controllers) -> None:
    assert transport.spin(0.0) is False
    assert transport.spin(0.002) is False
    dealer = _socket(context, zmq.DEALER, transport.commands_endpoint)
    dealer.send(b"now")
    assert transport.wait(WAIT_S)  # it has arrived (connecting takes a moment)
    assert transport.spin(0.0) is True and transport.spin(1.0) is True  # a waiting command ends it at once
    incoming = transport.receive()
    assert incoming is not None and incoming.body == b"now"


def test_a_reply_to_a_controller_that_has_gone_is_dropped_quietly(
    transport: ZmqTransport, context: Controllers
) -> None:
    dealer = _socket(context, zmq.DEALER, transport.commands_endpoint)
    dealer.send(b"hello")
    incoming = _receive(transport)
    dealer.close(linger=0)
    transport.reply(incoming.envelope, b"nobody listens")  # no error, no block
    transport.reply((b"no such identity",), b"nobody at all")
    assert transport.dropped == (0, 0)


def test_events_reach_a_subscriber_by_topic(transport: ZmqTransport, context: Controllers) -> None:
    sub = _socket(context, zmq.SUB, transport.events_endpoint)
    sub.setsockopt(zmq.SUBSCRIBE, b"trial.")
    for _ in range(int(WAIT_S * 1000)):  # handshake: publish until the subscription has arrived
        transport.publish(b"trial.onset", b"{}")
        if sub.poll(1):
            break
    assert sub.recv_multipart() == [b"trial.onset", b"{}"]
    transport.publish(b"frame", b"{}")
    transport.publish(b"trial.end", b'{"x":1}')
    frames = sub.recv_multipart()
    while frames[0] == b"trial.onset":  # the handshake's extra copies
        frames = sub.recv_multipart()
    assert frames == [b"trial.end", b'{"x":1}']


def test_an_endpoint_in_use_is_refused_with_the_endpoint_named(transport: ZmqTransport) -> None:
    with pytest.raises(ServiceError, match=r"cannot bind the commands \(ROUTER\) socket to 'tcp://127\.0\.0\.1:\d+'"):
        ZmqTransport.bind(transport.commands_endpoint, ANY_PORT)
    with pytest.raises(ServiceError, match="expected a free local endpoint"):
        ZmqTransport.bind("nonsense://x", ANY_PORT)


def test_an_envelope_no_controller_sends_is_refused_unread_and_never_echoed(
    transport: ZmqTransport, context: Controllers
) -> None:
    dealer = _socket(context, zmq.DEALER, transport.commands_endpoint)
    dealer.send_multipart([b"e" * 100_000] * 50 + [b'{"v":1,"id":1,"cmd":"status"}'])  # 5 MB of envelope
    many = _receive(transport)
    assert many.body == b"" and many.refused is not None and "51 frames before its body" in many.refused
    assert len(many.envelope) == 1  # the routing id only: what a reply needs
    dealer.send_multipart([b"x" * 256, b"body"])
    long = _receive(transport)
    assert long.refused is not None and "an envelope frame of 256 bytes: expected at most 255" in long.refused
    transport.reply(many.envelope, b"refused")
    assert dealer.poll(int(WAIT_S * 1000)) and dealer.recv_multipart() == [b"refused"]  # one small frame back
    assert transport.refused == 2


def test_a_req_sender_with_extra_frames_is_refused_and_still_gets_its_answer(
    transport: ZmqTransport, context: Controllers
) -> None:
    req = _socket(context, zmq.REQ, transport.commands_endpoint)
    req.send_multipart([b"a", b"b", b"c", b"d", b"request"])  # with REQ's delimiter: 6 frames before the body
    incoming = _receive(transport)
    assert incoming.refused is not None and incoming.envelope[1:] == (b"",)  # REQ's delimiter kept
    transport.reply(incoming.envelope, b"refused")
    assert req.poll(int(WAIT_S * 1000)) and req.recv() == b"refused"
    req.send_multipart([b"a", b"b", b"request"])  # identity, delimiter and two frames: within bounds
    within = _receive(transport)
    assert within.refused is None and within.envelope[1:] == (b"", b"a", b"b") and within.body == b"request"


def test_a_body_over_the_protocol_limit_is_passed_on_uncopied_for_the_codec_to_refuse(
    transport: ZmqTransport, context: Controllers
) -> None:
    dealer = _socket(context, zmq.DEALER, transport.commands_endpoint)
    dealer.send(b"x" * 70_000)
    incoming = _receive(transport)
    assert isinstance(incoming.body, memoryview) and incoming.body.nbytes == 70_000
    with pytest.raises(ValidationError) as caught:
        decode_request(incoming.body)
    assert caught.value.code == "oversize" and "request of 70000 bytes" in str(caught.value)


def test_each_refresh_reads_at_most_its_allowance_and_the_rest_waits_in_the_queue(
    transport: ZmqTransport, context: Controllers
) -> None:
    dealer = _socket(context, zmq.DEALER, transport.commands_endpoint)
    for index in range(3):
        dealer.send(b"%d" % index + b"." * 59)  # 60 bytes, plus a 5-byte routing id
    first = _receive(transport)  # all three have arrived once the first has (one connection, in order)
    transport.allow(64)
    second = transport.receive()
    assert second is not None and second.body.startswith(b"1")  # 65 bytes: read whole, though over 64
    assert transport.receive() is None  # the allowance is spent: the third waits in ZeroMQ's queue
    assert transport.wait(0.001) is False and transport.spin(0.001) is False  # time passes, nothing is read
    transport.allow(64)
    third = transport.receive()
    assert first.body.startswith(b"0") and third is not None and third.body.startswith(b"2")
