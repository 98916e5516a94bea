"""The service's network edge: a ZeroMQ ROUTER for commands and a PUB for events. The ONLY zmq import.

    transport = ZmqTransport.bind("tcp://127.0.0.1:5555", "tcp://127.0.0.1:5556")
    if transport.wait(0.004):                 # block at most 4 ms for a command (the loop's idle time)
                                              # (transport.spin(0.002): the same without sleeping)
        while (incoming := transport.receive()) is not None:   # never blocks
            transport.reply(incoming.envelope, answer(incoming.body))
    transport.publish(b"frame", body)         # never blocks; a slow subscriber loses events (seq shows it)

Every frame of a command before the last is its routing envelope (the ROUTER's identity frame, plus
the empty delimiter a REQ socket adds), sent back unchanged in front of the reply, so REQ and DEALER
controllers both work and every reply reaches only the controller that asked. A reply to a
controller that has gone is dropped by ZeroMQ (ROUTER without ROUTER_MANDATORY), never an error.

Bind to `tcp://127.0.0.1:*` for a free port; `commands_endpoint`/`events_endpoint` are the bound
addresses. Messages larger than `MAX_RECEIVE_BYTES` disconnect their sender inside ZeroMQ (so a
garbage stream cannot fill memory); anything up to that reaches the codec, which answers `oversize`
for bodies over the protocol's limit. `Transport` is the protocol the service loop needs, so the loop
can be tested with an in-memory transport and a scripted clock instead of sockets.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Protocol

import zmq

from presenter.service.errors import ServiceError

__all__ = ["MAX_RECEIVE_BYTES", "Incoming", "Transport", "ZmqTransport"]

log = logging.getLogger(__name__)

MAX_RECEIVE_BYTES = 1 << 20  # ZeroMQ drops the connection of a peer that sends more in one frame
EVENT_QUEUE = 100_000  # events kept for slow subscribers before PUB drops (seq reveals it)
CLOSE_LINGER_MS = 500  # at close: time to get the last replies and events out


@dataclass(frozen=True, slots=True)
class Incoming:
    """One command as received: its routing envelope (echoed in front of the reply) and its body."""

    envelope: tuple[bytes, ...]
    body: bytes


class Transport(Protocol):
    """What the service loop needs from the network; every call returns without waiting except `wait`."""

    @property
    def commands_endpoint(self) -> str: ...

    @property
    def events_endpoint(self) -> str: ...

    def wait(self, timeout_s: float) -> bool:
        """Block up to `timeout_s` seconds for a command; True if one is waiting."""
        ...

    def spin(self, timeout_s: float) -> bool:
        """Like `wait`, but polling without sleeping: the thread stays on the CPU, so no scheduler
        wake-up latency can make it late for what follows. For the last moments before a deadline."""
        ...

    def receive(self) -> Incoming | None:
        """The next waiting command, or None at once."""
        ...

    def reply(self, envelope: tuple[bytes, ...], body: bytes) -> None:
        """Send a reply to the controller the envelope names (dropped if it has gone)."""
        ...

    def publish(self, topic: bytes, body: bytes) -> None:
        """Publish an event (dropped for subscribers that fell behind)."""
        ...

    def close(self) -> None: ...


class ZmqTransport:
    """The ROUTER + PUB pair of DESIGN.md, bound by the presenter."""

    def __init__(self, context: zmq.Context[zmq.Socket[bytes]], router: zmq.Socket[bytes], pub: zmq.Socket[bytes]):
        self._context = context
        self._router = router
        self._pub = pub
        self._dropped_replies = 0
        self._dropped_events = 0
        self._poller = zmq.Poller()  # one for every wait: making one per call costs more than the poll
        self._poller.register(router, zmq.POLLIN)

    @classmethod
    def bind(cls, commands: str, events: str) -> ZmqTransport:
        """Bind both sockets; ServiceError naming the endpoint when one cannot be bound."""
        context: zmq.Context[zmq.Socket[bytes]] = zmq.Context()
        router = context.socket(zmq.ROUTER)
        pub = context.socket(zmq.PUB)
        for sock in (router, pub):
            sock.setsockopt(zmq.LINGER, CLOSE_LINGER_MS)
        router.setsockopt(zmq.MAXMSGSIZE, MAX_RECEIVE_BYTES)
        pub.setsockopt(zmq.SNDHWM, EVENT_QUEUE)
        try:
            _bind(router, commands, "commands (ROUTER)")
            _bind(pub, events, "events (PUB)")
        except ServiceError:
            router.close(linger=0)
            pub.close(linger=0)
            context.term()
            raise
        transport = cls(context, router, pub)
        log.info("bound commands %s, events %s", transport.commands_endpoint, transport.events_endpoint)
        return transport

    @property
    def commands_endpoint(self) -> str:
        return _last_endpoint(self._router)

    @property
    def events_endpoint(self) -> str:
        return _last_endpoint(self._pub)

    @property
    def dropped(self) -> tuple[int, int]:
        """(replies, events) that could not be queued at once and were dropped."""
        return self._dropped_replies, self._dropped_events

    def wait(self, timeout_s: float) -> bool:
        # zmq_poll counts whole milliseconds: the whole ones are polled, a remainder below one is slept
        # and then checked, so a wait never overruns the deadline it was computed for and never spins.
        timeout_ms = int(timeout_s * 1000.0)
        if timeout_ms >= 1:
            return bool(self._poller.poll(timeout_ms))
        if timeout_s > 0 and not self._poller.poll(0):
            time.sleep(timeout_s)
        return bool(self._poller.poll(0))

    def spin(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not self._poller.poll(0):
            if time.monotonic() >= deadline:
                return False
        return True

    def receive(self) -> Incoming | None:
        try:
            frames = self._router.recv_multipart(zmq.NOBLOCK)
        except zmq.Again:
            return None
        return Incoming(envelope=tuple(frames[:-1]), body=frames[-1])

    def reply(self, envelope: tuple[bytes, ...], body: bytes) -> None:
        try:
            self._router.send_multipart([*envelope, body], zmq.NOBLOCK)
        except zmq.Again:  # the controller stopped reading and its queue is full
            self._dropped_replies += 1
            log.warning("reply dropped: the controller's queue is full (%d dropped)", self._dropped_replies)

    def publish(self, topic: bytes, body: bytes) -> None:
        try:
            self._pub.send_multipart([topic, body], zmq.NOBLOCK)
        except zmq.Again:  # PUB drops by itself at the high-water mark; this is the same, counted
            self._dropped_events += 1

    def close(self) -> None:
        """Close both sockets (giving queued replies and events CLOSE_LINGER_MS to leave)."""
        if self._context.closed:
            return
        self._router.close()
        self._pub.close()
        self._context.term()


def _bind(sock: zmq.Socket[bytes], endpoint: str, role: str) -> None:
    try:
        sock.bind(endpoint)
    except zmq.ZMQError as exc:
        raise ServiceError(
            f"cannot bind the {role} socket to {endpoint!r}: {exc}; expected a free local endpoint such as "
            "'tcp://127.0.0.1:5555' (or 'tcp://127.0.0.1:*' for any free port)"
        ) from exc


def _last_endpoint(sock: zmq.Socket[bytes]) -> str:
    value = sock.getsockopt(zmq.LAST_ENDPOINT)
    return value.decode("ascii") if isinstance(value, bytes) else str(value)
