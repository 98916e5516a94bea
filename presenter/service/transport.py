"""The service's network edge: a ZeroMQ ROUTER for commands and a PUB for events. The ONLY zmq import.

    transport = ZmqTransport.bind("tcp://127.0.0.1:5555", "tcp://127.0.0.1:5556")   # curve=keys: CURVE
    if transport.wait(0.004):                 # block at most 4 ms for a command (the loop's idle time)
                                              # (transport.spin(0.002): the same without sleeping)
        while (incoming := transport.receive()) is not None:   # never blocks
            transport.reply(incoming.envelope, answer(incoming.body))
    transport.publish(b"frame", body)         # never blocks; a slow subscriber loses events (seq shows it)

Every frame of a command before the last is its routing envelope (the ROUTER's identity frame, plus
the empty delimiter a REQ socket adds, plus a broker's identity where one relays), sent back unchanged
in front of the reply, so REQ and DEALER controllers both work and every reply reaches only the
controller that asked. A reply to a controller that has gone is dropped by ZeroMQ (ROUTER without
ROUTER_MANDATORY), never an error.

What one request may cost is bounded here, before anything is copied or decoded:

- a frame larger than `MAX_RECEIVE_BYTES` disconnects its sender inside ZeroMQ (`ZMQ_MAXMSGSIZE`);
- an envelope of more than `MAX_ENVELOPE_FRAMES` frames, or with a frame longer than a routing id can
  be (`MAX_ENVELOPE_FRAME_BYTES`), is refused: `Incoming.refused` says why, its body is dropped unread
  and the refusal goes back to the sender's routing id alone (with a REQ's delimiter), never echoing
  what it sent. Frames are received without copying (`copy=False`) and let go at once;
- a body over the protocol's limit is handed on without copying (a memoryview) for the codec to
  answer `oversize`;
- `allow(max_bytes)`, called by the loop once per refresh, bounds the bytes received until the next
  call: once they are spent, `receive` returns None and `wait`/`spin` only pass the time, so what a
  flood sent waits in ZeroMQ's queue (at most `QUEUED_PER_PEER` messages a controller, then TCP
  pushes back on the sender) instead of taking the refresh's time. A request is always read whole;
- ZeroMQ holds a whole message before handing it over and does not limit its frame count: after a
  huge one (all frames, `TRIM_AFTER_BYTES` or more) the memory it took is given back to the system
  (`presenter.service.memory`);
- a peer that stalls (in the middle of a frame, or before finishing its handshake) is dropped by
  ZeroMQ's heartbeat (`HEARTBEAT_IVL_MS`, `HEARTBEAT_TIMEOUT_MS`) or handshake limit
  (`HANDSHAKE_IVL_MS`), which frees its half-received frame; a subscriber that does not read holds
  at most `EVENT_QUEUE` events (PUB drops the rest for it alone; `seq` shows the gap). Whenever
  connections have gone, the memory ZeroMQ freed for them is given back to the system.

With `curve` (`presenter.service.curve.CurveServer`) both sockets are CURVE servers and a ZeroMQ
authenticator thread lets in only the allowed controllers' keys; `reload_keys()` reads them again, and
a request from a connection whose key is no longer allowed is refused (`Incoming.refused`, code
`not_allowed`), since CURVE checks a key only at the handshake. One endpoint serves one presenter: an
`ipc://` path a running process listens on is refused before binding (ZeroMQ would take it over
silently), a stopped presenter's socket file is replaced (`presenter.service.endpoints`). Bind to `tcp://127.0.0.1:*` for a
free port; `commands_endpoint`/`events_endpoint` are the bound
addresses. `Transport` is the protocol the service loop needs, so the loop can be tested with an
in-memory transport and a scripted clock instead of sockets.
"""

from __future__ import annotations

import logging
import select
import time
import typing
from dataclasses import dataclass
from typing import Protocol

import zmq
from zmq.auth.thread import ThreadAuthenticator

from presenter.service.curve import CurveServer, KeyCheck, KeyedAuthenticator, fingerprint
from presenter.service.endpoints import refuse_shared
from presenter.service.errors import ServiceError
from presenter.service.memory import Trimmer
from protocol.errors import ErrorCode
from protocol.wire import MAX_MESSAGE_BYTES

__all__ = [
    "MAX_ENVELOPE_FRAMES",
    "MAX_ENVELOPE_FRAME_BYTES",
    "MAX_RECEIVE_BYTES",
    "Incoming",
    "Transport",
    "ZmqTransport",
    "check_envelope",
    "peer_address",
]

log = logging.getLogger(__name__)

MAX_RECEIVE_BYTES = 1 << 20  # ZeroMQ drops the connection of a peer that sends more in one frame
MAX_ENVELOPE_FRAMES = 4  # before the body: routing id, a REQ's delimiter, up to two brokers' ids
MAX_ENVELOPE_FRAME_BYTES = 255  # a ZeroMQ routing id is 1 to 255 bytes; a delimiter is empty
QUEUED_PER_PEER = 32  # requests ZeroMQ holds for one controller before TCP pushes back (ZMQ_RCVHWM)
EVENT_QUEUE = 20_000  # events kept for each slow subscriber before PUB drops for it (seq reveals it): minutes of 60 Hz frames, ~4 MB
HEARTBEAT_IVL_MS = 2_000  # a ZMTP PING to every peer when it has been quiet this long
HEARTBEAT_TIMEOUT_MS = 6_000  # a peer that sends nothing this long after a PING (stalled mid-frame) is dropped
HANDSHAKE_IVL_MS = 5_000  # a connection that has not finished its ZMTP (and CURVE) handshake by then is dropped
CLOSE_LINGER_MS = 500  # at close: time to get the last replies and events out
UNLIMITED = 1 << 62  # the allowance before the first `allow`
_EVENTS, _POLLIN = int(zmq.EVENTS), int(zmq.POLLIN)


@dataclass(frozen=True, slots=True)
class Incoming:
    """One command as received: its routing envelope (echoed in front of the reply) and its body.

    `refused` says why the request is not passed on (an envelope no REQ or DEALER sends); `body` is
    then empty and `envelope` only what a reply needs to reach the sender."""

    envelope: tuple[bytes, ...]
    body: bytes | memoryview
    refused: str | None = None
    code: ErrorCode = ErrorCode.BAD_ENVELOPE  # of the refusal
    source: object = None  # what `peer_address` reads the sender's address from (a received frame)

    def peer(self) -> str:
        """The sender's IP address ('10.0.0.7'), for a refusal's log line; '' where unknown."""
        return peer_address(self.source)


def peer_address(frame: object) -> str:
    """The IP address a received ZeroMQ frame came from (ZeroMQ's Peer-Address; '' for ipc, inproc or none)."""
    if not isinstance(frame, zmq.Frame):
        return ""
    try:
        address = frame.get("Peer-Address")
    except zmq.ZMQError:
        return ""
    return address if isinstance(address, str) else ""


def check_envelope(frames: int, longest: int) -> str | None:
    """Why an envelope of `frames` frames whose longest is `longest` bytes is refused (None: it is not)."""
    if frames > MAX_ENVELOPE_FRAMES:
        return (f"a request with {frames} frames before its body: expected at most {MAX_ENVELOPE_FRAMES} (the "
                "routing envelope a REQ or DEALER socket sends); it was dropped unread")  # fmt: skip
    if longest > MAX_ENVELOPE_FRAME_BYTES:
        return (f"a request with an envelope frame of {longest} bytes: expected at most {MAX_ENVELOPE_FRAME_BYTES} "
                "(a routing id) before the body; it was dropped unread")  # fmt: skip
    return None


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
        """The next waiting command, or None at once (also once this refresh's allowance is spent)."""
        ...

    def allow(self, max_bytes: int) -> None:
        """A new refresh: `receive` may read `max_bytes` more (a request whole, even if it is larger)."""
        ...

    def reply(self, envelope: tuple[bytes, ...], body: bytes) -> None:
        """Send a reply to the controller the envelope names (dropped if it has gone)."""
        ...

    def publish(self, topic: bytes, body: bytes) -> None:
        """Publish an event (dropped for subscribers that fell behind)."""
        ...

    def reload_keys(self) -> str | None:
        """Read the allowed controllers' keys again: a line saying what changed, None without CURVE;
        ServiceError (the keys read before stay) when they cannot be read."""
        ...

    def refused_handshakes(self) -> list[str]:
        """The CURVE refusal lines logged since the last call, for `log` events (none without CURVE)."""
        ...

    def close(self) -> None: ...


class ZmqTransport:
    """The ROUTER for commands and the PUB for events, bound by the presenter."""

    def __init__(
        self,
        context: zmq.Context[zmq.Socket[bytes]],
        router: zmq.Socket[bytes],
        pub: zmq.Socket[bytes],
        authenticator: ThreadAuthenticator | None = None,
        keys: KeyCheck | None = None,
    ):
        self._context = context
        self._authenticator = authenticator
        self._keys = keys
        self._router = router
        self._pub = pub
        self._dropped_replies = 0
        self._dropped_events = 0
        self._allowance = UNLIMITED
        self._trimmer = Trimmer()  # gives back what a huge request took, once it is let go
        self.refused = 0  # requests refused for their envelope
        self._fd = (typing.cast(int, router.getsockopt(zmq.FD)),)  # readable: the socket's state changed
        # Connections that went (closed, timed out by the heartbeat, a slow subscriber that left): what
        # ZeroMQ held for them is freed then, and given back to the system (see `allow`).
        self._departures = tuple(sock.get_monitor_socket(zmq.EVENT_DISCONNECTED) for sock in (router, pub))
        self.departed = 0

    @classmethod
    def bind(cls, commands: str, events: str, *, curve: CurveServer | None = None) -> ZmqTransport:
        """Bind both sockets (CURVE servers with `curve`); ServiceError naming the endpoint when one
        cannot be bound or is served by another presenter (`presenter.service.endpoints`)."""
        refuse_shared(commands, "commands (ROUTER)")  # both before either is bound: a refusal leaves nothing
        refuse_shared(events, "events (PUB)")
        context: zmq.Context[zmq.Socket[bytes]] = zmq.Context()
        router = context.socket(zmq.ROUTER)
        pub = context.socket(zmq.PUB)
        authenticator = keys = None
        for sock in (router, pub):
            sock.setsockopt(zmq.LINGER, CLOSE_LINGER_MS)
            sock.setsockopt(zmq.HEARTBEAT_IVL, HEARTBEAT_IVL_MS)
            sock.setsockopt(zmq.HEARTBEAT_TIMEOUT, HEARTBEAT_TIMEOUT_MS)
            sock.setsockopt(zmq.HEARTBEAT_TTL, HEARTBEAT_TIMEOUT_MS)  # the peer drops a presenter gone quiet
            sock.setsockopt(zmq.HANDSHAKE_IVL, HANDSHAKE_IVL_MS)
        router.setsockopt(zmq.MAXMSGSIZE, MAX_RECEIVE_BYTES)
        router.setsockopt(zmq.RCVHWM, QUEUED_PER_PEER)
        pub.setsockopt(zmq.SNDHWM, EVENT_QUEUE)
        try:
            if curve is not None:
                keys = KeyCheck.from_folder(curve.allowed_keys)
                authenticator = KeyedAuthenticator(context, keys)
                authenticator.configure()
                for sock in (router, pub):
                    sock.curve_secretkey = curve.secret_key
                    sock.curve_publickey = curve.public_key
                    sock.curve_server = True
            _bind(router, commands, "commands (ROUTER)")
            _bind(pub, events, "events (PUB)")
        except ServiceError:
            router.close(linger=0)
            pub.close(linger=0)
            if authenticator is not None:
                authenticator.stop()
            context.term()
            raise
        transport = cls(context, router, pub, authenticator, keys)
        log.info("bound commands %s, events %s%s", transport.commands_endpoint, transport.events_endpoint,
                 "" if curve is None else f" (CURVE, {curve.allowed_count} allowed controller key(s))")  # fmt: skip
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

    def allow(self, max_bytes: int) -> None:
        self._allowance = max_bytes
        self._take_departures()

    def _take_departures(self) -> None:
        """Count the connections that went since the last refresh; trim (in its own thread) if any did."""
        departed = 0
        for monitor in self._departures:
            while monitor.poll(0):
                monitor.recv_multipart()
                departed += 1
        if departed:
            self.departed += departed
            self._trimmer.soon()

    def wait(self, timeout_s: float) -> bool:
        # Sleeps in select() on the socket's ZMQ_FD, whose timeout is in microseconds (zmq_poll counts
        # whole milliseconds, which left the end of every wait blind to the socket). The descriptor
        # only says that the socket's state may have changed (edge-triggered): ZMQ_EVENTS says whether
        # a request is there, asked before every sleep and after every wake-up.
        if self._allowance <= 0:  # nothing more is read in this refresh: only the time passes
            time.sleep(max(0.0, timeout_s))
            return False
        deadline = time.monotonic() + timeout_s
        while not self._waiting():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            select.select(self._fd, (), (), remaining)
        return True

    def spin(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while self._allowance <= 0 or not self._waiting():
            if time.monotonic() >= deadline:
                return False
        return True

    def _waiting(self) -> bool:
        """Whether a request waits. Asking costs a third of a receive that fails (pyzmq raises
        zmq.Again), and the loop asks after every request it answers. Plain ints: a PollEvent flag's
        `&` runs in Python."""
        return bool(typing.cast(int, self._router.getsockopt(_EVENTS)) & _POLLIN)

    def receive(self) -> Incoming | None:
        router = self._router
        if self._allowance <= 0 or not self._waiting():
            return None
        try:
            frame = router.recv(zmq.NOBLOCK, copy=False)
        except zmq.Again:
            return None
        # ZeroMQ hands over whole messages: the other frames are there already. They are taken without
        # copying; only an envelope within bounds is kept (a few short frames) and the body copied.
        kept: list[zmq.Frame] = []
        before_body = longest = size = 0
        while frame.more:
            before_body += 1
            size += len(frame)
            longest = max(longest, len(frame))
            if before_body <= MAX_ENVELOPE_FRAMES:
                kept.append(frame)
            frame = router.recv(copy=False)
        size += len(frame)
        self._allowance -= size
        self._trimmer.after(size)  # the frames not kept are freed already (each as the next was taken)
        refused = check_envelope(before_body, longest) if kept else "a request without a routing envelope"
        if refused is not None:  # logged, rate-limited, by the service (presenter.service.refusals)
            self.refused += 1
            sender = kept[0].bytes if kept else b""
            delimiter = (b"",) if len(kept) > 1 and len(kept[1]) == 0 else ()  # a REQ sender needs it back
            return Incoming(envelope=(sender, *delimiter), body=b"", refused=refused, source=frame)
        envelope = tuple(part.bytes for part in kept)
        if self._keys is not None:
            key = str(frame.get("User-Id")).encode("ascii")  # the ZAP user id: the key it authenticated with
            if not self._keys.allows(key):
                return Incoming(envelope=envelope, body=b"", refused=_not_allowed(key), code=ErrorCode.NOT_ALLOWED,
                                source=frame)  # fmt: skip
        body = frame.bytes if len(frame) <= MAX_MESSAGE_BYTES else frame.buffer  # the codec refuses it
        return Incoming(envelope=envelope, body=body, source=frame)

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

    def reload_keys(self) -> str | None:
        return None if self._keys is None else self._keys.reload()

    def refused_handshakes(self) -> list[str]:
        if self._keys is None:
            return []
        self._keys.refusals.flush()  # the counts of a flood that stopped, once their second is over
        return self._keys.refusals.take()

    def close(self) -> None:
        """Close both sockets (giving queued replies and events CLOSE_LINGER_MS to leave)."""
        if self._context.closed:
            return
        for sock, monitor in zip((self._router, self._pub), self._departures, strict=True):
            sock.disable_monitor()
            monitor.close(linger=0)
        self._router.close()
        self._pub.close()
        if self._authenticator is not None:
            self._authenticator.stop()
        if self._keys is not None:
            self._keys.refusals.flush(final=True)  # a flood's last count, logged (no one to publish it to)
        self._context.term()


def _not_allowed(z85_key: bytes) -> str:
    return (f"this connection's CURVE key (fingerprint {fingerprint(z85_key)}) was removed from the presenter's "
            "allowed_keys since it connected: no request of it is served; expected a key that is in allowed_keys "
            "(ask the presenter's operator to add yours back)")  # fmt: skip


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
