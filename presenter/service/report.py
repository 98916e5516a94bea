"""A picture and a summary of a presenter session, from the files its session log wrote.

    sessions = find_sessions(Path("presenter-logs"))          # every <session>_events.tsv in the folder
    session = read_session(sessions[0])                         # its trials, flips and sidecar, checked
    summary = summarize(session)                                # trials, frames, missed, onset latency
    plot_session(session, Path("out/ses-..._report.png"))       # frame intervals, onsets, histogram

What `presenter report` prints and draws (the demo and `selftest` write it too). Per trial, the
*onset latency* is from the presenter reading `play` (`t_receipt`) to the first flip (`t_onset`), and
an onset is *late* when its first flip landed after the vsync it was scheduled for; a trial played
with `at` has the time until `at` in its latency, so the table also gives the onset error (first flip
minus the scheduled vsync's predicted time). Frame intervals are between a trial's consecutive flips;
a flip with missed refreshes before it is marked. Files that cannot be read, or that do not have the
columns the session log writes, are refused naming the file and the row.
"""

from __future__ import annotations

import csv
import datetime as dt
import json
import math
import os
import statistics
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from presenter.service.errors import ServiceError
from presenter.service.log_rows import CLOCK_COLUMNS, EVENT_COLUMNS, FLIP_COLUMNS

__all__ = ["Session", "SessionSummary", "find_sessions", "plot_session", "read_session", "summarize"]

MAX_ROWS = 20_000_000  # flips of one session read (92 hours at 60 Hz)
# Columns that sessions written before them lack: read when there, never required.
LATER_COLUMNS = frozenset({"controller", "start", "at", "fixation_dims", "dimmed"})


@dataclass(frozen=True, slots=True, kw_only=True)
class Session:
    """One session's log, read: per trial the events.tsv columns; per flip the flips.tsv columns."""

    name: str
    folder: Path
    rig: str
    refresh_hz: float
    trials: list[dict[str, str]]
    flip_trial: list[str]  # per flip: its trial id
    flip_onset: np.ndarray  # s from the session's origin
    flip_interval: np.ndarray  # s since the trial's previous flip (nan for a trial's first)
    flip_missed: np.ndarray  # refreshes missed before the flip
    notes: tuple[str, ...] = ()  # what the log says went wrong writing it, and damage left out here
    t_origin: float = 0.0  # presenter clock (s) that onsets count from
    start: dt.datetime | None = None  # the wall-clock time at t_origin (None before sidecars said)
    software: str = ""  # the presenter that wrote it ("" before sidecars said)
    catalog: Path | None = None  # the folder stim_file is relative to (None before sidecars said)
    flip_frame: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # stimulus frame shown
    flip_photodiode: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # patch lit
    flip_dimmed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # fixation spot dimmed
    clock: list[dict[str, str]] = field(default_factory=list)  # clock.tsv's rows (none before it existed)

    def trial_numbers(self, column: str) -> np.ndarray:
        """A numeric column of events.tsv, one value per trial (nan for n/a or a column it lacks)."""
        path = self.folder / f"{self.name}_events.tsv"
        return np.array(
            [_number(path, k + 2, column, row.get(column) or "n/a") for k, row in enumerate(self.trials)], dtype=float
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class SessionSummary:
    session: str
    trials: int
    frames_shown: int
    flips: int
    missed_refreshes: int
    late_onsets: int
    onset_latency_ms: tuple[float, float] | None  # median, max (play read to first flip), trials started "now"
    onset_error_ms: tuple[float, float] | None  # median, max |first flip - scheduled vsync's time|
    interval_ms: tuple[float, float] | None  # median, max frame interval
    notes: tuple[str, ...] = ()  # the session's own faults and the damage left out (Session.notes)

    def row(self) -> dict[str, object]:
        return {name: getattr(self, name) for name in self.__slots__}


def find_sessions(folder: Path) -> list[Path]:
    """The events.tsv of every session in `folder`, oldest name first; ServiceError when there is none."""
    if not folder.is_dir():
        raise ServiceError(f"log folder '{folder}': not a folder (expected the --log-dir of presenter serve)")
    found = sorted(folder.glob("*_events.tsv"))
    if not found:
        raise ServiceError(f"log folder '{folder}': no session in it (expected <session>_events.tsv files)")
    return found


def _rows(path: Path, columns: dict[str, str], limit: int, notes: list[str]) -> list[dict[str, str]]:
    """The file's rows. A last row cut short (a presenter killed mid-write, or a disk that filled before
    the session log wrote whole rows) is left out with a line in `notes`; a bad row before it is refused."""
    try:
        with path.open(encoding="utf-8", newline="") as handle:
            reader = csv.DictReader(handle, delimiter="\t", quoting=csv.QUOTE_NONE)
            missing = [name for name in columns if name not in (reader.fieldnames or ()) and name not in LATER_COLUMNS]
            if missing:
                raise ServiceError(f"'{path}': no column {', '.join(missing)} (is it a presenter session log?)")
            expected = len(reader.fieldnames or ())
            rows: list[dict[str, str]] = []
            damaged: tuple[int, str] | None = None  # (line, what is wrong) of a row cut short
            for row in reader:
                if damaged is not None:
                    raise ServiceError(f"'{path}' row {damaged[0]}: expected {expected} cells")
                if len(rows) >= limit:
                    raise ServiceError(f"'{path}': more than {limit} rows")
                if None in row or None in row.values():
                    cells = sum(
                        len(value) if isinstance(value, list) else 1 for value in row.values() if value is not None
                    )
                    damaged = reader.line_num, f"{cells} of {expected} cells"
                    continue
                rows.append(row)
            if damaged is None and rows and not _ends_whole(path):
                damaged = reader.line_num, "no line break at its end"
                rows.pop()
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ServiceError(f"'{path}': cannot be read: {exc}") from exc
    if damaged is not None:
        notes.append(f"'{path}' row {damaged[0]} (the last) is cut short ({damaged[1]}): left out")
    return rows


def _ends_whole(path: Path) -> bool:
    """The file ends with a line break (its last row was written whole)."""
    with path.open("rb") as handle:
        size = handle.seek(0, os.SEEK_END)
        if size == 0:
            return True
        handle.seek(size - 1)
        return handle.read(1) == b"\n"


def _number(path: Path, row: int, column: str, text: str) -> float:
    if text == "n/a":
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise ServiceError(f"'{path}' row {row}, column {column}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ServiceError(f"'{path}' row {row}, column {column}: {text!r} is not a finite number")
    return value


def read_session(events_path: Path) -> Session:
    """A session's events.tsv, flips.tsv (when present: sessions before it have none) and sidecar."""
    name = events_path.name.removesuffix("_events.tsv")
    folder = events_path.parent
    sidecar_path = folder / f"{name}_events.json"
    try:
        sidecar = json.loads(sidecar_path.read_text(encoding="utf-8"))
        refresh_hz = float(sidecar["refresh_hz"]["Value"])
        rig = str(sidecar["rig"]["Value"])
        t_origin = float(sidecar["t_origin_s"]["Value"])
        software = str(sidecar.get("software", {}).get("Value") or "")
        catalog = sidecar.get("catalog", {}).get("Value")
        stamp = sidecar.get("session_start", {}).get("Value")
        start = dt.datetime.fromisoformat(stamp) if isinstance(stamp, str) else None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ServiceError(f"'{sidecar_path}': cannot be read as the session's sidecar: {exc}") from exc
    if not (math.isfinite(refresh_hz) and refresh_hz > 0):
        raise ServiceError(f"'{sidecar_path}': refresh_hz = {refresh_hz!r}: expected a rate > 0")
    notes: list[str] = []
    recorded = sidecar.get("log_faults")
    faults = recorded.get("Value") if isinstance(recorded, dict) else None
    if isinstance(faults, list) and faults:
        notes.append(f"the session log recorded {len(faults)} fault(s) writing it (log_faults in '{sidecar_path}'); "
                     f"the last: {str(faults[-1])[:300]}")  # fmt: skip
    trials = _rows(events_path, EVENT_COLUMNS, MAX_ROWS, notes)
    flips_path = folder / f"{name}_flips.tsv"
    flips = _rows(flips_path, FLIP_COLUMNS, MAX_ROWS, notes) if flips_path.exists() else []
    onset = np.array([_number(flips_path, k + 2, "onset", r["onset"]) for k, r in enumerate(flips)], dtype=float)
    interval = np.array(
        [_number(flips_path, k + 2, "interval", r["interval"]) for k, r in enumerate(flips)], dtype=float
    )
    missed = np.array([_number(flips_path, k + 2, "missed", r["missed"]) for k, r in enumerate(flips)], dtype=float)
    frame = np.array([_number(flips_path, k + 2, "frame", r["frame"]) for k, r in enumerate(flips)], dtype=float)
    lit = np.array([r["photodiode"] == "1" for r in flips], dtype=bool)
    dimmed = np.array([r.get("dimmed") == "1" for r in flips], dtype=bool)
    clock_path = folder / f"{name}_clock.tsv"
    clock = _rows(clock_path, CLOCK_COLUMNS, MAX_ROWS, notes) if clock_path.exists() else []
    return Session(name=name, folder=folder, rig=rig, refresh_hz=refresh_hz, trials=trials,
                   flip_trial=[r["trial_id"] for r in flips], flip_onset=onset, flip_interval=interval,
                   flip_missed=np.nan_to_num(missed), notes=tuple(notes), t_origin=t_origin, software=software,
                   catalog=Path(catalog) if isinstance(catalog, str) else None,
                   flip_frame=np.nan_to_num(frame).astype(np.int64), flip_photodiode=lit, flip_dimmed=dimmed,
                   clock=clock, start=start)  # fmt: skip


@dataclass(frozen=True, slots=True)
class _Onset:
    latency_s: float  # play read -> first flip
    error_s: float  # first flip - the scheduled vsync's predicted time
    late: int  # refreshes after the scheduled vsync
    scheduled: bool  # played `at` a time more than a refresh and a half ahead


def _onsets(session: Session) -> list[_Onset]:
    """Per trial that started (events.tsv order)."""
    onsets = []
    path = session.folder / f"{session.name}_events.tsv"
    for k, row in enumerate(session.trials):
        if row["onset_vsync"] == "n/a":
            continue
        t_onset, t_receipt = (
            _number(path, k + 2, "t_onset", row["t_onset"]),
            _number(path, k + 2, "t_receipt", row["t_receipt"]),
        )
        t_target = _number(path, k + 2, "t_target", row["t_target"])
        late = _number(path, k + 2, "onset_vsync", row["onset_vsync"]) - _number(
            path, k + 2, "target_vsync", row["target_vsync"]
        )
        onsets.append(
            _Onset(t_onset - t_receipt, t_onset - t_target, int(late), t_target - t_receipt > 1.5 / session.refresh_hz)
        )
    return onsets


def _median_max(values: list[float] | np.ndarray, scale: float = 1e3) -> tuple[float, float] | None:
    values = [float(v) for v in values if not math.isnan(v)]
    if not values:
        return None
    return round(statistics.median(values) * scale, 3), round(max(values) * scale, 3)


def summarize(session: Session) -> SessionSummary:
    path = session.folder / f"{session.name}_events.tsv"
    onsets = _onsets(session)
    return SessionSummary(
        session=session.name,
        trials=len(session.trials),
        frames_shown=sum(
            int(_number(path, k + 2, "frames_shown", r["frames_shown"])) for k, r in enumerate(session.trials)
        ),
        flips=len(session.flip_trial),
        missed_refreshes=sum(
            int(_number(path, k + 2, "missed_refreshes", r["missed_refreshes"])) for k, r in enumerate(session.trials)
        ),
        late_onsets=sum(1 for onset in onsets if onset.late > 0),
        onset_latency_ms=_median_max([onset.latency_s for onset in onsets if not onset.scheduled]),
        onset_error_ms=_median_max([abs(onset.error_s) for onset in onsets]),
        interval_ms=_median_max(session.flip_interval),
        notes=session.notes,
    )


def plot_session(session: Session, out: Path) -> Path:
    """The session's picture (PNG): frame intervals over time with missed refreshes marked, onset
    latency per trial, and the interval histogram."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    summary = summarize(session)
    period_ms = 1e3 / session.refresh_hz
    figure, (timeline, onsets, histogram) = plt.subplots(3, 1, figsize=(11, 9), constrained_layout=True)
    figure.suptitle(
        f"{session.name}: rig {session.rig}, {session.refresh_hz:g} Hz; {summary.trials} trials, "
        f"{summary.frames_shown} frames shown, {summary.missed_refreshes} refreshes missed, {summary.late_onsets} late onsets"
    )
    interval_ms = session.flip_interval * 1e3
    missed = session.flip_missed > 0
    timeline.plot(session.flip_onset, interval_ms, ".", markersize=2, color="tab:blue", label="frame interval")
    if missed.any():
        timeline.plot(session.flip_onset[missed], interval_ms[missed], "x", color="tab:red", markersize=7,
                      label=f"after missed refreshes ({int(session.flip_missed.sum())} in all)")  # fmt: skip
    timeline.axhline(period_ms, color="grey", linewidth=0.8, linestyle="--", label=f"one refresh ({period_ms:.2f} ms)")
    timeline.set_xlabel("session time (s)")
    timeline.set_ylabel("interval (ms)")
    timeline.set_title("frame intervals within trials")
    timeline.legend(loc="upper right", fontsize="small")
    started = [row for row in session.trials if row["onset_vsync"] != "n/a"]
    trial_onsets = _onsets(session)
    colours = ["tab:red" if o.late > 0 else ("tab:gray" if o.scheduled else "tab:green") for o in trial_onsets]
    heights = [o.latency_s * 1e3 for o in trial_onsets]
    onsets.bar(range(len(heights)), heights, color=colours)
    for index, onset in enumerate(trial_onsets):
        if onset.late > 0:
            onsets.annotate(f"+{onset.late}", (index, heights[index]), ha="center", va="bottom", fontsize="small")
    onsets.set_xticks(
        range(len(started)), [row["trial_id"] for row in started], rotation=45, ha="right", fontsize="small"
    )
    onsets.set_ylabel("play read to onset (ms)")
    onsets.set_title(
        "onset latency per trial (green: started now; grey: played at a time ahead; "
        "red: first flip after its scheduled vsync, by +N refreshes)",
        fontsize="medium",
    )
    finite = interval_ms[~np.isnan(interval_ms)]
    if finite.size:
        histogram.hist(finite, bins=60, color="tab:blue", log=True)
    histogram.axvline(period_ms, color="grey", linewidth=0.8, linestyle="--")
    histogram.set_xlabel("frame interval (ms)")
    histogram.set_ylabel("flips")
    histogram.set_title("interval histogram")
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.name + ".partial")
    figure.savefig(partial, format="png", dpi=100)
    plt.close(figure)
    partial.replace(out)
    return out
