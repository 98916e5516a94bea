"""Controller-to-presenter clock offset from `time` round trips (NTP-style, best of N).

One sample is a `time` request sent at local time `t_send`, answered with presenter time `t_presenter`,
the reply received at local `t_receive`. If the presenter read its clock somewhere inside the round trip,
`offset = t_presenter - (t_send + t_receive) / 2` is off by at most half the round trip. The sample with
the shortest round trip is the one with the tightest bound, so the estimate is that sample's offset and
`uncertainty_s = round_trip_s / 2` is a hard bound (given both clocks tick at the same rate).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from protocol.errors import ClientError

__all__ = ["ClockSync", "TimeSample", "estimate_offset"]


@dataclass(frozen=True, slots=True, kw_only=True)
class TimeSample:
    """One `time` round trip: local send and receive times around the presenter's reading."""

    t_send: float
    t_presenter: float
    t_receive: float

    @property
    def round_trip_s(self) -> float:
        return self.t_receive - self.t_send

    @property
    def offset_s(self) -> float:
        """Presenter time minus local time at the middle of the round trip."""
        return self.t_presenter - (self.t_send + self.t_receive) / 2.0


@dataclass(frozen=True, slots=True, kw_only=True)
class ClockSync:
    """The estimated offset: `t_presenter = t_local + offset_s`, within +- `uncertainty_s`."""

    offset_s: float
    round_trip_s: float
    samples: int
    t_local: float  # local time of the chosen sample (the middle of its round trip)

    @property
    def uncertainty_s(self) -> float:
        return self.round_trip_s / 2.0

    def to_local(self, t_presenter: float) -> float:
        """A presenter time (an event's `t_flip`, ...) on the local clock."""
        return t_presenter - self.offset_s

    def to_presenter(self, t_local: float) -> float:
        """A local time on the presenter's clock (e.g. for `play(at=...)`)."""
        return t_local + self.offset_s


def estimate_offset(samples: Sequence[TimeSample]) -> ClockSync:
    """The offset of the sample with the shortest round trip (earliest of equals)."""
    if not samples:
        raise ClientError("clock sync from 0 time samples: expected at least 1")
    for sample in samples:
        if not sample.round_trip_s >= 0.0:
            raise ClientError(
                f"clock sync sample with t_receive {sample.t_receive!r} before t_send {sample.t_send!r}: "
                "expected a local clock that never goes back"
            )
    best = min(samples, key=lambda sample: sample.round_trip_s)
    return ClockSync(
        offset_s=best.offset_s,
        round_trip_s=best.round_trip_s,
        samples=len(samples),
        t_local=(best.t_send + best.t_receive) / 2.0,
    )
