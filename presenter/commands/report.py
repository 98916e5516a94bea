"""`presenter report LOGDIR`: a picture and a summary of each session in a presenter log folder.

Reads what `presenter serve --log-dir LOGDIR` wrote (each session's events.tsv, flips.tsv and sidecar)
and writes `<session>_report.png` per session into `--out` (default: LOGDIR): the frame intervals
over the session with the flips after missed refreshes marked, the onset latency of every trial (late
onsets in red, with the refreshes they were late by) and the interval histogram. Prints one line per
session: trials, frames shown, refreshes missed, late onsets, onset latency and frame interval
(median / max), and below it what went wrong writing the session: the faults its sidecar recorded
(`log_faults`: rows that waited for a full disk, rows lost) and a last row cut short, which is left
out. An empty events.tsv (a start that could not write its log) is skipped with a line. `--json`
prints one JSON object instead (`notes` per session, `skipped`).

`--nwb OUT.nwb` also writes the session as an NWB file (the field's format; needs the `nwb` extra):
its trials, every flip's stimulus frame per eye over the catalog's movie (an external file, with its
checksum), missed refreshes, photodiode and fixation transitions, and the clock offsets to align it
with a recording (presenter.service.nwb says what is where). With several sessions, name one with
`--session`. `--subject`, `--species`, `--sex` and `--age` describe the subject (DANDI requires
them), `--experimenter` and `--institution` the lab; `--catalog` finds the movies when the catalog
has moved since the session.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from presenter.commands import add_command
from presenter.service.errors import ServiceError
from presenter.service.nwb import SubjectInfo, write_nwb
from presenter.service.report import find_sessions, plot_session, read_session, summarize

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "report",
        help="a PNG and a summary of each session in a presenter log folder",
        description=__doc__.split("\n\n", 1)[1],
        examples=[
            "presenter report presenter-logs",
            "presenter report presenter-logs --session ses-20261218T101500 --out reports --json",
            "presenter report presenter-logs --nwb ses.nwb --subject M1 --species 'Macaca mulatta' --sex M --age P6Y",
        ],
    )
    parser.add_argument("log_dir", type=Path, metavar="LOGDIR", help="the --log-dir of presenter serve")
    parser.add_argument("--out", type=Path, metavar="DIR", help="where the PNGs go (default: LOGDIR)")
    parser.add_argument("--session", metavar="NAME", help="only this session (its files' name start)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    nwb = parser.add_argument_group("NWB (the nwb extra)")
    nwb.add_argument("--nwb", type=Path, metavar="OUT.nwb", help="also write the session as this NWB file")
    nwb.add_argument("--subject", metavar="ID", help="the subject's id (NWB Subject)")
    nwb.add_argument("--species", metavar="NAME", default="", help="its species, Latin binomial ('Macaca mulatta')")
    nwb.add_argument("--sex", choices=("M", "F", "U", "O"), default="U", help="its sex (default U: unknown)")
    nwb.add_argument("--age", metavar="ISO8601", default="", help="its age as an ISO 8601 duration ('P6Y')")
    nwb.add_argument("--experimenter", metavar="NAME", help="who ran the session ('Last, First')")
    nwb.add_argument("--institution", metavar="NAME", help="where it was run")
    nwb.add_argument("--catalog", type=Path, metavar="DIR", help="the catalog folder (default: the session's)")
    parser.set_defaults(func=run)


def _range(value: tuple[float, float] | None) -> str:
    return "n/a" if value is None else f"{value[0]:.2f} / {value[1]:.2f}"


def run(args: argparse.Namespace) -> int:
    sessions = find_sessions(args.log_dir)
    if args.session is not None:
        sessions = [path for path in sessions if path.name == f"{args.session}_events.tsv"]
        if not sessions:
            names = ", ".join(p.name.removesuffix("_events.tsv") for p in find_sessions(args.log_dir))
            raise ServiceError(f"--session {args.session!r}: no such session in '{args.log_dir}' (it has {names})")
    if args.nwb is not None and len(sessions) != 1:
        names = ", ".join(p.name.removesuffix("_events.tsv") for p in sessions)
        raise ServiceError(f"--nwb '{args.nwb}': one NWB file is one session; name one with --session (of {names})")
    if args.nwb is None and args.subject is not None:
        raise ServiceError("--subject: describes the subject of an NWB file; give --nwb OUT.nwb too")
    out = args.out or args.log_dir
    results = []
    skipped = []
    nwb_notes: list[str] = []
    for path in sessions:
        if path.stat().st_size == 0:  # a start that could not write its log's header (before it cleaned up)
            skipped.append(f"'{path}' is empty (a presenter start that could not write its log): skipped")
            continue
        session = read_session(path)
        results.append((summarize(session), plot_session(session, out / f"{session.name}_report.png")))
        if args.nwb is not None:
            subject = None if args.subject is None else SubjectInfo(subject_id=args.subject, species=args.species,
                                                                     sex=args.sex, age=args.age)  # fmt: skip
            nwb_notes = write_nwb(session, args.nwb, subject=subject, experimenter=args.experimenter,
                                  institution=args.institution, catalog=args.catalog)  # fmt: skip
    if args.json:
        rows = [{**summary.row(), "report": str(picture)} for summary, picture in results]
        written = {} if args.nwb is None else {"nwb": {"file": str(args.nwb), "notes": nwb_notes}}
        print(json.dumps({"sessions": rows, "skipped": skipped, **written}))
        return 0
    for s, picture in results:
        print(
            f"{s.session}: {s.trials} trials, {s.frames_shown} frames shown in {s.flips} flips, "
            f"{s.missed_refreshes} refreshes missed, {s.late_onsets} late onsets; onset latency "
            f"{_range(s.onset_latency_ms)} ms, onset error {_range(s.onset_error_ms)} ms, frame interval "
            f"{_range(s.interval_ms)} ms (median / max); picture {picture}"
        )
        for note in s.notes:
            print(f"  {s.session}: {note}")
    for line in skipped:
        print(line)
    if args.nwb is not None:
        print(f"NWB file {args.nwb}" + "".join(f"\n  {args.nwb}: {note}" for note in nwb_notes))
    return 0
