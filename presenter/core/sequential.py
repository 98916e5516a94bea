"""Frame-sequential output's clock: one refresh of the core is two of the display, left eye then right.

    clock = FrameSequentialClock(display_clock, show_eye=output.show_eye)
    target = clock.next_vsync()          # a pair of display refreshes: its left eye's vsync
    flip = clock.swap()                  # the left eye's image, then the right's, each on its own vsync

Shutter glasses (and Psychtoolbox's stereo mode 11) take stereo without a quad-buffer visual: the
display shows the left eye's image on one refresh and the right eye's on the next, and an emitter
opens the matching shutter (following the sync mark in the picture: `presenter.gpu.overlays.SyncMark`).
Both eyes' images of a plan are drawn at once (the compositor's 'left' and 'right' buffers); this
clock wraps the display's clock so that the scheduler and the core see one refresh per *pair*, at
half the display's rate (`presenter.rig.core_refresh_hz`): each `swap` presents the left buffer
(`show_eye("left")`, then the display clock's swap), then at once the right buffer for the next
display refresh. Every plan is therefore seen by both eyes, left first, and a stimulus frame held
`n` pairs is seen `n` times by each eye.

Pairs are counted from the display's vsyncs: a pair's vsync is the last pair's plus half the display
vsyncs between their left images, rounded up. A left image late by one display refresh, or a right
image that missed its refresh (the left one then stayed up a refresh longer), so make the next pair
land a pair late: the core reports it as a missed refresh like any other (a miss is never hidden). The
flip time of a pair is its left image's; its right image's is `last_right` (one display period later
when on time). A display clock without vsync counts makes pair flips without counts (the core then
counts from flip intervals).

The loop waits for the right image's flip as it does for the left one's (a display's swap blocks until
its vsync), so the scheduler's work between two pairs (commands, drawing ahead, the next plan) must
fit in about one display refresh, not the two a pair lasts: on a loaded machine frame-sequential
output misses more refreshes than other modes at the pair rate would, and reports each one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

from presenter.core.clock import Clock, Flip, VsyncTarget

__all__ = ["FrameSequentialClock"]

Eye = Literal["left", "right"]


class FrameSequentialClock:
    """A `presenter.core.Clock` of display-refresh pairs over `display` (see the module docstring)."""

    def __init__(self, display: Clock, *, show_eye: Callable[[Eye], None]) -> None:
        self.display = display
        self._show_eye = show_eye
        self._base_display = display.next_vsync().vsync - 1  # the display vsync of the last pair's left image
        self._base_pair = 0
        self._queued = False
        self.last_right: Flip | None = None  # the right image of the last pair

    @property
    def period_s(self) -> float:
        return 2.0 * self.display.period_s

    @property
    def measures_display(self) -> bool:
        return self.display.measures_display

    def now(self) -> float:
        return self.display.now()

    def _pair(self, display_vsync: int) -> int:
        return self._base_pair + max(1, math.ceil((display_vsync - self._base_display) / 2))

    def next_vsync(self) -> VsyncTarget:
        upcoming = self.display.next_vsync()
        vsync, t_predicted = upcoming.vsync, upcoming.t_predicted
        if self._queued:  # the display's next vsync is the queued left image's right one: a pair later
            vsync, t_predicted = vsync + 1, t_predicted + upcoming.period_s
        return VsyncTarget(vsync=self._pair(vsync), t_predicted=t_predicted, period_s=self.period_s)

    def queue(self) -> None:
        if not self._queued:
            self._show_eye("left")
            self.display.queue()
            self._queued = True

    def swap(self) -> Flip:
        if not self._queued:
            self._show_eye("left")
        left = self.display.swap()
        self._queued = False
        self._show_eye("right")
        right = self.display.swap()
        self.last_right = right
        if left.vsync is None:  # no counts: the core counts pairs from the flip intervals
            self._base_display = self.display.next_vsync().vsync - 2
            return Flip(t_flip=left.t_flip, vsync=None)
        # A right image that missed its refresh puts the next left one three or more display vsyncs
        # after this one: the next pair is counted two pairs on, a missed refresh.
        pair = self._pair(left.vsync)
        self._base_display, self._base_pair = left.vsync, pair
        return Flip(t_flip=left.t_flip, vsync=pair)
