"""The session log's faults, and the JSON sidecars that record them.

A disk that fills, or a log folder deleted mid-session, costs no trial and, within bounds, no row
(`presenter.service.rowfile`): rows are written whole or not at all; what the disk refuses waits in
memory (at most `rowfile.MAX_WAITING_BYTES` per file) and is written, in order, once the disk takes
it. Every delay, recovery and loss is a fault: a log line, one of `notices()` (the service publishes
them as `log` events) unless the trial's `Written` carries it, and a line in the events sidecar's
`log_faults` (rewritten atomically when the disk takes it). `account` turns one flush of a file into
its faults: the file made again (its folder was deleted: both sidecars are made again too), its
first refusal, and its recovery with the count of rows written late.
"""

from __future__ import annotations

import datetime as dt
import logging
import queue
import threading
from pathlib import Path

from presenter.service.log_rows import EVENT_COLUMNS, FLIP_COLUMNS, amount, sidecar_text
from presenter.service.rowfile import Flushed, RowFile
from protocol.toml_write import write_toml_atomic
from protocol.wire import LogLevel

__all__ = ["LogFaults"]

log = logging.getLogger(__name__)

_LEVELS = {"info": logging.INFO, "warning": logging.WARNING, "error": logging.ERROR}


class LogFaults:
    """The faults of one session and its two sidecars (see the module docstring); both writer threads
    report here."""

    def __init__(self, events_sidecar: Path, flips_sidecar: Path, extra: dict[str, object]) -> None:
        self.events_sidecar = events_sidecar
        self.flips_sidecar = flips_sidecar
        self._extra = extra
        self._faults: list[str] = []  # the sidecar's log_faults
        self._lock = threading.Lock()
        self._stale = False  # faults recorded that the sidecar on disk does not have yet
        self._behind: dict[Path, int] = {}  # per file that a flush left rows waiting in: rows written late
        self._notices: queue.SimpleQueue[tuple[LogLevel, str]] = queue.SimpleQueue()

    def fault(self, level: LogLevel, text: str, *, notify: bool = True) -> None:
        """Log a fault, record it for the sidecar and, unless `written()` carries it, for `notices()`."""
        stamp = dt.datetime.now().astimezone().isoformat(timespec="seconds")
        with self._lock:
            self._faults.append(f"{stamp} {level}: {text}")
            self._stale = True
        if notify:
            self.notice(level, text)
        else:
            log.log(_LEVELS.get(level, logging.INFO), "%s", text)

    def notice(self, level: LogLevel, text: str) -> None:
        """Log a line and hand it to the next `notices()` (not a fault: the sidecar does not get it)."""
        log.log(_LEVELS.get(level, logging.INFO), "%s", text)
        self._notices.put((level, text))

    def notices(self) -> list[tuple[LogLevel, str]]:
        """The notices since the last call (level, text; logged already), for `log` events."""
        found = []
        while not self._notices.empty():
            found.append(self._notices.get_nowait())
        return found

    def account(self, file: RowFile, flushed: Flushed, *, events: bool = False) -> None:
        """The faults one flush of `file` (`events`: the events.tsv) shows: the file made again, the
        first refusal, a recovery."""
        if flushed.recreated:
            self.fault("warning", f"session log: '{file.path}' was gone (its folder deleted or moved); made again "
                                  f"with the session's rows so far")  # fmt: skip
            if events:
                self._rewrite_sidecars()
        if flushed.error is not None:
            if file.path not in self._behind:
                self._behind[file.path] = flushed.late
                self.fault("warning", f"session log: '{file.path}' cannot be written now ({flushed.error}); its rows "
                                      f"wait in memory (at most {amount(file.max_waiting_bytes)}) and are written, "
                                      f"in order, when the disk takes them")  # fmt: skip
            else:
                self._behind[file.path] += flushed.late
        elif file.path in self._behind:
            late = self._behind.pop(file.path) + flushed.late
            lost = f"{file.lost_rows} row(s) of it lost" if file.lost_rows else "none of it lost"
            self.fault("info", f"session log: '{file.path}' is written again: {late} delayed row(s) are on disk "
                               f"now; {lost} so far")  # fmt: skip

    def _rewrite_sidecars(self) -> None:
        """Both sidecars again (after the folder was made again); a failure is one more fault."""
        try:
            write_toml_atomic(self.flips_sidecar, sidecar_text(FLIP_COLUMNS, self._extra, []))
        except OSError as exc:
            self.fault("warning", f"session log: '{self.flips_sidecar}' could not be made again: {exc}")
        with self._lock:
            self._stale = True

    def save_sidecar(self) -> bool:
        """The events sidecar with the faults so far, if it lacks some; False when it could not be written."""
        with self._lock:
            if not self._stale:
                return True
            try:
                write_toml_atomic(self.events_sidecar, sidecar_text(EVENT_COLUMNS, self._extra, self._faults))
            except OSError:
                return False  # the faults stay recorded; tried again after the next write
            self._stale = False
            return True
