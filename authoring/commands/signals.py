"""A command's long work ended cleanly on a signal (Ctrl-C, SIGTERM) instead of abandoned midway.

    with stop_on_signals(signal.SIGINT, signal.SIGTERM) as stop:
        render(..., should_stop=stop.is_set)        # the work asks between its steps
    if stop.is_set(): ...stop.signal_name...        # 'SIGINT'

While the block runs, the signals set the event (and name the signal) rather than raise
`KeyboardInterrupt` wherever the main thread happens to be; the handlers before are put back on the
way out. Off the main thread (where Python cannot install handlers) the event is only set by hand.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["Stop", "stop_on_signals"]


class Stop(threading.Event):
    """An event set by a signal (or by hand); `signal_name` names the signal that set it."""

    def __init__(self) -> None:
        super().__init__()
        self.signal_name: str | None = None

    def received(self, signum: int, _frame: FrameType | None) -> None:
        self.signal_name = signal.Signals(signum).name
        self.set()


@contextmanager
def stop_on_signals(*signums: signal.Signals) -> Iterator[Stop]:
    """A `Stop` that `signums` set while the block runs (see the module docstring)."""
    stop = Stop()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = {signum: signal.signal(signum, stop.received) for signum in signums}
    try:
        yield stop
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
