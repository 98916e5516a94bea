"""Playback at the movie's rate, and the frames it had to skip: what the window says when it stops.

The window plays by the clock: at `now_s` the frame due is the first one played plus the seconds
since it started times the movie's rate (`Playback.due`). It shows the due frame once it is decoded;
a frame that was due but never shown (decoding or drawing fell behind) is skipped, and counted
(`Playback.show`). When playing stops, `Playback.report` is the status line: how many frames were
shown at what rate, and which were skipped, as the presenter reports missed refreshes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["Playback"]

_LISTED = 12  # skipped frames named in the report; the rest counted


@dataclass(slots=True, kw_only=True)
class Playback:
    """One run of playing from `first` at `fps`, started at `started_s` on a monotonic clock."""

    started_s: float
    first: int
    fps: float
    shown: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)

    def due(self, now_s: float) -> int:
        """The frame due at `now_s`."""
        return self.first + int(math.floor((now_s - self.started_s) * self.fps + 1e-9))

    def show(self, frame: int) -> None:
        """`frame` is shown now; the frames between the last shown one and it were skipped."""
        last = self.shown[-1] if self.shown else self.first - 1
        self.skipped.extend(range(last + 1, frame))
        self.shown.append(frame)

    def report(self) -> str:
        if not self.shown:
            return "played no frame"
        listed = ", ".join(map(str, self.skipped[:_LISTED])) + (" ..." if len(self.skipped) > _LISTED else "")
        return (f"played frames {self.shown[0]}..{self.shown[-1]} at {self.fps:g} fps: {len(self.shown)} shown, "
                f"{len(self.skipped)} skipped" + (f" ({listed})" if self.skipped else ""))  # fmt: skip
