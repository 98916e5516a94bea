"""`presenter displays`: the monitors glfw sees, with index, name, position, current mode and modes.

Rigs choose monitors by the index or the name listed here (`[display] monitors = ["DP-1", "DP-2"]` or
`[0, 1]`). A refresh of 0 Hz means the monitor reports none (Xvfb, some virtual displays): there is no
vsync there and the presenter paces itself. Without an X display this says so in one line.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from presenter.output.displays import format_monitors, list_monitors, monitors_to_json
from protocol.util.command_line import add_command, add_json_option

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "displays",
        help="list monitors: index, name, position, current mode, available modes",
        description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[1],
        examples=[
            "presenter displays",
            "presenter displays --json",
        ],
    )
    add_json_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    monitors = list_monitors()
    if args.json:
        sys.stdout.write(json.dumps({"monitors": monitors_to_json(monitors)}) + "\n")
    else:
        sys.stdout.write(format_monitors(monitors) + "\n")
    return 0
