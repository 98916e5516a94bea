"""Pairing two cameras' frames by timestamp into stereo pairs, reporting drops and duplicates.

Pure code over timestamps (seconds on one clock), fed frame by frame as they arrive, so a long
recording never waits in memory. The left camera is the reference: stereo pair k is centred on
`t_k`, where t_0 is the first left frame at most half a period before the right camera's first
frame, and t_k is one period after the left frame used for pair k - 1 (after t_{k-1} where there was
none), so the pairs follow the left camera's own clock. For each pair and each eye, the frame
nearest `t_k` within half a period is used, so the eyes of a pair are at most a period apart and
usually much closer; then:

- an eye without a frame in that window **dropped** one: its previous frame is repeated there (the
  stimulus keeps real time) and the drop is reported;
- an eye with two or more frames in the window delivered a **duplicate**: the nearest is used and
  each other one is reported and left out;
- frames before the other camera started, or after it stopped, are outside the recording and only
  counted; `offset_s` is the right camera's first frame time minus the left's.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Generic, Literal, TypeVar

__all__ = ["Drop", "Duplicate", "Pair", "Pairer", "PairingReport"]

Eye = Literal["left", "right"]
T = TypeVar("T")


@dataclass(frozen=True, slots=True, kw_only=True)
class Drop:
    eye: Eye
    pair: int  # the pair that shows the eye's previous frame again
    t_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Duplicate:
    eye: Eye
    frame: int  # the source frame left out (0-based, in arrival order)
    t_s: float
    pair: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Pair(Generic[T]):
    index: int
    t_s: float
    left: T
    right: T
    left_frame: int
    right_frame: int
    left_repeated: bool = False
    right_repeated: bool = False


@dataclass(slots=True)
class PairingReport:
    """What pairing did (filled in as it goes; complete after `Pairer.finish`)."""

    period_s: float
    pairs: int = 0
    frames: dict[str, int] = field(default_factory=lambda: {"left": 0, "right": 0})
    first_s: dict[str, float] = field(default_factory=dict)
    before: dict[str, int] = field(default_factory=lambda: {"left": 0, "right": 0})  # before the other started
    after: dict[str, int] = field(default_factory=lambda: {"left": 0, "right": 0})  # after the other stopped
    drops: list[Drop] = field(default_factory=list)
    duplicates: list[Duplicate] = field(default_factory=list)
    max_skew_s: float = 0.0  # the largest |t_left - t_right| of a pair captured by both eyes

    @property
    def offset_s(self) -> float | None:
        if "left" not in self.first_s or "right" not in self.first_s:
            return None
        return self.first_s["right"] - self.first_s["left"]

    def summary(self) -> dict[str, object]:
        offset = self.offset_s
        return {
            "pairs": self.pairs, "period_s": self.period_s, "frames": dict(self.frames),
            "offset_s": None if offset is None else round(offset, 6),
            "offset_frames": None if offset is None else round(offset / self.period_s, 3),
            "before_overlap": dict(self.before), "after_overlap": dict(self.after),
            "dropped": [{"eye": d.eye, "pair": d.pair, "t_s": round(d.t_s, 6)} for d in self.drops],
            "duplicated": [{"eye": d.eye, "frame": d.frame, "pair": d.pair, "t_s": round(d.t_s, 6)} for d in self.duplicates],
            "max_skew_s": round(self.max_skew_s, 6),
        }  # fmt: skip


class Pairer(Generic[T]):
    """Feed frames with `push(eye, t_s, item)` in each eye's arrival order; pairs come out as soon as
    both eyes have moved past them. `finish()` flushes the rest; `report` says what happened."""

    def __init__(self, period_s: float) -> None:
        if not period_s > 0:
            raise ValueError(f"pairing period {period_s!r} s: expected a positive frame period")
        self.period_s = period_s
        self.report = PairingReport(period_s=period_s)
        self._queues: dict[str, deque[tuple[float, int, T]]] = {"left": deque(), "right": deque()}
        self._last_t: dict[str, float] = {}
        self._ended: set[str] = set()
        self._previous: dict[str, tuple[int, T]] = {}
        self._t_next: float | None = None
        self._index = 0
        self._done = False

    def push(self, eye: Eye, t_s: float, item: T) -> list[Pair[T]]:
        last = self._last_t.get(eye)
        if last is not None and t_s < last:
            raise ValueError(
                f"{eye} frame {self.report.frames[eye]} at {t_s} s is earlier than the one before ({last} s)"
            )
        self._last_t[eye] = t_s
        self.report.first_s.setdefault(eye, t_s)
        self._queues[eye].append((t_s, self.report.frames[eye], item))
        self.report.frames[eye] += 1
        return self._drain()

    def end(self, eye: Eye) -> list[Pair[T]]:
        """No more frames will come from `eye`."""
        self._ended.add(eye)
        return self._drain()

    def finish(self) -> list[Pair[T]]:
        pairs = self.end("left") + self.end("right")
        self._done = True
        for eye, queue in self._queues.items():
            self.report.after[eye] += len(queue)
            queue.clear()
        return pairs

    def _start(self) -> bool:
        if self._t_next is not None:
            return True
        left, right = self._queues["left"], self._queues["right"]
        if not right:
            return False
        first_right = right[0][0]
        while left and left[0][0] < first_right - self.period_s / 2:
            left.popleft()
            self.report.before["left"] += 1
        if not left:
            return False
        start = left[0][0]
        while right and right[0][0] < start - self.period_s / 2:
            right.popleft()
            self.report.before["right"] += 1
        self._t_next = start
        return bool(right)

    def _ready(self, eye: str, edge: float) -> bool:
        return eye in self._ended or self._last_t.get(eye, -float("inf")) >= edge

    def _drain(self) -> list[Pair[T]]:
        out: list[Pair[T]] = []
        while not self._done and self._start() and self._t_next is not None:
            t, half = self._t_next, self.period_s / 2
            if not (self._ready("left", t + half) and self._ready("right", t + half)):
                break
            windows: dict[str, list[tuple[float, int, T]]] = {}
            for eye, queue in self._queues.items():
                windows[eye] = []
                while queue and queue[0][0] < t + half:
                    windows[eye].append(queue.popleft())
            chosen = {eye: min(window, key=lambda f: abs(f[0] - t), default=None) for eye, window in windows.items()}
            missing = [eye for eye, frame in chosen.items() if frame is None]
            if any(eye in self._ended and not self._queues[eye] for eye in missing):
                self._done = True  # an eye has stopped: the recording ends at the last pair both had
                for eye, window in windows.items():
                    self.report.after[eye] += len(window)
                break
            for eye, window in windows.items():
                for seen in window:
                    if seen is not chosen[eye]:
                        self.report.duplicates.append(Duplicate(eye=eye, frame=seen[1], t_s=seen[0], pair=self._index))  # type: ignore[arg-type]
            if any(eye not in self._previous for eye in missing):  # nothing to repeat yet: start one period later
                for eye, frame in chosen.items():
                    self.report.before[eye] += frame is not None
                self._t_next = t + self.period_s
                continue
            out.append(self._emit(t, chosen))
        return out

    def _emit(self, t: float, chosen: dict[str, tuple[float, int, T] | None]) -> Pair[T]:
        used: dict[str, tuple[int, T, bool]] = {}
        for eye, frame in chosen.items():
            if frame is None:
                self.report.drops.append(Drop(eye=eye, pair=self._index, t_s=t))  # type: ignore[arg-type]
                number, item = self._previous[eye]
                used[eye] = (number, item, True)
            else:
                self._previous[eye] = (frame[1], frame[2])
                used[eye] = (frame[1], frame[2], False)
        left, right = chosen["left"], chosen["right"]
        if left is not None and right is not None:
            self.report.max_skew_s = max(self.report.max_skew_s, abs(left[0] - right[0]))
        self._t_next = (left[0] if left is not None else t) + self.period_s
        pair = Pair(
            index=self._index, t_s=t, left=used["left"][1], right=used["right"][1], left_frame=used["left"][0],
            right_frame=used["right"][0], left_repeated=used["left"][2], right_repeated=used["right"][2],
        )  # fmt: skip
        self._index += 1
        self.report.pairs += 1
        return pair
