"""The frame schedule: which stimulus frame each refresh of a trial shows.

A stimulus frame is held `refresh_hz / fps` refreshes. The ratio must be a whole number (within
`RATE_TOLERANCE`, relative); otherwise the rate is refused with the figures, unless the rig allows
nearest-vsync resampling: then frame p of the played sequence starts on refresh `floor(p * ratio + 1/2)`
after the onset (the vsync nearest its ideal time), so holds alternate (e.g. 3, 2, 3, 2 for 24 fps at
60 Hz) and, when fps exceeds the refresh rate, some frames are never shown. Either way a warning is
returned for the reply.

The played sequence is `start_frame..end_frame` (both inclusive) repeated `loops` times; its
positions are numbered 0.. across loops. Refreshes are counted from the onset (refresh 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from presenter.core.errors import BAD_RATE, OUT_OF_RANGE, CoreError

__all__ = ["MAX_LOOPS", "RATE_TOLERANCE", "FrameRate", "Schedule", "check_rate", "make_schedule", "photodiode_white"]

RATE_TOLERANCE = 0.002  # relative: covers 1000/1001 (NTSC) rate labels, e.g. 29.97 fps held 2 at 60 Hz
MAX_LOOPS = 1_000_000
_DENOMINATOR = 100_000  # rates are rounded to fractions with at most this denominator


@dataclass(frozen=True, slots=True, kw_only=True)
class FrameRate:
    """How a stimulus rate maps onto the display: a whole hold, or resampled to the nearest vsync."""

    fps: float
    refresh_hz: float
    refreshes_per_frame: Fraction  # the exact ratio when resampled; the whole hold otherwise
    resampled: bool
    warning: str | None  # for the reply; None when the ratio is exactly whole

    @property
    def hold_refreshes(self) -> int | None:
        """Refreshes each frame is held; None when resampled (holds vary)."""
        return None if self.resampled else int(self.refreshes_per_frame)


def check_rate(*, stimulus_id: str, fps: float, refresh_hz: float, allow_resample: bool) -> FrameRate:
    """The rate mapping for a stimulus, or CoreError `bad_rate` naming the figures and what is allowed."""
    for name, value in (("fps", fps), ("refresh_hz", refresh_hz)):
        if not (math.isfinite(value) and value > 0):
            raise CoreError(
                f"stimulus {stimulus_id!r}: {name} = {value!r}; expected a finite number > 0", code=OUT_OF_RANGE
            )
    ratio = refresh_hz / fps
    hold = round(ratio)
    what = f"stimulus {stimulus_id!r} at {fps:g} fps on a {refresh_hz:g} Hz display"
    if hold >= 1 and abs(ratio - hold) <= RATE_TOLERANCE * ratio:
        warning = None
        if ratio != hold:
            speed = (refresh_hz / hold / fps - 1.0) * 100.0
            warning = (
                f"{what}: {ratio:.6g} refreshes per frame, held {hold}; it plays at "
                f"{refresh_hz / hold:.6g} fps ({speed:+.2f}% speed)"
            )
        return FrameRate(
            fps=fps, refreshes_per_frame=Fraction(hold), refresh_hz=refresh_hz, resampled=False, warning=warning
        )
    figures = f"{what}: {ratio:.4g} refreshes per frame"
    if not allow_resample:
        allowed = (
            f"a stimulus whose fps divides {refresh_hz:g} Hz (e.g. {_divisors(refresh_hz)}), a display whose "
            "refresh is a multiple of the fps, or `allow_resample = true` in the rig file's [display] table"
        )
        raise CoreError(
            f"{figures}; allowed: {allowed}", code=BAD_RATE, field="[display] allow_resample", allowed=allowed
        )
    exact = Fraction(refresh_hz).limit_denominator(_DENOMINATOR) / Fraction(fps).limit_denominator(_DENOMINATOR)
    if ratio < 1:
        effect = "some frames are never shown"
    else:
        effect = f"frames are held {math.floor(ratio)} or {math.ceil(ratio)} refreshes (uneven)"
    return FrameRate(
        fps=fps,
        refresh_hz=refresh_hz,
        refreshes_per_frame=exact,
        resampled=True,
        warning=f"{figures}; resampled to the nearest vsync: {effect}",
    )


def _divisors(refresh_hz: float) -> str:
    return ", ".join(f"{refresh_hz / hold:.4g}" for hold in (1, 2, 3, 4)) + " fps"


@dataclass(frozen=True, slots=True, kw_only=True)
class Schedule:
    """The refresh-by-refresh schedule of one trial (see the module docstring)."""

    stimulus_id: str
    rate: FrameRate
    start_frame: int
    end_frame: int  # inclusive
    loops: int

    @property
    def frames_per_loop(self) -> int:
        return self.end_frame - self.start_frame + 1

    @property
    def positions(self) -> int:
        """Length of the played sequence, all loops."""
        return self.frames_per_loop * self.loops

    @property
    def total_refreshes(self) -> int:
        """Refreshes from the onset to the first refresh after the last frame."""
        return self.first_refresh(self.positions)

    @property
    def duration_s(self) -> float:
        return self.total_refreshes / self.rate.refresh_hz

    def first_refresh(self, position: int) -> int:
        """The refresh (counted from the onset) on which a position starts."""
        return math.floor(position * self.rate.refreshes_per_frame + Fraction(1, 2))

    def position_at(self, refresh: int) -> int:
        """The position on screen at a refresh in `0..total_refreshes-1`."""
        return math.ceil((refresh + Fraction(1, 2)) / self.rate.refreshes_per_frame) - 1

    def frame_of(self, position: int) -> int:
        """The stimulus frame index of a position."""
        return self.start_frame + position % self.frames_per_loop

    def loop_of(self, position: int) -> int:
        return position // self.frames_per_loop

    def photodiode_at(self, refresh: int) -> bool:
        """The photodiode patch at a refresh: white on the onset, toggling at every frame change (at
        every refresh where frames change faster than the display refreshes)."""
        return photodiode_white(self.position_at(refresh) if self.rate.refreshes_per_frame >= 1 else refresh)


def photodiode_white(changes: int) -> bool:
    """The photodiode rule: after `changes` image changes since a trial's onset, the patch is white
    (at the onset, 0) or black, toggling at every change so that a photodiode sees each one."""
    if changes < 0:
        raise CoreError(f"photodiode after {changes} changes since the onset: expected >= 0", code=OUT_OF_RANGE)
    return changes % 2 == 0


def make_schedule(
    *,
    stimulus_id: str,
    rate: FrameRate,
    frame_count: int,
    start_frame: int = 0,
    end_frame: int | None = None,
    loops: int = 1,
) -> Schedule:
    """A validated schedule; CoreError `out_of_range` names the bad value and the allowed range."""
    what = f"stimulus {stimulus_id!r} ({frame_count} frames)"
    if frame_count < 1:
        raise CoreError(f"{what}: has no frames to play", code=OUT_OF_RANGE)
    last = frame_count - 1
    if not 0 <= start_frame <= last:
        raise CoreError(f"{what}: start_frame = {start_frame}; allowed 0..{last}", code=OUT_OF_RANGE)
    end = last if end_frame is None else end_frame
    if not start_frame <= end <= last:
        raise CoreError(
            f"{what}: end_frame = {end} (inclusive); allowed start_frame..{last} = {start_frame}..{last}",
            code=OUT_OF_RANGE,
        )
    if not 1 <= loops <= MAX_LOOPS:
        raise CoreError(f"{what}: loops = {loops}; allowed 1..{MAX_LOOPS}", code=OUT_OF_RANGE)
    return Schedule(stimulus_id=stimulus_id, rate=rate, start_frame=start_frame, end_frame=end, loops=loops)
