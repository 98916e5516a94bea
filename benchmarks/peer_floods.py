"""Peers that cost a presenter memory without sending a request: stalled partial frames and silent
subscribers, for `benchmarks/latency.py --only-peers` and the transport's tests.

- `stall(endpoint, count)`: raw TCP connections that complete ZeroMQ's ZMTP 3.0 handshake (NULL
  mechanism, as a DEALER), announce one frame of `announced` bytes, send `sent` of them and stall. A
  ZeroMQ receiver allocates the announced frame when its header arrives.
- `silent_subscribers(endpoint, count)`: SUB sockets subscribed to everything that never read, with
  small kernel buffers, so what they do not take stays queued in the publisher.
"""

from __future__ import annotations

import socket
import struct
from collections.abc import Iterator
from contextlib import contextmanager

import zmq

__all__ = ["silent_subscribers", "stall"]

ANNOUNCED_BYTES = 1 << 20
SENT_BYTES = 900_000


def _greeting() -> bytes:
    # signature, version 3.0, mechanism NULL (20 bytes), as-server 0, filler (31 bytes)
    return b"\xff" + b"\x00" * 8 + b"\x7f" + b"\x03\x00" + b"NULL".ljust(20, b"\x00") + b"\x00" + b"\x00" * 31


def _ready(socket_type: bytes) -> bytes:
    name, value = b"Socket-Type", socket_type
    body = b"\x05READY" + bytes([len(name)]) + name + struct.pack(">I", len(value)) + value
    return b"\x04" + bytes([len(body)]) + body


def _endpoint(endpoint: str) -> tuple[str, int]:
    host, _, port = endpoint.removeprefix("tcp://").rpartition(":")
    return host, int(port)


@contextmanager
def stall(
    endpoint: str, count: int, *, announced: int = ANNOUNCED_BYTES, sent: int = SENT_BYTES
) -> Iterator[list[socket.socket]]:
    """`count` connections to a ROUTER at `endpoint` (tcp), each stalled `sent` bytes into a frame of
    `announced`; closed when the block ends."""
    connections: list[socket.socket] = []
    try:
        for _ in range(count):
            conn = socket.create_connection(_endpoint(endpoint), timeout=10)
            connections.append(conn)
            conn.sendall(_greeting())
            conn.recv(64)  # the other side's greeting (its first part may come alone: not needed whole)
            conn.sendall(_ready(b"DEALER"))
            conn.sendall(b"\x02" + struct.pack(">Q", announced) + b"\x00" * sent)  # a long, final frame
        yield connections
    finally:
        for conn in connections:
            conn.close()


@contextmanager
def silent_subscribers(endpoint: str, count: int) -> Iterator[list[zmq.Socket[bytes]]]:
    """`count` SUB sockets on `endpoint` that subscribe to every topic and never read."""
    context: zmq.Context[zmq.Socket[bytes]] = zmq.Context()
    subscribers = []
    try:
        for _ in range(count):
            sub = context.socket(zmq.SUB)
            sub.setsockopt(zmq.LINGER, 0)
            sub.setsockopt(zmq.RCVBUF, 4096)
            sub.setsockopt(zmq.RCVHWM, 1)
            sub.setsockopt(zmq.SUBSCRIBE, b"")
            sub.connect(endpoint)
            subscribers.append(sub)
        yield subscribers
    finally:
        for sub in subscribers:
            sub.close(linger=0)
        context.term()
