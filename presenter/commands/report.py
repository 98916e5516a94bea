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
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from presenter.service.errors import ServiceError
from presenter.service.report import find_sessions, plot_session, read_session, summarize
from protocol.util.command_line import add_command, add_json_option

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
        ],
    )
    parser.add_argument("log_dir", type=Path, metavar="LOGDIR", help="the --log-dir of presenter serve")
    parser.add_argument("--out", type=Path, metavar="DIR", help="where the PNGs go (default: LOGDIR)")
    parser.add_argument("--session", metavar="NAME", help="only this session (its files' name start)")
    add_json_option(parser)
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
    out = args.out or args.log_dir
    results = []
    skipped = []
    for path in sessions:
        if path.stat().st_size == 0:  # a start that could not write its log's header (before it cleaned up)
            skipped.append(f"'{path}' is empty (a presenter start that could not write its log): skipped")
            continue
        session = read_session(path)
        results.append((summarize(session), plot_session(session, out / f"{session.name}_report.png")))
    if args.json:
        rows = [{**summary.row(), "report": str(picture)} for summary, picture in results]
        print(json.dumps({"sessions": rows, "skipped": skipped}))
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
    return 0
