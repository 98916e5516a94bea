"""A presenter session as one NWB file (Neurodata Without Borders), written with pynwb (the `nwb` extra).

    session = read_session(Path("logs/ses-20261225T101500_events.tsv"))
    write_nwb(session, Path("out/ses-20261225T101500.nwb"), subject=SubjectInfo(subject_id="M1", ...))

What the file holds, all times in seconds from the session's start (NWB's `timestamps_reference_time`,
the presenter clock's `t_origin_s`):

- metadata: the session's name and wall-clock start, the rig (a `Device`) and the presenter that wrote it
  (`was_generated_by`), the subject and experimenter when given;
- `trials`: one row per trial of events.tsv (start = its first flip, or its target when stopped before
  it; stop = the first flip without it): trial id, stimulus, controller, start mode (`now` or `at`),
  requested onset, read time, scheduled onset, frames shown, missed refreshes, fixation dims, reason;
- `stimulus_template`: per stimulus and eye an `ImageSeries` that refers to the catalog's movie as an
  external file (a path relative to the NWB file), its SHA-256 in the description;
- `stimulus`: per stimulus and eye a `TimeSeries` of the stimulus frame index on every flip (unit
  `frame index`; flip times as timestamps, or a start and a rate where they are regular), whose
  description names its ImageSeries. NWB's IndexSeries would be the natural type,
  but pointing one at an ImageSeries is deprecated and nwbinspector reports it as a best-practice
  violation; the other target it allows (an `Images` container) would copy every decoded frame;
- `processing/display`: `missed_refreshes` (an EventsTable: the flips after a gap and the refreshes
  missed), `photodiode` (its transitions: the flip and `is_lit`) and `fixation_dims` (the flips on
  which the fixation spot went dimmed or back: `is_dimmed`);
- `processing/clock`: `clock_offsets`, a table of the other clocks this session knows: `offset` added
  to a time of this file gives that clock's time (the presenter's own monotonic clock; each estimate
  a controller sent with `time`; the LSL clock under `serve --lsl`).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import math
import os
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from presenter.errors import PresenterError
from presenter.service.errors import ServiceError
from presenter.service.report import Session
from presenter.service.stimuli import ServedCatalog
from presenter.service.tsv import uncell

__all__ = ["SubjectInfo", "write_nwb"]

HASH_CHUNK_BYTES = 1 << 20


@dataclass(frozen=True, slots=True, kw_only=True)
class SubjectInfo:
    """Who was shown the stimuli (NWB's Subject; DANDI requires id, species, sex and age)."""

    subject_id: str
    species: str = ""  # Latin binomial, e.g. 'Macaca mulatta'
    sex: str = "U"  # M, F, U or O
    age: str = ""  # ISO 8601 duration, e.g. 'P6Y'


@dataclass(frozen=True, slots=True, kw_only=True)
class Movie:
    """One stimulus's media file, as the NWB file refers to it."""

    stimulus_id: str
    path: Path  # the file
    fps: float
    frames: int
    sha256: str | None  # None when the file is not there


def _pynwb() -> Any:
    try:
        import pynwb
    except ImportError as exc:
        raise ServiceError(
            f"--nwb: writing NWB needs pynwb, which is not installed ({exc}); install it with: "
            "pip install 'mirrorstim[nwb]'"
        ) from exc
    return pynwb


def _sha256(path: Path) -> str | None:
    digest = hashlib.sha256()
    try:
        with path.open("rb") as handle:
            while chunk := handle.read(HASH_CHUNK_BYTES):
                digest.update(chunk)
    except OSError:
        return None
    return digest.hexdigest()


def _movies(session: Session, catalog: Path | None, notes: list[str]) -> dict[str, Movie]:
    """The media file of each stimulus the session showed, from the catalog it was served from."""
    folder = catalog or session.catalog
    stimuli = {uncell(row["trial_type"]): uncell(row["stim_file"]) for row in session.trials}
    if folder is None:
        notes.append("no catalog folder (the session's sidecar names none; give --catalog): no stimulus movies")
        return {}
    try:
        served = ServedCatalog.read(folder)
    except (OSError, ValueError, PresenterError) as exc:
        notes.append(f"catalog '{folder}' cannot be read ({exc}): no stimulus movies")
        return {}
    movies = {}
    for stimulus_id, stim_file in stimuli.items():
        item = served.get(stimulus_id)
        if item is None or not stim_file or stim_file == "n/a":
            notes.append(f"stimulus {stimulus_id!r} is not in the catalog '{folder}' now: no movie for it")
            continue
        path = Path(folder, stim_file.split(",")[0])
        movies[stimulus_id] = Movie(stimulus_id=stimulus_id, path=path, fps=item.fps, frames=item.frames,
                                       sha256=_sha256(path))  # fmt: skip
        if movies[stimulus_id].sha256 is None:
            notes.append(f"stimulus {stimulus_id!r}: '{path}' cannot be read: its checksum is not in the file")
    return movies


def _start_time(session: Session) -> dt.datetime:
    """The session's wall-clock start: its sidecar's, else its name's (local time)."""
    if session.start is not None:
        return session.start
    stamp = session.name.removeprefix("ses-")[:15]
    try:
        return dt.datetime.strptime(stamp, "%Y%m%dT%H%M%S").astimezone()
    except ValueError:
        raise ServiceError(
            f"session {session.name!r}: its start time is neither in its sidecar nor in its name"
        ) from None


def _trials(nwb: Any, session: Session) -> None:
    """The trials table (see the module docstring)."""
    origin = session.t_origin
    onset, duration = session.trial_numbers("onset"), session.trial_numbers("duration")
    receipt, target = session.trial_numbers("t_receipt") - origin, session.trial_numbers("t_target") - origin
    at = session.trial_numbers("at") - origin
    frames, missed = session.trial_numbers("frames_shown"), session.trial_numbers("missed_refreshes")
    dims = np.nan_to_num(session.trial_numbers("fixation_dims"))
    columns = {
        "trial_id": "the controller's trial id",
        "stimulus": "the stimulus id (the catalog's)",
        "controller": "who armed the trial: its hello name (its connection when it gave none)",
        "start_mode": "now (started on the first vsync after play was read) or at (played at a time)",
        "requested_time": "the onset the controller asked for: its `at`, or when play was read (start now)",
        "receipt_time": "when the presenter read the play command",
        "scheduled_time": "the predicted flip time of the vsync the onset was scheduled for",
        "started": "whether the trial's first frame reached the screen (stop_time - start_time > 0)",
        "frames_shown": "stimulus frames that reached the screen (all loops)",
        "missed_refreshes": "display refreshes missed during the trial",
        "fixation_dims": "times the fixation spot went dimmed during the trial",
        "reason": "completed, or stopped (stop, blank or shutdown)",
    }
    for name, description in columns.items():
        nwb.add_trial_column(name=name, description=description)
    for k, row in enumerate(session.trials):
        start_mode = row.get("start") or "n/a"
        nwb.add_trial(
            start_time=float(onset[k]),
            stop_time=float(onset[k] + duration[k]),
            trial_id=uncell(row["trial_id"]),
            stimulus=uncell(row["trial_type"]),
            controller=uncell(row.get("controller") or "n/a"),
            start_mode=start_mode,
            requested_time=float(at[k] if start_mode == "at" else receipt[k]),
            receipt_time=float(receipt[k]),
            scheduled_time=float(target[k]),
            started=row["onset_vsync"] != "n/a",
            frames_shown=int(frames[k]),
            missed_refreshes=int(missed[k]),
            fixation_dims=int(dims[k]),
            reason=row["reason"],
        )


def _flips(nwb: Any, pynwb: Any, session: Session, movies: dict[str, Movie], out: Path) -> None:
    """Per stimulus and eye: the movie (external ImageSeries) and the frame shown on every flip."""
    from pynwb.image import ImageSeries

    stimulus_of = {uncell(row["trial_id"]): uncell(row["trial_type"]) for row in session.trials}
    flip_stimulus = np.array([stimulus_of.get(uncell(t), "") for t in session.flip_trial], dtype=object)
    for stimulus_id in dict.fromkeys(stimulus_of.values()):
        shown = flip_stimulus == stimulus_id
        if not shown.any():
            continue
        movie = movies.get(stimulus_id)
        for eye in ("left", "right"):
            name = f"{stimulus_id}_{eye}"
            about = "no movie: its catalog entry was not found when this file was written"
            if movie is not None:
                checksum = f"sha256 {movie.sha256}" if movie.sha256 else "sha256 n/a (the file could not be read)"
                nwb.add_stimulus_template(ImageSeries(
                    name=f"movie_{name}", external_file=[os.path.relpath(movie.path, out.parent)], format="external",
                    starting_frame=[0], num_samples=movie.frames, rate=movie.fps, unit="n/a",
                    description=f"stimulus {stimulus_id!r}, {eye} eye: the {eye!r} stream of the external movie "
                                f"(frame k at k / {movie.fps:g} s of it); {checksum}",
                ))  # fmt: skip
                about = f"its frames are those of the ImageSeries stimulus_template/movie_{name}"
            nwb.add_stimulus(pynwb.TimeSeries(
                name=f"frames_{name}", data=session.flip_frame[shown].astype(np.uint32), unit="frame index",
                **_timing(session.flip_onset[shown]), continuity="step",
                description=f"the {eye} eye's stimulus frame (0-based) on every flip of stimulus {stimulus_id!r}, "
                            f"at the flip's time; {about}",
            ))  # fmt: skip


def _timing(times: np.ndarray) -> dict[str, Any]:
    """A series' times: as its timestamps, or as a start and a rate when they are regular to the
    nanosecond (one trial on a steady display), as NWB's best practice asks."""
    steps = np.unique(np.diff(times).round(decimals=9))
    if len(times) > 2 and len(steps) == 1 and steps[0] > 0:
        return {"starting_time": float(times[0]), "rate": float((len(times) - 1) / (times[-1] - times[0]))}
    return {"timestamps": times}


def _events(module: Any, name: str, description: str, times: np.ndarray, columns: dict[str, Any]) -> None:
    from pynwb.event import EventsTable

    table = EventsTable(name=name, description=description)
    for column, (text, _) in columns.items():
        table.add_column(name=column, description=text)
    for k, t in enumerate(times):
        table.add_row(timestamp=float(t), **{column: values[k] for column, (_, values) in columns.items()})
    if len(times):  # an empty table is a best-practice violation: a session without any has none
        module.add(table)


def _display(nwb: Any, session: Session) -> None:
    module = nwb.create_processing_module(name="display", description="what the presenter's display did")
    onset, trials = session.flip_onset, [uncell(t) for t in session.flip_trial]
    gaps = np.flatnonzero(session.flip_missed > 0)
    _events(module, "missed_refreshes", "flips that came after display refreshes the presenter missed",
            onset[gaps], {"refreshes": ("refreshes missed before this flip", [int(session.flip_missed[k]) for k in gaps]),
                          "trial_id": ("the trial it showed", [trials[k] for k in gaps])})  # fmt: skip
    for name, state, column, words in (
        ("photodiode", session.flip_photodiode, "is_lit", "the photodiode patch was lit (or dark) from this flip on"),
        ("fixation_dims", session.flip_dimmed, "is_dimmed", "the fixation spot was dimmed (or not) from this flip on"),
    ):
        changed = np.flatnonzero(np.diff(np.concatenate(([False], state)).astype(np.int8)) != 0)
        _events(module, name, f"flips on which {name.replace('_', ' ')} changed", onset[changed],
                {column: (words, [bool(state[k]) for k in changed]),
                 "trial_id": ("the trial it showed", [trials[k] for k in changed])})  # fmt: skip


def _clock(nwb: Any, session: Session) -> None:
    from hdmf.common import DynamicTable

    module = nwb.create_processing_module(name="clock", description="the clocks this session's times can be put on")
    table = DynamicTable(name="clock_offsets", description="add `offset` to a time of this file to get it on `clock`")
    for column, text in (("time", "when the offset was measured (s, this file's time)"),
                         ("clock", "presenter (its monotonic clock), controller (its estimate, sent with `time`) "
                                   "or lsl (the Lab Streaming Layer clock)"),
                         ("controller", "the controller whose clock it is (n/a for presenter and lsl)"),
                         ("offset", "seconds to add to a time of this file"),
                         ("uncertainty", "how far the offset may be off (s; nan: not given)")):  # fmt: skip
        table.add_column(name=column, description=text)
    table.add_row(time=0.0, clock="presenter", controller="n/a", offset=session.t_origin, uncertainty=0.0)
    for row in session.clock:
        uncertainty = math.nan if row["uncertainty"] == "n/a" else float(row["uncertainty"])
        table.add_row(time=float(row["onset"]), clock=row["source"], controller=uncell(row["controller"]),
                      offset=session.t_origin + float(row["offset"]), uncertainty=uncertainty)  # fmt: skip
    module.add(table)


def write_nwb(session: Session, out: Path, *, subject: SubjectInfo | None = None, experimenter: str | None = None,
              institution: str | None = None, catalog: Path | None = None) -> list[str]:  # fmt: skip
    """Write `session` as the NWB file `out` (atomically); returns notes on what it could not include."""
    pynwb = _pynwb()
    try:
        nwb, notes = _build(pynwb, session, out, subject=subject, experimenter=experimenter, institution=institution,
                            catalog=catalog)  # fmt: skip
    except ValueError as exc:  # pynwb's own checks of what it is given (an --age it cannot take, ...)
        raise ServiceError(f"--nwb '{out}': {exc}") from exc
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f"{out.stem}.partial{out.suffix}")  # pynwb warns about a name not ending .nwb
    try:
        with pynwb.NWBHDF5IO(str(partial), "w") as io:
            io.write(nwb)
        partial.replace(out)
    except (OSError, ValueError) as exc:
        partial.unlink(missing_ok=True)
        raise ServiceError(f"--nwb '{out}': cannot be written: {exc}") from exc
    return notes


def _build(pynwb: Any, session: Session, out: Path, *, subject: SubjectInfo | None, experimenter: str | None,
           institution: str | None, catalog: Path | None) -> tuple[Any, list[str]]:  # fmt: skip
    from pynwb.file import Subject

    notes: list[str] = []
    start = _start_time(session)
    identifier = uuid.uuid5(uuid.NAMESPACE_URL, f"mirrorstim:{session.rig}:{session.name}:{session.t_origin!r}")
    nwb = pynwb.NWBFile(
        session_description=f"mirrorstim presenter session {session.name} on rig {session.rig!r} "
        f"({len(session.trials)} trials at {session.refresh_hz:g} Hz)",
        identifier=str(identifier),
        session_start_time=start,
        session_id=session.name,
        experimenter=[experimenter] if experimenter else None,
        institution=institution,
        experiment_description="stereoscopic stimuli shown by the mirrorstim presenter on a controller's triggers",
        keywords=["stereoscopic stimuli", "mirrorstim"],
        was_generated_by=[["mirrorstim presenter", (session.software or "unknown").rpartition(" ")[2]]],
        stimulus_notes=f"display rig {session.rig!r} at {session.refresh_hz:g} Hz; stimulus times are flip times "
        f"(presenter clock minus {session.t_origin!r} s: see processing/clock)",
        subject=None
        if subject is None
        else Subject(
            subject_id=subject.subject_id,
            species=subject.species or None,
            sex=subject.sex,
            age=subject.age or None,
            description="the subject shown the stimuli",
        ),  # fmt: skip
    )
    nwb.create_device(name=f"rig {session.rig}", description=f"display rig {session.rig!r} at "
                      f"{session.refresh_hz:g} Hz, driven by {session.software or 'the mirrorstim presenter'}")  # fmt: skip
    _trials(nwb, session)
    _flips(nwb, pynwb, session, _movies(session, catalog, notes), out)
    _display(nwb, session)
    _clock(nwb, session)
    return nwb, notes
