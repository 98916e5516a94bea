"""Vsync bookkeeping: give every flip a vsync count and find the refreshes that were missed.

A missed refresh is a vsync at which no new image reached the screen: the gap between the counts of
two consecutive flips, minus one. A clock without a vsync counter gives flips without a count; their
count is then derived from the flip interval (`vsyncs_elapsed`): an interval of more than 1.5 periods
means at least one refresh was missed.
"""

from __future__ import annotations

from dataclasses import dataclass

from presenter.core.clock import Flip
from presenter.core.errors import BAD_STATE, CoreError

__all__ = ["CountedFlip", "VsyncTracker", "vsyncs_elapsed"]


def vsyncs_elapsed(interval_s: float, period_s: float) -> int:
    """How many vsyncs a flip interval spans: the nearest whole number of periods, at least 1."""
    return max(1, round(interval_s / period_s))


@dataclass(frozen=True, slots=True, kw_only=True)
class CountedFlip:
    """A flip with its vsync count resolved and the refreshes missed just before it."""

    t_flip: float
    vsync: int
    missed: tuple[int, ...]  # the vsyncs between the previous flip and this one (empty: none missed)


class VsyncTracker:
    """Resolves vsync counts and gaps over the sequence of flips, and keeps running totals."""

    __slots__ = ("_last_t", "_last_vsync", "_period_s", "flips", "missed_total")

    def __init__(self, period_s: float) -> None:
        self._period_s = period_s
        self._last_vsync: int | None = None
        self._last_t = 0.0
        self.flips = 0
        self.missed_total = 0

    @property
    def last_vsync(self) -> int | None:
        return self._last_vsync

    @property
    def last_t_flip(self) -> float | None:
        return None if self._last_vsync is None else self._last_t

    def count(self, flip: Flip, *, planned_vsync: int = 0) -> CountedFlip:
        """Resolve one flip; flips must come in order.

        A first flip without a count is taken to be on `planned_vsync` (the vsync it was planned for, in
        the clock's numbering), so that later derived counts stay in the clock's numbering.
        """
        previous = self._last_vsync
        if flip.vsync is not None:
            vsync = flip.vsync
        elif previous is None:
            vsync = planned_vsync
        else:
            vsync = previous + vsyncs_elapsed(flip.t_flip - self._last_t, self._period_s)
        if previous is not None and vsync <= previous:
            raise CoreError(
                f"flip on vsync {vsync} at t={flip.t_flip:.6f} s after a flip on vsync {previous}: "
                "vsync counts must increase",
                code=BAD_STATE,
            )
        missed = () if previous is None else tuple(range(previous + 1, vsync))
        self._last_vsync = vsync
        self._last_t = flip.t_flip
        self.flips += 1
        self.missed_total += len(missed)
        return CountedFlip(t_flip=flip.t_flip, vsync=vsync, missed=missed)
