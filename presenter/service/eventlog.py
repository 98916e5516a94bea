"""The session log: a BIDS-style `events.tsv` (one row per trial) and `flips.tsv` (one row per flip of
a trial) written by a writer thread.

    log = EventLog.open(Path("logs"), t_origin=clock.now(), rig="offscreen", refresh_hz=60.0)
    log.trial(trial_end, stim_file="grasp-01.mkv")   # from the frame loop: a queue put, nothing else
    for done in log.written():                        # from the frame loop: rows on disk since last asked
        publish(done.end)                             # only now is the trial.end published (done.delayed:
                                                      # why its row is not on disk yet)
    for level, text in log.notices():                 # from the frame loop: the log's own faults, worded
        publish_log(level, text)
    log.tag_sample(sample)                            # --verify-tags: decoded in a thread of its own
    log.close()                                       # writes what waits, closes the files; never raises

Files, in the log folder, for session `ses-YYYYmmddTHHMMSS` (the wall-clock start; a session of that
name in the folder already, such as a restart within the same second, gets the BIDS run entity:
`ses-..._run-2`, `_run-3`, ..., so no session's files are ever overwritten or refused): events.tsv
and flips.tsv (`presenter report` plots them) with their JSON sidecars, clock.tsv (the clock offsets
the session knows: a controller's estimate sent with `time`, and the LSL clock's with serve --lsl, so
its times can be aligned), whose columns and rows are `presenter.service.log_rows`'s, and with
--verify-tags `<session>_tags.tsv`, what each displayed eye showed (`presenter.service.readback`).

What a controller was told is on disk: each trial's row is written and fsynced by the writer thread
before `written()` hands its `TrialEnd` back to the loop, which publishes `trial.end` only then (a
refresh or two after the trial's last flip). A presenter killed at any moment has therefore logged
every trial whose end a controller has seen, unless `written()` said otherwise. The trial's flips are
written right after its row (so a long trial's 36,000 flips never delay its `trial.end`), fsynced at
each trial end. The frame loop only queues trial ends; rows are formatted and written by the writer
thread. Tag samples are decoded by a second thread, so a trial's row never waits behind them.

A disk that fills, or a log folder deleted mid-session, costs no trial and, within bounds, no row
(`presenter.service.log_faults` says how each delay, recovery and loss is reported): what the disk
refuses is written at the next trial or within `RETRY_S`, once the disk takes it; a trial whose row
waits still has its `trial.end` published, with `Written.delayed` saying that its row is not on disk
yet. A deleted folder is made again at the next write, with everything the session wrote so far.
Rows still waiting at `close` are lost and counted; `close` never raises; `lost_rows` is the
session's total.
"""

from __future__ import annotations

import datetime as dt
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from presenter.core import TrialEnd
from presenter.service.errors import ServiceError
from presenter.service.log_faults import LogFaults
from presenter.service.log_rows import (
    CLOCK_COLUMNS,
    EVENT_COLUMNS,
    FLIP_COLUMNS,
    ClockOffset,
    amount,
    clock_row,
    flip_rows,
    header,
    sidecar_text,
    trial_row,
)
from presenter.service.readback import TAG_COLUMNS, TagSample, read_tags
from presenter.service.rowfile import MAX_WAITING_BYTES, SYSTEM_DISK, Disk, RowFile
from presenter.service.tsv import cell
from protocol.toml_write import write_toml_atomic
from protocol.wire import LogLevel

__all__ = ["RETRY_S", "SOFTWARE", "EventLog", "Written"]

_Item = TypeVar("_Item")

SOFTWARE = "mirrorstim presenter 0.1.0"  # what `hello` answers and the session's sidecar records
RETRY_S = 1.0  # while rows wait for the disk: how often the writer tries again without a new trial

MAX_RUNS = 999  # sessions of one name in one folder


def _new_session(folder: Path, base: str, disk: Disk, bound: int) -> tuple[str, RowFile]:
    """The first of `base`, `base_run-2`, ... whose events.tsv did not exist, created with its header
    (atomically: two presenters starting at once into one folder get different runs)."""
    for run in range(1, MAX_RUNS + 1):
        session = base if run == 1 else f"{base}_run-{run}"
        try:
            return session, RowFile.create(
                folder / f"{session}_events.tsv", header=header(EVENT_COLUMNS), disk=disk, max_waiting_bytes=bound
            )
        except FileExistsError:
            continue
    raise FileExistsError(f"sessions '{base}' to '{base}_run-{MAX_RUNS}' all exist")


def _missing_folders(folder: Path) -> list[Path]:
    """`folder` and those of its parents that do not exist, innermost first (what mkdir would make)."""
    missing = []
    for candidate in (folder, *folder.parents):
        if candidate.exists():
            break
        missing.append(candidate)
    return missing


@dataclass(frozen=True, slots=True)
class _TrialItem:
    end: TrialEnd
    stim_file: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Written:
    """A trial whose row is on disk (`delayed` None), or waits in memory or was lost (`delayed` says
    which and why, in words for a `log` event)."""

    end: TrialEnd
    delayed: str | None = None
    level: LogLevel = "warning"  # of the `log` event for `delayed`: error when the row is lost


class EventLog:
    """The writer threads and their files (see the module docstring)."""

    def __init__(
        self,
        events: RowFile,
        flips: RowFile,
        tags: RowFile | None,
        *,
        clock: RowFile,
        t_origin: float,
        sidecar_extra: dict[str, object],
    ) -> None:
        self._events = events
        self._flips = flips
        self._tags = tags
        self._clock = clock
        self._t_origin = t_origin
        self._faults = LogFaults(events.path.with_suffix(".json"), flips.path.with_suffix(".json"), sidecar_extra)
        self._rows: queue.SimpleQueue[_TrialItem | ClockOffset | None] = queue.SimpleQueue()
        self._samples: queue.SimpleQueue[TagSample | None] = queue.SimpleQueue()
        self._written: queue.SimpleQueue[Written] = queue.SimpleQueue()
        self._pending = 0  # trials queued and not yet handed back by written() (frame-loop side only)
        self._threads = [
            threading.Thread(target=_drain, args=(self._rows, self._write_row, self._retry_trials),
                             name="event-log", daemon=True),
            threading.Thread(target=_drain, args=(self._samples, self._write_tags, self._retry_tags),
                             name="tag-log", daemon=True),
        ]  # fmt: skip
        self._closed = False
        for thread in self._threads:
            thread.start()

    @classmethod
    def open(
        cls,
        folder: Path,
        *,
        t_origin: float,
        rig: str,
        refresh_hz: float,
        tags: bool = False,
        session: str | None = None,
        catalog: Path | None = None,
        disk: Disk = SYSTEM_DISK,
        max_waiting_bytes: int = MAX_WAITING_BYTES,
    ) -> EventLog:
        """Create the session's files in `folder` (created); ServiceError, with nothing left behind
        (no file, no folder this call made), when that is impossible."""
        base = session or dt.datetime.now().strftime("ses-%Y%m%dT%H%M%S")
        extra: dict[str, object] = {
            "t_origin_s": {"Description": "presenter clock (s) that onset counts from", "Value": t_origin},
            "session_start": {
                "Description": "the wall-clock time (local, ISO 8601) at t_origin_s",
                "Value": dt.datetime.now().astimezone().isoformat(),
            },
            "rig": {"Description": "the display rig", "Value": rig},
            "refresh_hz": {"Description": "display refresh rate", "Value": refresh_hz},
            "software": {"Description": "the presenter that wrote the session", "Value": SOFTWARE},
            "catalog": {
                "Description": "the catalog folder that stim_file is relative to",
                "Value": None if catalog is None else str(catalog.resolve()),
            },
        }
        made = _missing_folders(folder)
        files: list[RowFile] = []
        sidecars: list[Path] = []
        try:
            folder.mkdir(parents=True, exist_ok=True)
            session, events = _new_session(folder, base, disk, max_waiting_bytes)
            files.append(events)
            for path, columns in ((events.path, EVENT_COLUMNS), (folder / f"{session}_flips.tsv", FLIP_COLUMNS)):
                sidecar = path.with_suffix(".json")
                sidecars.append(sidecar)
                write_toml_atomic(sidecar, sidecar_text(columns, extra, []))

            def create(suffix: str, columns: tuple[str, ...] | dict[str, str]) -> RowFile:
                made = RowFile.create(folder / f"{session}_{suffix}.tsv", header=header(columns), disk=disk,
                                      max_waiting_bytes=max_waiting_bytes)  # fmt: skip
                files.append(made)
                return made

            flips, clock = create("flips", FLIP_COLUMNS), create("clock", CLOCK_COLUMNS)
            tag_file = create("tags", TAG_COLUMNS) if tags else None
        except OSError as exc:
            for made_file in files:
                made_file.close()
                made_file.path.unlink(missing_ok=True)
            for sidecar in sidecars:
                sidecar.unlink(missing_ok=True)
            for empty in made:  # innermost first; one that is not empty stays
                try:
                    empty.rmdir()
                except OSError:
                    break
            raise ServiceError(f"--log-dir '{folder}': cannot write the session log (nothing was left there): "
                               f"{exc}") from exc  # fmt: skip
        return cls(events, flips, tag_file, clock=clock, t_origin=t_origin, sidecar_extra=extra)

    @property
    def session(self) -> str:
        """The session's name, as its files start (`ses-20261217T101010`, or with `_run-2` ...)."""
        return self.events_path.name.removesuffix("_events.tsv")

    @property
    def events_path(self) -> Path:
        return self._events.path

    @property
    def flips_path(self) -> Path:
        return self._flips.path

    @property
    def clock_path(self) -> Path:
        return self._clock.path

    @property
    def tags_path(self) -> Path | None:
        return self._tags.path if self._tags is not None else None

    @property
    def sidecar_path(self) -> Path:
        return self._events.path.with_suffix(".json")

    @property
    def paths(self) -> tuple[Path, ...]:
        """events.tsv, its sidecar, and tags.tsv when the session has one."""
        return (self.events_path, self.sidecar_path) + ((self._tags.path,) if self._tags is not None else ())

    @property
    def pending(self) -> int:
        """Trials queued whose rows `written()` has not handed back yet."""
        return self._pending

    @property
    def lost_rows(self) -> int:
        """Rows of all the session's files that were never written (final once `close` returned)."""
        return sum(file.lost_rows for file in self._files())

    def trial(self, end: TrialEnd, *, stim_file: str) -> None:
        """Queue one finished trial (from the frame loop: never blocks); `written()` hands it back."""
        self._pending += 1
        self._rows.put(_TrialItem(end, stim_file))

    def written(self) -> list[Written]:
        """The trials whose rows were written (or wait, or were lost) since the last call, in order;
        never blocks."""
        done = []
        while True:
            try:
                done.append(self._written.get_nowait())
            except queue.Empty:
                break
        self._pending -= len(done)
        return done

    def notices(self) -> list[tuple[LogLevel, str]]:
        """The log's faults since the last call (level, text; logged already), for `log` events."""
        return self._faults.notices()

    def clock_offset(self, offset: ClockOffset) -> None:
        """Queue a row of clock.tsv (from the frame loop: never blocks)."""
        self._rows.put(offset)

    def tag_sample(self, sample: TagSample) -> None:
        """Queue a read-back refresh for tag decoding (ignored when the log has no tags file)."""
        if self._tags is not None:
            self._samples.put(sample)

    def close(self) -> None:
        """Write what is queued, then close the files (idempotent; never raises): rows the disk still
        refuses are counted lost and said so. `written()` and `notices()` still have the last ones."""
        if self._closed:
            return
        self._closed = True
        self._rows.put(None)
        self._samples.put(None)
        for thread in self._threads:
            thread.join()
        for file in self._files():
            flushed = file.close()
            self._faults.account(file, flushed, events=file is self._events)
            if flushed.error is not None and flushed.waiting:
                self._faults.fault("error", f"session log: at shutdown '{file.path}' still could not be written "
                                            f"({flushed.error}): its {flushed.waiting} waiting row(s) are lost")  # fmt: skip
        lost = self.lost_rows
        if lost:
            counts = ", ".join(f"{file.path.name} {file.lost_rows}" for file in self._files() if file.lost_rows)
            self._faults.fault("error", f"session log: {lost} row(s) of this session were never written ({counts})")
        if not self._faults.save_sidecar():
            self._faults.notice("error", f"session log: the faults above are not in '{self.sidecar_path}': it could not "
                                         "be written either")  # fmt: skip

    # --- the writer threads -----------------------------------------------------------------------

    def _files(self) -> tuple[RowFile, ...]:
        return (self._events, self._flips, self._clock) + ((self._tags,) if self._tags is not None else ())

    def _write_row(self, item: _TrialItem | ClockOffset) -> bool:
        if isinstance(item, _TrialItem):
            return self._write_trial(item)
        clock = self._clock
        if not clock.add(clock_row(item, self._t_origin), count=1):
            self._faults.fault("error", f"a clock offset row of {clock.path.name} is lost: "
                                        f"{amount(clock.max_waiting_bytes)} of rows already wait in memory for the disk")  # fmt: skip
        return self._retry_trials()

    def _write_trial(self, item: _TrialItem) -> bool:
        """The trial's row (handed back by `written()` once tried), then its flips; True: rows wait."""
        trial_id = item.end.trial_id
        events = self._events
        kept = events.add(trial_row(item.end, item.stim_file, self._t_origin), count=1)
        flushed = events.flush()
        self._faults.account(events, flushed, events=True)
        if not kept:
            text = (f"trial {trial_id!r}: its {events.path.name} row is lost: {amount(events.max_waiting_bytes)} "
                    "of rows already wait in memory for the disk")  # fmt: skip
            self._faults.fault("error", text, notify=False)
            self._written.put(Written(end=item.end, delayed=text, level="error"))
        elif flushed.error is not None:
            text = (f"trial {trial_id!r}: its {events.path.name} row is not on disk yet ({flushed.error}); it waits "
                    f"in memory ({flushed.waiting} row(s) in all) and is written when the disk takes it")  # fmt: skip
            self._faults.fault("warning", text, notify=False)
            self._written.put(Written(end=item.end, delayed=text))
        else:
            self._written.put(Written(end=item.end))
        flips = self._flips
        data, count = flip_rows(item.end.log, self._t_origin)
        if count and not flips.add(data, count=count):
            self._faults.fault("error", f"trial {trial_id!r}: its {count} row(s) of {flips.path.name} are lost: "
                                        f"{amount(flips.max_waiting_bytes)} of rows already wait in memory for the disk")  # fmt: skip
        self._faults.account(flips, flips.flush())
        self._faults.save_sidecar()
        return bool(events.waiting_rows or flips.waiting_rows)

    def _retry_trials(self) -> bool:
        for file in (self._events, self._flips, self._clock):
            self._faults.account(file, file.flush(), events=file is self._events)
        self._faults.save_sidecar()
        return bool(self._events.waiting_rows or self._flips.waiting_rows or self._clock.waiting_rows)

    def _write_tags(self, sample: TagSample) -> bool:
        if self._tags is None:
            return False
        rows = ["\t".join(cell(value) for value in reading.row()) + "\n" for reading in read_tags(sample)]
        if rows and not self._tags.add("".join(rows).encode("utf-8"), count=len(rows)):
            self._faults.fault("error", f"vsync {sample.vsync}: {len(rows)} row(s) of {self._tags.path.name} are lost: "
                                        f"{amount(self._tags.max_waiting_bytes)} of rows already wait in memory for the disk")  # fmt: skip
        return self._retry_tags()

    def _retry_tags(self) -> bool:
        if self._tags is None:
            return False
        self._faults.account(self._tags, self._tags.flush())
        self._faults.save_sidecar()
        return bool(self._tags.waiting_rows)


def _drain(items: queue.SimpleQueue[_Item | None], handle: Callable[[_Item], bool], retry: Callable[[], bool]) -> None:
    """Hand each item to `handle` until None; while rows wait for the disk (`handle` or `retry` said
    so), `retry` every RETRY_S without a new item."""
    waiting = False
    while True:
        try:
            item = items.get(timeout=RETRY_S) if waiting else items.get()
        except queue.Empty:
            waiting = retry()
            continue
        if item is None:
            return
        waiting = handle(item)
