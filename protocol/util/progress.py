"""A progress line on stderr for long work (decode, render, encode): done / total, rate, time left.

    with Progress(total=500, label="verify grasp-01") as progress:
        for frame in frames:
            ...
            progress.update()

On a terminal the line is redrawn in place (carriage return) at most `redraw_s` apart; on anything
else (a log file, a pipe, a CI console) a full line is written every `interval_s`. Work that finishes
before the first redraw or line is due shows nothing, so quick runs and tests stay quiet. The clock is
passed in (`time.monotonic` by default), so a test drives it without sleeping. Only command-line code
makes a `Progress`; library functions take a plain callback (`on_frame`) that a command wires to it.

A line reads ``verify grasp-01: 120/500 frames (24%), 85.3 frames/s, 4 s left``. Its last line says
``done in 6 s``, or ``ended after 6 s`` where the work ended short of its total (an error or a stop
left the `with` block, or `close(ended=True)`).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import TextIO

__all__ = ["Progress", "format_seconds"]


def format_seconds(seconds: float) -> str:
    """'4 s', '2 min 05 s', '1 h 03 min': a duration for people, rounded up to whole seconds."""
    total = max(0, math.ceil(seconds))
    if total < 60:
        return f"{total} s"
    minutes, secs = divmod(total, 60)
    if minutes < 60:
        return f"{minutes} min {secs:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class Progress:
    """Reports `update` calls against `total` on `stream` (default stderr); see the module docstring.

    total: None when the amount of work is not known (the line then shows no share and no time left).
    tty: None asks the stream (`isatty()`); True redraws in place, False writes lines.
    """

    def __init__(
        self,
        total: int | None,
        label: str,
        *,
        unit: str = "frames",
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
        tty: bool | None = None,
        redraw_s: float = 0.2,
        interval_s: float = 5.0,
    ) -> None:
        if total is not None and total < 0:
            raise ValueError(f"Progress total = {total}: expected a count >= 0")
        if redraw_s <= 0 or interval_s <= 0:
            raise ValueError(f"Progress redraw_s = {redraw_s}, interval_s = {interval_s}: expected positive seconds")
        self.total = total
        self.label = label
        self.unit = unit
        self.done = 0
        self.note = ""  # what is being worked on now, shown at the end of the line
        self._stream = stream if stream is not None else sys.stderr
        self._clock = clock
        self._tty = self._stream.isatty() if tty is None else tty
        self._every_s = redraw_s if self._tty else interval_s
        self._start = clock()
        self._next = self._start + self._every_s
        self._shown = False
        self._width = 0
        self._closed = False
        self._ended = False  # closed short of the work's end (an error, a stop)

    def line(self) -> str:
        """The text of the progress line as it would be shown now."""
        elapsed = self._clock() - self._start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        total = self.total
        if total is None:
            parts = [f"{self.label}: {self.done} {self.unit}"]
        else:
            parts = [f"{self.label}: {self.done}/{total} {self.unit}"]
            if total:
                parts[0] += f" ({100 * min(self.done, total) // total}%)"
        if rate > 0:
            parts.append(f"{rate:.1f} {self.unit}/s")
            if self._ended:
                parts.append(f"ended after {format_seconds(elapsed)}")
            elif self._closed or (total is not None and self.done >= total):
                parts.append(f"done in {format_seconds(elapsed)}")
            elif total is not None:
                parts.append(f"{format_seconds((total - self.done) / rate)} left")
        if self.note and not self._closed:
            parts.append(self.note)
        return ", ".join(parts)

    def update(self, n: int = 1, *, note: str | None = None) -> None:
        """Count `n` more units done (0: only redraw when due); `note` replaces what the line ends with."""
        self.done += n
        if note is not None:
            self.note = note
        now = self._clock()
        if now >= self._next:
            self._show()
            self._next = now + self._every_s

    def close(self, *, ended: bool = False) -> None:
        """Show the final line if anything was shown, and end the terminal line (`ended`: the work
        ended short of its end, and the line says so). Idempotent."""
        if self._closed:
            return
        self._closed, self._ended = True, ended
        if self._shown:
            self._show()
            if self._tty:
                self._stream.write("\n")
                self._stream.flush()

    def _show(self) -> None:
        text = self.line()
        if self._tty:
            # pad with spaces so that a shorter line wipes the end of a longer one
            self._stream.write("\r" + text.ljust(self._width))
            self._width = max(self._width, len(text))
        else:
            self._stream.write(text + "\n")
        self._stream.flush()
        self._shown = True

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close(ended=exc_type is not None)
