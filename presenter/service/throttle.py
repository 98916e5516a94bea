"""How often a refusal that repeats is logged: the first of each kind at once, then at most one line
per `every_s` carrying the count since the last line, so that a flood gives a line a second, not a
line a request.

    throttle = Throttle(every_s=1.0)
    said = throttle.admit("bad_json from tcp://10.0.0.7:40112")   # None: counted, say nothing now
    if said is not None:
        log.warning("...: %d request(s)%s", said.count, said.since())

`flush()` hands back, once their second is over, the counts still unsaid (a flood that stopped), so
that the last of them is not lost; `flush(final=True)` all of them, at shutdown. Thread-safe: CURVE refusals come from ZeroMQ's authenticator thread
(`presenter.service.curve`), request refusals from the frame loop (`presenter.service.refusals`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["EVERY_S", "Said", "Throttle"]

EVERY_S = 1.0  # at most one line per kind in this time
MAX_KINDS = 4096  # kinds remembered (a flood of fresh keys or addresses forgets the oldest)


@dataclass(frozen=True, slots=True)
class Said:
    """What a line reports: `count` refusals of `kind`, over `span_s` since the last line (None: the first)."""

    kind: str
    count: int
    span_s: float | None

    def since(self) -> str:
        """' in the last 1.1 s', or '' for a kind's first line."""
        return "" if self.span_s is None else f" in the last {self.span_s:.1f} s"


class Throttle:
    """Counts refusals per kind and says when one should be logged (see the module docstring)."""

    def __init__(self, *, every_s: float = EVERY_S, now: Callable[[], float] = time.monotonic) -> None:
        self._every_s = every_s
        self._now = now
        self._lock = threading.Lock()
        self._last: dict[str, float] = {}  # kind -> when its last line was said
        self._unsaid: dict[str, int] = {}  # kind -> refusals since that line
        self._waiting: set[str] = set()  # kinds with refusals unsaid
        self.total = 0

    def admit(self, kind: str) -> Said | None:
        """One refusal of `kind`: what to log now, or None when it is only counted."""
        now = self._now()
        with self._lock:
            self.total += 1
            count = self._unsaid.get(kind, 0) + 1
            last = self._last.get(kind)
            if last is not None and now - last < self._every_s:
                self._unsaid[kind] = count
                self._waiting.add(kind)
                return None
            self._last[kind], self._unsaid[kind] = now, 0
            self._waiting.discard(kind)
            if len(self._last) > MAX_KINDS:
                oldest = min(self._last, key=self._last.__getitem__)
                del self._last[oldest], self._unsaid[oldest]
                self._waiting.discard(oldest)
        return Said(kind, count, None if last is None else now - last)

    def flush(self, *, final: bool = False) -> list[Said]:
        """The counts unsaid whose second is over, or all of them when `final` (at shutdown); cheap
        when there are none: the frame loop asks each refresh."""
        if not self._waiting:
            return []
        now = self._now()
        said = []
        with self._lock:
            for kind in list(self._waiting):
                last = self._last[kind]
                if final or now - last >= self._every_s:
                    said.append(Said(kind, self._unsaid[kind], now - last))
                    self._last[kind], self._unsaid[kind] = now, 0
                    self._waiting.discard(kind)
        return said
