"""The `presenter` command line: one subcommand per module in `presenter.commands`.

Each command module defines `register(subparsers)`, which adds its parser and sets `run` as the
parser's default `func`; `run(args) -> int` returns the exit status. Errors of the package's tree are
printed to stderr as one readable line and give exit status 1 (`protocol.util.command_line`, shared with
the other command line).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from presenter.errors import PresenterError
from protocol.errors import ProtocolError
from protocol.util.command_line import command_parser, run_command

# Module names under presenter.commands, in the order `--help` lists them.
COMMANDS: tuple[str, ...] = (
    "snapshot",
    "inspect",
    "displays",
    "preview",
    "serve",
    "report",
    "selftest",
    "curve_keys",
    "calibrate_display",
)


def build_parser() -> argparse.ArgumentParser:
    return command_parser(
        "presenter",
        "Preload stereo stimuli onto the GPU and present them on network triggers.",
        "presenter.commands",
        COMMANDS,
    )


def main(argv: Sequence[str] | None = None) -> int:
    return run_command(build_parser(), argv, errors=(PresenterError, ProtocolError))
