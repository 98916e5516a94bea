"""Python's garbage collector under the frame loop's control, so that it never pauses a trial.

A full (generation 2) collection walks every tracked object: with a GL stack imported and a long
trial's frame log alive that is tens of thousands of objects and tens of milliseconds, a missed
refresh whenever CPython decides to run one. While the service runs:

- everything alive at start (modules, the catalog, the GL objects) is frozen into the permanent
  generation (`gc.freeze`), so no collection walks it again;
- automatic collection is off; right after each swap (when the loop has the most time) the young
  generations are collected as CPython would (when their counts pass the usual thresholds), which
  takes microseconds;
- a full collection runs only between trials (nothing playing, nothing loading) and at most every
  `full_every_s` seconds.

`stop()` gives the collector back as it was.
"""

from __future__ import annotations

import gc

__all__ = ["Collector"]


class Collector:
    def __init__(self, *, full_every_s: float = 10.0) -> None:
        self.full_every_s = full_every_s
        self._was_enabled = gc.isenabled()
        self._last_full: float | None = None
        self.full_collections = 0

    def start(self) -> None:
        gc.collect()
        gc.freeze()
        gc.disable()

    def after_swap(self, *, now: float, quiet: bool) -> None:
        """Collect what is due: young generations always, everything only when `quiet`."""
        young, middle, _ = gc.get_count()
        threshold0, threshold1, _ = gc.get_threshold()
        if quiet and (self._last_full is None or now - self._last_full >= self.full_every_s):
            gc.collect(2)
            self._last_full = now
            self.full_collections += 1
        elif middle >= threshold1:
            gc.collect(1)
        elif young >= threshold0:
            gc.collect(0)

    def stop(self) -> None:
        gc.unfreeze()
        if self._was_enabled:
            gc.enable()
