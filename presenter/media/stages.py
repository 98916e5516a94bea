"""Where a preload's time goes: wall time, CPU time and page faults per stage, summed over threads.

    profile = StageProfile()
    decoder = open_stimulus(spec, profile=profile)   # decoding threads: decode, checksum, convert, queue
    preload(residency, decoder, profile=profile)      # the GL thread: wait, allocate, upload
    profile.totals()["upload"].minor_faults          # StageTotals per stage

Each thread keeps a `StageClock`: `lap(stage)` charges everything since its previous lap to `stage`,
read from the thread's own counters: `time.perf_counter`, `time.thread_time` (CPU seconds, exact; the
user / system split of `getrusage` is sampled at the kernel's tick, too coarse for laps of a few
microseconds) and `getrusage(RUSAGE_THREAD)`'s minor and major page faults. First-touch page faults
show as CPU time and faults in the stage that touched the memory (on llvmpipe: `allocate`, which
clears a new texture array).
Profiling is off (no clock, no system call) unless a `StageProfile` is passed in.
"""

from __future__ import annotations

import resource
import threading
import time
from dataclasses import dataclass

__all__ = ["STAGES", "StageClock", "StageProfile", "StageTotals"]

# decoding threads: decode (PyAV, and opening the file), checksum, convert (pixel format, planes, split),
# queue (waiting for room on the queue to the GL thread); the GL thread: wait (for a decoded frame),
# allocate (a texture array with its first frame), upload (the frame into its layer)
STAGES: tuple[str, ...] = ("decode", "checksum", "convert", "queue", "wait", "allocate", "upload")


@dataclass(slots=True, kw_only=True)
class StageTotals:
    """One stage's totals over every thread that ran it."""

    wall_s: float = 0.0
    cpu_s: float = 0.0
    minor_faults: int = 0
    major_faults: int = 0

    def add(self, other: StageTotals) -> None:
        self.wall_s += other.wall_s
        self.cpu_s += other.cpu_s
        self.minor_faults += other.minor_faults
        self.major_faults += other.major_faults


def _reading() -> tuple[float, float, int, int]:
    usage = resource.getrusage(resource.RUSAGE_THREAD)
    return time.perf_counter(), time.thread_time(), usage.ru_minflt, usage.ru_majflt


class StageClock:
    """The laps of one thread; `close` adds them to the profile (call it on the thread's way out).

    `StageClock(None)` is the clock of an unprofiled run: its laps do nothing.
    """

    def __init__(self, profile: StageProfile | None) -> None:
        self._profile = profile
        self._sums = {stage: [0.0, 0.0, 0, 0] for stage in STAGES}  # as `_reading`'s fields
        self._mark = _reading() if profile is not None else (0.0, 0.0, 0, 0)

    def lap(self, stage: str) -> None:
        """Charge the time and faults since the previous lap (or the clock's start) to `stage`."""
        if self._profile is None:
            return
        now = _reading()
        sums = self._sums[stage]
        for field, (new, old) in enumerate(zip(now, self._mark, strict=True)):
            sums[field] += new - old
        self._mark = now

    def close(self) -> None:
        if self._profile is not None:
            totals = {
                stage: StageTotals(wall_s=wall, cpu_s=cpu, minor_faults=int(minor), major_faults=int(major))
                for stage, (wall, cpu, minor, major) in self._sums.items()
            }
            self._profile.merge(totals)
        self._sums = {stage: [0.0, 0.0, 0, 0] for stage in STAGES}


class StageProfile:
    """Stage totals of one preload, merged from the clocks of its threads (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._totals = {stage: StageTotals() for stage in STAGES}

    def clock(self) -> StageClock:
        """A clock for the calling thread, started now."""
        return StageClock(self)

    def merge(self, totals: dict[str, StageTotals]) -> None:
        with self._lock:
            for stage, part in totals.items():
                self._totals[stage].add(part)

    def totals(self) -> dict[str, StageTotals]:
        """A copy of every stage's totals so far."""
        with self._lock:
            result = {stage: StageTotals() for stage in STAGES}
            for stage, part in self._totals.items():
                result[stage].add(part)
            return result
