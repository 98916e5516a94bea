"""`presenter selftest --rig RIG`: present the test pattern, time the refresh, read back, give a verdict.

Opens the rig's output, presents tagged test-pattern frames (generated in memory) for `--seconds` on
the rig's clock while timing every refresh (the frame thread at `--priority`, as the service runs it:
by default realtime where the process may have it), then draws each frame again and reads back every buffer
the output can, decoding which eye and which frame each displayed eye shows
(presenter.service.selftest). Prints the figures and `verdict: PASS` or `verdict: FAIL` with the
reasons; exits 0 on PASS, 1 on FAIL. With `--out DIR` the timed refreshes are also kept as a session
log (events.tsv, flips.tsv) and drawn as `<session>_report.png` in DIR, as `presenter report` draws a
session: every frame interval, with the missed refreshes marked.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from presenter.commands.serve import rig_from_args
from presenter.gpu.settings import OUTPUT_MODES
from presenter.rig import CLOCK_KINDS
from presenter.service.priority import PRIORITIES
from presenter.service.selftest import run_selftest
from protocol.util.command_line import add_command, add_json_option, number_in, print_result

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "selftest",
        help="check a rig: refresh timing and what each eye receives (PASS/FAIL)",
        description=__doc__.split("\n\n")[1],
        examples=[
            "presenter selftest --rig offscreen",
            "presenter selftest --rig lab2.toml --seconds 10 --out selftest-logs",
            "presenter selftest --rig offscreen --mode anaglyph --priority normal",
        ],
    )
    parser.add_argument("--rig", required=True, help="a rig file, or the name of a rig in rigs/ (e.g. offscreen)")
    parser.add_argument("--mode", choices=OUTPUT_MODES, help="override the rig's output mode")
    parser.add_argument("--clock", choices=CLOCK_KINDS, help="override the rig's clock (virtual: no timing, tests)")
    parser.add_argument(
        "--seconds", type=number_in(0.1, 600.0, "seconds"), default=2.0, help="how long to time the refresh (default 2)"
    )
    parser.add_argument("--out", type=Path, metavar="DIR", help="keep the session log and its report PNG here")
    parser.add_argument(
        "--priority", choices=PRIORITIES,
        help="the frame thread's scheduling, as presenter serve --priority (default: realtime where the process "
             "may have it, i.e. CAP_SYS_NICE or an rtprio limit, else normal; the output says which)",
    )  # fmt: skip
    add_json_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    report = run_selftest(rig_from_args(args), seconds=args.seconds, log_dir=args.out, priority=args.priority)
    result = {
        "rig": report.rig, "mode": report.mode, "renderer": report.renderer, "clock": report.clock,
        "priority": report.priority, "refresh_hz": report.refresh_hz, "refreshes": report.refreshes,
        "missed_refreshes": report.missed_refreshes, "measured": report.measured, "period_s": list(report.period_s),
        "draw_s": list(report.draw_s), "images_read": len(report.readings),
        "picture": None if report.picture is None else str(report.picture),
        "passed": report.passed, "reasons": report.reasons,
    }  # fmt: skip
    print_result(args, result, report.text())
    return 0 if report.passed else 1
