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
`ses-..._run-2`, `_run-3`, ..., so no session's files are ever overwritten or refused):

    <session>_events.tsv    onset duration trial_type stim_file trial_id missed_refreshes, then extras
    <session>_events.json   the BIDS sidecar: what each column means, the session's time origin, and
                            `log_faults`: a line for every delay or loss of the session's rows
    <session>_flips.tsv     every flip of every trial: trial_id position frame loop vsync planned_vsync
                            t_flip onset interval missed photodiode (`presenter report` plots it)
    <session>_flips.json    its sidecar
    <session>_clock.tsv     the clock offsets the session knows: a controller's estimate sent with `time`
                            (`offset`), and the LSL clock's (serve --lsl), so its times can be aligned
    <session>_tags.tsv      with --verify-tags: what each displayed eye showed (presenter.service.readback)

`onset` is seconds from the session's time origin (`t_origin`, presenter clock, in the sidecar) to
the trial's first flip; `t_onset` etc. are the raw presenter-clock times. A trial stopped before its
onset has `onset` at its target time, `duration` 0 and `onset_vsync` n/a.

What a controller was told is on disk: each trial's row is written and fsynced by the writer thread
before `written()` hands its `TrialEnd` back to the loop, which publishes `trial.end` only then (a
refresh or two after the trial's last flip). A presenter killed at any moment has therefore logged
every trial whose end a controller has seen, unless `written()` said otherwise. The trial's flips are
written right after its row (so a long trial's 36,000 flips never delay its `trial.end`), fsynced at
each trial end. The frame loop only queues trial ends; rows are formatted and written by the writer
thread. Text cells are escaped (`presenter.service.tsv`): ids and messages can neither break rows or
columns nor reach a spreadsheet as formulas. Tag samples are decoded by a second thread, so a
trial's row never waits behind them.

A disk that fills, or a log folder deleted mid-session, costs no trial and, within bounds, no row
(`presenter.service.rowfile`): rows are written whole or not at all; what the disk refuses waits in
memory (at most `rowfile.MAX_WAITING_BYTES` per file) and is written, in order, at the next trial or within
`RETRY_S`, once the disk takes it; a trial whose row waits still has its `trial.end` published, with
`Written.delayed` saying that its row is not on disk yet. A deleted folder is made again at the next
write, with everything the session wrote so far. Every delay, recovery and loss is one of `notices()`
(the service publishes them as `log` events), a log line, and a line in the sidecar's `log_faults`
(rewritten atomically when the disk takes it): the first refusal of each file, the delayed rows
written later, rows lost past the bound, rows still waiting at `close` (lost, counted). `close`
never raises; `lost_rows` is the session's total.
"""

from __future__ import annotations

import datetime as dt
import json
import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, TypeVar

from presenter.core import TrialEnd, TrialLog
from presenter.service.errors import ServiceError
from presenter.service.readback import TAG_COLUMNS, TagSample, read_tags
from presenter.service.rowfile import MAX_WAITING_BYTES, SYSTEM_DISK, Disk, Flushed, RowFile
from presenter.service.tsv import cell
from protocol.messages import LogLevel
from protocol.util.atomic_files import write_atomic

__all__ = [
    "CLOCK_COLUMNS",
    "SOFTWARE",
    "EVENT_COLUMNS",
    "FLIP_COLUMNS",
    "RETRY_S",
    "ClockOffset",
    "EventLog",
    "Written",
]

log = logging.getLogger(__name__)

_Item = TypeVar("_Item")

SOFTWARE = "mirrorstim presenter 0.1.0"  # what `hello` answers and the session's sidecar records
RETRY_S = 1.0  # while rows wait for the disk: how often the writer tries again without a new trial
_LEVELS = {"info": logging.INFO, "warning": logging.WARNING, "error": logging.ERROR}

MAX_RUNS = 999  # sessions of one name in one folder

EVENT_COLUMNS: dict[str, str] = {
    "onset": "seconds from the session's time origin (t_origin_s) to the trial's first flip",
    "duration": "seconds from the first flip to the first flip without the trial's frames",
    "trial_type": "the stimulus id",
    "stim_file": "the stimulus media file(s), relative to the catalog folder",
    "trial_id": "the controller's trial id (as text cells are: tab, line breaks, backslash and control or format "
    "characters as backslash escapes, and a cell starting with = + - @ or ' has a ' put before it)",
    "missed_refreshes": "display refreshes missed during the trial",
    "t_onset": "presenter clock (s) of the first flip",
    "t_receipt": "presenter clock (s) when the play command was read",
    "t_target": "presenter clock (s) the onset was scheduled for",
    "target_vsync": "vsync the onset was scheduled for",
    "onset_vsync": "vsync of the first flip",
    "end_vsync": "first vsync without the trial's frames",
    "frames_shown": "stimulus frames that reached the screen (all loops)",
    "start_frame": "first stimulus frame played (0-based)",
    "end_frame": "last stimulus frame played (inclusive)",
    "loops": "times the frames were played",
    "reason": "completed, or stopped (stop, blank or shutdown)",
    "controller": "who armed the trial: its hello name (its connection when it gave none; n/a: the presenter)",
    "start": "now (play without at: the first vsync after it was read) or at (play at a presenter time)",
    "at": "presenter clock (s) the controller asked the onset for (n/a when started now)",
    "fixation_dims": "times the fixation spot went dimmed during the trial (the flips' dimmed column)",
}


FLIP_COLUMNS: dict[str, str] = {
    "trial_id": "the controller's trial id (escaped as in events.tsv)",
    "position": "the frame's place in the played sequence, across loops (0: the trial's first frame)",
    "frame": "the stimulus frame on screen (0-based; both eyes show the same frame)",
    "loop": "0-based loop of the played frames",
    "vsync": "the display refresh this flip landed on",
    "planned_vsync": "the refresh the schedule had this image for (later: the flip was late)",
    "t_flip": "presenter clock (s) of the flip",
    "onset": "seconds from the session's time origin (t_origin_s in events.json) to the flip",
    "interval": "seconds since the trial's previous flip (n/a for its first)",
    "missed": "refreshes missed before this flip (for the first: since the refresh the onset was scheduled for)",
    "photodiode": "1 when the photodiode patch was lit on this flip, else 0",
    "dimmed": "1 when the fixation spot was shown dimmed on this flip, else 0",
}

CLOCK_COLUMNS: dict[str, str] = {
    "t_presenter": "presenter clock (s) when the offset was received (or measured)",
    "onset": "seconds from the session's time origin (t_origin_s in events.json)",
    "source": "controller (an estimate a controller sent with `time`) or lsl (the LSL clock, serve --lsl)",
    "controller": "the controller's hello name (its connection when it gave none; n/a for lsl)",
    "offset": "seconds to add to a presenter time to get the other clock's (controller or LSL), as measured",
    "uncertainty": "seconds the offset may be off by (half the best round trip; n/a when not given)",
}


def _amount(size: int) -> str:
    return f"{size >> 20} MiB" if size >= 1 << 20 else f"{size} bytes"


def _header(columns: tuple[str, ...] | dict[str, str]) -> bytes:
    return ("\t".join(columns) + "\n").encode("utf-8")


def _sidecar_text(columns: dict[str, str], extra: dict[str, object], faults: list[str]) -> str:
    description: dict[str, object] = {name: {"Description": text} for name, text in columns.items()}
    description.update(extra)
    if faults:
        description["log_faults"] = {
            "Description": "what went wrong with writing this session's rows (delays, losses, a deleted folder)",
            "Value": faults,
        }
    return json.dumps(description, indent=2) + "\n"


def _new_session(folder: Path, base: str, disk: Disk, bound: int) -> tuple[str, RowFile]:
    """The first of `base`, `base_run-2`, ... whose events.tsv did not exist, created with its header
    (atomically: two presenters starting at once into one folder get different runs)."""
    for run in range(1, MAX_RUNS + 1):
        session = base if run == 1 else f"{base}_run-{run}"
        try:
            return session, RowFile.create(
                folder / f"{session}_events.tsv", header=_header(EVENT_COLUMNS), disk=disk, max_waiting_bytes=bound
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
class ClockOffset:
    """Another clock against the presenter's: `t_other = t_presenter + offset_s` (a row of clock.tsv).

    A controller's own estimate is presenter minus controller (`t_presenter = t_local + offset`, as
    PROTOCOL.md's clock synchronisation has it): the log stores it negated, so every row reads the same way."""

    t_presenter: float
    source: Literal["controller", "lsl"]
    offset_s: float
    uncertainty_s: float | None = None
    controller: str = ""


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
        self._sidecar_extra = sidecar_extra
        self._rows: queue.SimpleQueue[_TrialItem | ClockOffset | None] = queue.SimpleQueue()
        self._samples: queue.SimpleQueue[TagSample | None] = queue.SimpleQueue()
        self._written: queue.SimpleQueue[Written] = queue.SimpleQueue()
        self._notices: queue.SimpleQueue[tuple[LogLevel, str]] = queue.SimpleQueue()
        self._pending = 0  # trials queued and not yet handed back by written() (frame-loop side only)
        self._faults: list[str] = []  # the sidecar's log_faults
        self._sidecar_lock = threading.Lock()  # both writer threads record faults
        self._sidecar_stale = False  # faults recorded that the sidecar on disk does not have yet
        self._behind: dict[Path, int] = {}  # per file that a flush left rows waiting in: rows written late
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
                write_atomic(sidecar, _sidecar_text(columns, extra, []))

            def create(suffix: str, columns: tuple[str, ...] | dict[str, str]) -> RowFile:
                made = RowFile.create(folder / f"{session}_{suffix}.tsv", header=_header(columns), disk=disk,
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
        found = []
        while not self._notices.empty():
            found.append(self._notices.get_nowait())
        return found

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
            self._account(file, flushed)
            if flushed.error is not None and flushed.waiting:
                self._fault("error", f"session log: at shutdown '{file.path}' still could not be written "
                                     f"({flushed.error}): its {flushed.waiting} waiting row(s) are lost")  # fmt: skip
        lost = self.lost_rows
        if lost:
            counts = ", ".join(f"{file.path.name} {file.lost_rows}" for file in self._files() if file.lost_rows)
            self._fault("error", f"session log: {lost} row(s) of this session were never written ({counts})")
        if not self._save_sidecar():
            self._notice("error", f"session log: the faults above are not in '{self.sidecar_path}': it could not "
                                  "be written either")  # fmt: skip

    # --- the writer threads -----------------------------------------------------------------------

    def _files(self) -> tuple[RowFile, ...]:
        return (self._events, self._flips, self._clock) + ((self._tags,) if self._tags is not None else ())

    def _write_row(self, item: _TrialItem | ClockOffset) -> bool:
        if isinstance(item, _TrialItem):
            return self._write_trial(item)
        clock = self._clock
        values = (item.t_presenter, item.t_presenter - self._t_origin, item.source, item.controller or "n/a",
                  item.offset_s, "n/a" if item.uncertainty_s is None else item.uncertainty_s)  # fmt: skip
        if not clock.add(("\t".join(cell(value) for value in values) + "\n").encode("utf-8"), count=1):
            self._fault("error", f"a clock offset row of {clock.path.name} is lost: "
                                 f"{_amount(clock.max_waiting_bytes)} of rows already wait in memory for the disk")  # fmt: skip
        return self._retry_trials()

    def _write_trial(self, item: _TrialItem) -> bool:
        """The trial's row (handed back by `written()` once tried), then its flips; True: rows wait."""
        trial_id = item.end.trial_id
        events = self._events
        row = ("\t".join(cell(value) for value in self._trial_row(item)) + "\n").encode("utf-8")
        kept = events.add(row, count=1)
        flushed = events.flush()
        self._account(events, flushed)
        if not kept:
            text = (f"trial {trial_id!r}: its {events.path.name} row is lost: {_amount(events.max_waiting_bytes)} "
                    "of rows already wait in memory for the disk")  # fmt: skip
            self._fault("error", text, notify=False)
            self._written.put(Written(end=item.end, delayed=text, level="error"))
        elif flushed.error is not None:
            text = (f"trial {trial_id!r}: its {events.path.name} row is not on disk yet ({flushed.error}); it waits "
                    f"in memory ({flushed.waiting} row(s) in all) and is written when the disk takes it")  # fmt: skip
            self._fault("warning", text, notify=False)
            self._written.put(Written(end=item.end, delayed=text))
        else:
            self._written.put(Written(end=item.end))
        flips = self._flips
        data, count = self._flip_rows(item.end.log)
        if count and not flips.add(data, count=count):
            self._fault("error", f"trial {trial_id!r}: its {count} row(s) of {flips.path.name} are lost: "
                                 f"{_amount(flips.max_waiting_bytes)} of rows already wait in memory for the disk")  # fmt: skip
        self._account(flips, flips.flush())
        self._save_sidecar()
        return bool(events.waiting_rows or flips.waiting_rows)

    def _retry_trials(self) -> bool:
        for file in (self._events, self._flips, self._clock):
            self._account(file, file.flush())
        self._save_sidecar()
        return bool(self._events.waiting_rows or self._flips.waiting_rows or self._clock.waiting_rows)

    def _flip_rows(self, trial: TrialLog) -> tuple[bytes, int]:
        """The trial's flips, one row each, as one chunk."""
        flips, origin = trial.flips, self._t_origin
        trial_id = cell(trial.trial_id)
        rows = []
        previous_vsync, previous_t = trial.target_vsync - 1, None
        for flip in flips:
            interval = "n/a" if previous_t is None else cell(flip.t_flip - previous_t)
            rows.append(
                f"{trial_id}\t{flip.position}\t{flip.frame}\t{flip.loop}\t{flip.vsync}\t{flip.planned_vsync}\t"
                f"{cell(flip.t_flip)}\t{cell(flip.t_flip - origin)}\t{interval}\t"
                f"{max(0, flip.vsync - previous_vsync - 1)}\t{int(flip.photodiode)}\t{int(flip.dimmed)}\n"
            )
            previous_vsync, previous_t = flip.vsync, flip.t_flip
        return "".join(rows).encode("utf-8"), len(rows)

    def _write_tags(self, sample: TagSample) -> bool:
        if self._tags is None:
            return False
        rows = ["\t".join(cell(value) for value in reading.row()) + "\n" for reading in read_tags(sample)]
        if rows and not self._tags.add("".join(rows).encode("utf-8"), count=len(rows)):
            self._fault("error", f"vsync {sample.vsync}: {len(rows)} row(s) of {self._tags.path.name} are lost: "
                                 f"{_amount(self._tags.max_waiting_bytes)} of rows already wait in memory for the disk")  # fmt: skip
        return self._retry_tags()

    def _retry_tags(self) -> bool:
        if self._tags is None:
            return False
        self._account(self._tags, self._tags.flush())
        self._save_sidecar()
        return bool(self._tags.waiting_rows)

    def _account(self, file: RowFile, flushed: Flushed) -> None:
        """The faults one flush of `file` shows: the file made again, the first refusal, a recovery."""
        if flushed.recreated:
            self._fault("warning", f"session log: '{file.path}' was gone (its folder deleted or moved); made again "
                                   f"with the session's rows so far")  # fmt: skip
            if file is self._events:
                self._rewrite_sidecars()
        if flushed.error is not None:
            if file.path not in self._behind:
                self._behind[file.path] = flushed.late
                self._fault("warning", f"session log: '{file.path}' cannot be written now ({flushed.error}); its rows "
                                       f"wait in memory (at most {_amount(file.max_waiting_bytes)}) and are written, "
                                       f"in order, when the disk takes them")  # fmt: skip
            else:
                self._behind[file.path] += flushed.late
        elif file.path in self._behind:
            late = self._behind.pop(file.path) + flushed.late
            lost = f"{file.lost_rows} row(s) of it lost" if file.lost_rows else "none of it lost"
            self._fault("info", f"session log: '{file.path}' is written again: {late} delayed row(s) are on disk "
                                f"now; {lost} so far")  # fmt: skip

    def _rewrite_sidecars(self) -> None:
        """Both sidecars again (after the folder was made again); a failure is one more fault."""
        try:
            write_atomic(self._flips.path.with_suffix(".json"), _sidecar_text(FLIP_COLUMNS, self._sidecar_extra, []))
        except OSError as exc:
            self._fault(
                "warning", f"session log: '{self._flips.path.with_suffix('.json')}' could not be made again: {exc}"
            )
        with self._sidecar_lock:
            self._sidecar_stale = True

    def _save_sidecar(self) -> bool:
        """The events sidecar with the faults so far, if it lacks some; False when it could not be written."""
        with self._sidecar_lock:
            if not self._sidecar_stale:
                return True
            try:
                write_atomic(self.sidecar_path, _sidecar_text(EVENT_COLUMNS, self._sidecar_extra, self._faults))
            except OSError:
                return False  # the faults stay recorded; tried again after the next write
            self._sidecar_stale = False
            return True

    def _fault(self, level: LogLevel, text: str, *, notify: bool = True) -> None:
        """Log a fault, record it for the sidecar and, unless `written()` carries it, for `notices()`."""
        stamp = dt.datetime.now().astimezone().isoformat(timespec="seconds")
        with self._sidecar_lock:
            self._faults.append(f"{stamp} {level}: {text}")
            self._sidecar_stale = True
        if notify:
            self._notice(level, text)
        else:
            log.log(_LEVELS.get(level, logging.INFO), "%s", text)

    def _notice(self, level: LogLevel, text: str) -> None:
        log.log(_LEVELS.get(level, logging.INFO), "%s", text)
        self._notices.put((level, text))

    def _trial_row(self, item: _TrialItem) -> tuple[object, ...]:
        trial = item.end.log
        t_onset = trial.t_onset if trial.t_onset is not None else trial.t_target
        dims = [flip.dimmed for flip in trial.flips]
        return (
            t_onset - self._t_origin,
            trial.duration_s,
            trial.stimulus_id,
            item.stim_file,
            trial.trial_id,
            trial.missed_refreshes,
            trial.t_onset,
            trial.t_received,
            trial.t_target,
            trial.target_vsync,
            trial.onset_vsync,
            trial.end_vsync,
            trial.frames_shown,
            trial.start_frame,
            trial.end_frame,
            trial.loops,
            trial.reason,
            trial.controller or "n/a",
            "now" if trial.at is None else "at",
            trial.at,
            sum(1 for before, now in zip((False, *dims), dims, strict=False) if now and not before),
        )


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
