"""The client's event queue: events from the presenter's PUB on a SUB socket, kept back and checked for gaps.

`EventQueue` receives the subscribed topics' events, keeps those a `wait_for` passed over for the
next `next`, and checks each topic's `seq`, which must go up by exactly one. ZeroMQ PUB/SUB drops
messages when a subscriber falls behind (and a subscriber that connects late misses everything
before), so the client checks every event's per-topic `seq` and reports what it saw, never hides it: a jump forward is a gap of `missing` events; a jump back means the presenter
restarted (its counters start again at 0), and `missing` counts the new run's events not seen.
The first event of a topic only sets the baseline: a late subscriber has no gap to report.
"""

from __future__ import annotations

import collections
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import zmq

from protocol.client.curve_keys import ClientKeys
from protocol.client.sockets import check_timeout, connect_socket
from protocol.errors import ClientError, RequestTimeoutError, ValidationError
from protocol.wire.codec import decode_event
from protocol.wire.events import Event

__all__ = ["EVENT_QUEUE", "EventQueue", "SeqGap", "SeqTracker"]

EVENT_QUEUE = 100_000  # events ZeroMQ keeps for a slow reader before it drops (and seq shows the gap)

logger = logging.getLogger(__name__)

_E = TypeVar("_E", bound=Event)


@dataclass(frozen=True, slots=True, kw_only=True)
class SeqGap:
    """Events of `topic` that never arrived: `expected` was due, `received` came (at presenter `t`)."""

    topic: str
    expected: int
    received: int
    t: float

    @property
    def restarted(self) -> bool:
        """The seq went back: the presenter restarted (or its counters were reset)."""
        return self.received < self.expected

    @property
    def missing(self) -> int:
        """How many events of this topic were lost."""
        return self.received if self.restarted else self.received - self.expected

    def describe(self) -> str:
        if self.restarted:
            return (
                f"event topic '{self.topic}': seq went back from {self.expected - 1} to {self.received} "
                f"(presenter restarted); {self.missing} event(s) of the new run missed"
            )
        return (
            f"event topic '{self.topic}': {self.missing} event(s) missed (seq {self.expected} to "
            f"{self.received - 1} never arrived)"
        )


class SeqTracker:
    """Remembers the next seq due per topic and returns a `SeqGap` when an event breaks the run."""

    __slots__ = ("_next",)

    def __init__(self) -> None:
        self._next: dict[str, int] = {}

    def observe(self, topic: str, seq: int, t: float) -> SeqGap | None:
        expected = self._next.get(topic)
        self._next[topic] = seq + 1
        if expected is None or seq == expected:
            return None
        return SeqGap(topic=topic, expected=expected, received=seq, t=t)

    def reset(self) -> None:
        """Forget every topic's run (the next event of each only sets a baseline)."""
        self._next.clear()


class EventQueue:
    """The SUB socket to one presenter's event endpoint, the events kept back, and the gaps seen.

    What is kept back, the seq runs and the gaps outlive `close`: a reconnected client goes on from them."""

    def __init__(self, endpoint: str | None, topics: frozenset[str], *, curve: ClientKeys | None = None) -> None:
        self.endpoint = endpoint
        self.topics = topics
        self.curve = curve
        self._sub: zmq.Socket[bytes] | None = None
        self._pending: collections.deque[Event] = collections.deque()
        self._tracker = SeqTracker()
        self._gaps: list[SeqGap] = []

    def open(self, context: zmq.Context[zmq.Socket[bytes]]) -> None:
        """Make the SUB in `context`, subscribe to the topics and connect it (nothing when no endpoint)."""
        if self.endpoint is None:
            return
        sub = context.socket(zmq.SUB)
        sub.setsockopt(zmq.LINGER, 0)
        if self.curve is not None:
            self.curve.apply(sub)
        sub.setsockopt(zmq.RCVHWM, EVENT_QUEUE)
        for topic in sorted(self.topics):
            sub.setsockopt(zmq.SUBSCRIBE, topic.encode("ascii"))
        self._sub = sub
        connect_socket(sub, self.endpoint, "events")

    def close(self) -> None:
        """Close the SUB (safe to call twice)."""
        if self._sub is not None:
            self._sub.close(linger=0)
        self._sub = None

    @property
    def gaps(self) -> tuple[SeqGap, ...]:
        return tuple(self._gaps)

    def next(self, timeout_s: float | None) -> Event | None:
        """The next event (those kept back first); None after `timeout_s` (None: wait)."""
        if self._pending:
            return self._pending.popleft()
        return self._receive(timeout_s)

    def wait_for(
        self, event_type: type[_E], timeout_s: float | None, *, default_s: float, match: Callable[[_E], bool] | None
    ) -> _E:
        """The first event of `event_type` for which `match` is true; the others are kept back."""
        if event_type.TOPIC not in self.topics:
            raise ClientError(
                f"cannot wait for '{event_type.TOPIC}' events: not subscribed (topics {sorted(self.topics)})"
            )
        for index, event in enumerate(self._pending):
            if isinstance(event, event_type) and (match is None or match(event)):
                del self._pending[index]
                return event
        timeout = default_s if timeout_s is None else check_timeout("wait_event", timeout_s)
        deadline = time.monotonic() + timeout
        while (remaining := deadline - time.monotonic()) > 0:
            received = self._receive(remaining)
            if received is None:
                break
            if isinstance(received, event_type) and (match is None or match(received)):
                return received
            self._pending.append(received)
        which = "" if match is None else " matching the condition"
        raise RequestTimeoutError(
            f"no '{event_type.TOPIC}' event{which} from the presenter at {self.endpoint} within {timeout:g} s"
        )

    def _receive(self, timeout_s: float | None) -> Event | None:
        if self._sub is None:
            raise ClientError("no event socket: the client is not connected or was made with events=None")
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            if deadline is None:
                wait_ms: int | None = None
            else:
                wait_ms = max(0, math.ceil((deadline - time.monotonic()) * 1000.0))
            if not self._sub.poll(wait_ms, zmq.POLLIN):
                return None
            frames = self._sub.recv_multipart()
            if len(frames) != 2:
                raise ClientError(f"event from {self.endpoint} with {len(frames)} frames: expected 2 (topic, body)")
            if frames[0].decode("ascii", errors="replace") not in self.topics:
                continue  # SUB matches prefixes: 'frame' also brings 'frame.missed'
            try:
                event = decode_event(frames[0], frames[1])
            except ValidationError as exc:
                raise ClientError(f"invalid event from {self.endpoint}: {exc}") from exc
            gap = self._tracker.observe(event.TOPIC, event.seq, event.t)
            if gap is not None:
                self._gaps.append(gap)
                logger.warning("%s", gap.describe())
            return event
