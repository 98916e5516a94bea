"""The `authoring` command line: one subcommand per module in `authoring.commands`.

Each command module defines `register(subparsers)`, which adds its parser and sets `run` as the
parser's default `func`; `run(args) -> int` returns the exit status. Errors of the package's tree are
printed to stderr as one readable line and give exit status 1 (`protocol.util.command_line`, shared with
the other command line).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from authoring.errors import AuthoringError
from protocol.errors import ProtocolError
from protocol.util.command_line import command_parser, run_command

# Module names under authoring.commands, in the order `--help` lists them.
COMMANDS: tuple[str, ...] = (
    "testpattern",
    "catalog",
    "calibrate",
    "calibrate_stereo",
    "calibrate_io",
    "triangulate",
    "features",
    "track",
    "model",
    "fk",
    "ik",
    "animate",
    "warp",
    "render",
    "batch",
    "record",
    "demux",
    "project",
    "keyframes",
    "workbench",
)


def build_parser() -> argparse.ArgumentParser:
    return command_parser(
        "authoring",
        "Author stereo stimuli: calibrate, track, pose, animate, edit, render, export.",
        "authoring.commands",
        COMMANDS,
    )


def main(argv: Sequence[str] | None = None) -> int:
    return run_command(build_parser(), argv, errors=(AuthoringError, ProtocolError))
