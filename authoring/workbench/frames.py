"""Stereo frames for the viewer: decoded ahead of the frame shown, kept in memory within a budget.

A `FrameCache` owns one decoding thread. `show(frame)` tells it which frame the viewer shows; the
thread decodes (through `StereoMovie.pairs`) from there on, up to `ahead` frames past it, skipping
what it already holds, and evicts the pairs farthest from the shown frame once `budget_bytes` is
reached. `get(frame)` answers at once (a pair, or None while it is being decoded), so scrubbing never
blocks the window; `wait(frame)` blocks until the pair is there (scripted sessions and tests, which
must not depend on how fast the machine decodes). The movie reader decodes from the start of the
file to reach a frame, so a jump backwards restarts decoding from frame 0: the cache keeps the pairs
around the frames shown, which makes scrubbing back and forth over a take immediate once seen.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Generator

import numpy as np
from numpy.typing import NDArray

from authoring.errors import MovieError
from authoring.media import StereoMovie

__all__ = ["DEFAULT_AHEAD", "DEFAULT_BUDGET_BYTES", "FrameCache", "Pair"]

logger = logging.getLogger(__name__)

Pair = tuple[NDArray[np.uint8], NDArray[np.uint8]]
DEFAULT_BUDGET_BYTES = 1 << 30
DEFAULT_AHEAD = 64
_REUSE_GAP = 16  # a wanted frame this close after the decoder's position is reached by decoding on


class FrameCache:
    """Pairs of `movie` around the shown frame (see the module docstring). Close it when done."""

    def __init__(
        self, movie: StereoMovie, *, budget_bytes: int = DEFAULT_BUDGET_BYTES, ahead: int = DEFAULT_AHEAD
    ) -> None:
        if budget_bytes <= 0 or ahead < 1:
            raise MovieError(f"frame cache: budget {budget_bytes} bytes, ahead {ahead}: expected both positive")
        self.movie = movie
        self.budget_bytes = budget_bytes
        self.frame_count = movie.info.frame_count
        width, height = movie.info.eye_size
        self._pair_bytes = 2 * width * height * 3
        self._capacity = max(1, budget_bytes // self._pair_bytes)
        self._ahead = min(ahead, self._capacity)
        self._pairs: dict[int, Pair] = {}
        self._shown = 0
        self._error: BaseException | None = None
        self._stop = False
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._run, name="workbench-frames", daemon=True)
        self._thread.start()

    def show(self, frame: int) -> None:
        """The viewer now shows `frame`: decode around it."""
        with self._cond:
            self._shown = min(max(0, frame), self.frame_count - 1)
            self._cond.notify_all()

    def get(self, frame: int) -> Pair | None:
        """The pair at `frame` if decoded (and the request to decode it otherwise)."""
        self.show(frame)
        with self._cond:
            self._raise()
            return self._pairs.get(frame)

    def wait(self, frame: int, timeout_s: float = 120.0) -> Pair:
        """The pair at `frame`, blocking until it is decoded (MovieError after `timeout_s`)."""
        self.show(frame)
        with self._cond:
            ready = self._cond.wait_for(
                lambda: frame in self._pairs or self._error is not None or self._stop, timeout_s
            )
            self._raise()
            if not ready or frame not in self._pairs:
                raise MovieError(f"{self.movie.where}: frame {frame} not decoded within {timeout_s:g} s")
            return self._pairs[frame]

    def ready(self, frame: int) -> bool:
        with self._cond:
            return frame in self._pairs

    @property
    def cached_frames(self) -> tuple[int, ...]:
        with self._cond:
            return tuple(sorted(self._pairs))

    def _raise(self) -> None:
        if self._error is not None:
            raise MovieError(f"{self.movie.where}: decoding for the viewer failed: {self._error}") from self._error

    def _wanted(self) -> int | None:
        last = min(self.frame_count - 1, self._shown + self._ahead)
        return next((f for f in range(self._shown, last + 1) if f not in self._pairs), None)

    def _evict(self) -> None:
        while len(self._pairs) > self._capacity:
            far = max(self._pairs, key=lambda f: (abs(f - self._shown), f))
            del self._pairs[far]

    def _run(self) -> None:
        decoder: Generator[Pair, None, None] | None = None
        position = -1
        try:
            while True:
                with self._cond:
                    want = self._wanted()
                    while want is None and not self._stop:
                        self._cond.wait()
                        want = self._wanted()
                    if self._stop or want is None:
                        return
                if decoder is None or not position <= want <= position + _REUSE_GAP:
                    if decoder is not None:
                        decoder.close()
                    decoder, position = self.movie.pairs(want), want
                pair = next(decoder)
                with self._cond:
                    self._pairs[position] = pair
                    self._evict()
                    self._cond.notify_all()
                position += 1
                if position >= self.frame_count:
                    decoder.close()
                    decoder = None
        except Exception as exc:  # handed to the viewer, which raises it where it asks for a frame
            logger.warning("%s: decoding for the viewer failed: %s", self.movie.where, exc)
            with self._cond:
                self._error = exc
                self._cond.notify_all()
        finally:
            if decoder is not None:
                decoder.close()

    def close(self) -> None:
        """Stop the decoding thread and drop the pairs."""
        with self._cond:
            self._stop = True
            self._cond.notify_all()
        self._thread.join(timeout=30.0)
        self.movie.close()
        self._pairs.clear()
