"""Gap detection on the event stream: each topic's `seq` must go up by exactly one.

ZeroMQ PUB/SUB drops messages when a subscriber falls behind (and a subscriber that connects late
misses everything before), so the client checks every event's per-topic `seq` and reports what it
saw, never hides it: a jump forward is a gap of `missing` events; a jump back means the presenter
restarted (its counters start again at 0), and `missing` counts the new run's events not seen.
The first event of a topic only sets the baseline: a late subscriber has no gap to report.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SeqGap", "SeqTracker"]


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
