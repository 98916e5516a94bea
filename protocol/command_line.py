"""What the `presenter` and `authoring` command lines share: the parser, logging and the error rule.

    parser = command_parser("presenter", "Preload stereo stimuli ...", "presenter.commands", COMMANDS)
    return run_command(parser, argv, errors=(PresenterError, ProtocolError))

Each name in `commands` is a module of `package` that defines `register(subparsers)`, which adds its
parser and sets `run` as the parser's default `func`; `run(args) -> int` returns the exit status. A
bad option, and every error of the `errors` trees, is one line on stderr and exit status 1 (never a
traceback); no command prints the help and gives 2. So is a refusal of the file system itself (read-only,
full, over quota, not permitted: `FILE_SYSTEM_ERRNOS`), whatever raised it: one line naming the path
and the errno's words (`authoring render: 'cat/.r.mkv.1234-9b36e46f.tmp' (the temporary file of
'cat/r.mkv'): Read-only file system (EROFS)`). Any other OSError is a bug and keeps
its traceback. Logging goes to stderr at WARNING, `-v` INFO,
`-vv` DEBUG, or the level in the MIRRORSTIM_LOG_LEVEL environment variable (a developer's knob).
"""

from __future__ import annotations

import argparse
import errno
import importlib
import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from protocol.tempfiles import temp_target

__all__ = ["FILE_SYSTEM_ERRNOS", "OneLineErrors", "command_parser", "configure_logging", "file_system_refusal",
           "run_command"]  # fmt: skip

# The file system's own refusals: the machine's state, not a bug, so one line and exit status 1.
FILE_SYSTEM_ERRNOS = frozenset({errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EFBIG})


class OneLineErrors(argparse.ArgumentParser):
    """A bad option is one line on stderr and exit status 1, like every other refusal (not usage + 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(1, f"{self.prog}: {message} (see '{self.prog} --help')\n")


def command_parser(prog: str, description: str, package: str, commands: Sequence[str]) -> argparse.ArgumentParser:
    """The top-level parser with `-v` and one subcommand per module `package.<name>`, in `commands` order."""
    parser = OneLineErrors(prog=prog, description=description)
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in commands:
        importlib.import_module(f"{package}.{name}").register(subparsers)
    return parser


def configure_logging(verbose: int) -> None:
    level_name = os.environ.get("MIRRORSTIM_LOG_LEVEL")
    level = getattr(logging, level_name.upper(), logging.WARNING) if level_name else logging.WARNING
    if verbose:
        level = logging.INFO if verbose == 1 else logging.DEBUG
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)


def run_command(
    parser: argparse.ArgumentParser, argv: Sequence[str] | None, *, errors: tuple[type[Exception], ...]
) -> int:
    """Parse `argv`, configure logging and run the chosen command; its exit status."""
    args = parser.parse_args(argv)
    configure_logging(args.verbose)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args))
    except errors as exc:
        print(f"{parser.prog} {args.command}: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        refusal = file_system_refusal(exc)
        if refusal is None:
            raise
        print(f"{parser.prog} {args.command}: {refusal}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


def file_system_refusal(exc: OSError) -> str | None:
    """One line for a refusal of the file system (`FILE_SYSTEM_ERRNOS`): the path, what it is (a hidden
    temporary file is named with its target) and the errno's words; None for any other OSError."""
    if exc.errno not in FILE_SYSTEM_ERRNOS:
        return None
    words = f"{exc.strerror or os.strerror(exc.errno)} ({errno.errorcode[exc.errno]})"
    if exc.filename is None:
        return f"the file system refused: {words}"
    path = Path(os.fsdecode(exc.filename))
    target = temp_target(path)
    what = f"'{path}'" + ("" if target is None else f" (the temporary file of '{target}')")
    return f"{what}: {words}"
