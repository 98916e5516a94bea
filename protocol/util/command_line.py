"""The one command-line builder of `presenter` and `authoring`: parsers, option values, output, errors.

    parser = command_parser("presenter", "Preload stereo stimuli ...", "presenter.commands", COMMANDS)
    return run_command(parser, argv, errors=(PresenterError, ProtocolError))

Each name in `commands` is a module of `package` that defines `register(subparsers)`, which makes its
parser with `add_command` (a help line for the command list, a description, examples shown under
"examples:" in `--help`) and sets `run` as the parser's default `func`; `run(args) -> int` returns the
exit status. A command with sub-actions (`authoring model show|export`) makes them with `add_actions`
and `add_command` again, each setting its `action`. A script of `benchmarks/` or `scripts/` makes its
parser with `script_parser` and takes the same option values and `--json`.

    parser = add_command(subparsers, "inspect", help="...", description=__doc__, examples=["presenter inspect a.stim.toml"])
    parser.add_argument("--size", type=size_px(), metavar="WxH")     # the shared validators below
    add_json_option(parser)                                            # --json: one JSON object

Option values are checked by the shared argparse types: `positive_int`, `non_negative_int`,
`number_in`, `size_px`, `aspect_option`, `frame_list`; a bad value is one line naming the option, the value
and what is allowed. A command that prints a result prints human text by default and, with `--json`,
exactly one JSON object, on one line (`add_json_option`, `print_result`).

A bad option, and every error of the `errors` trees, is one line on stderr and exit status 1 (never a
traceback); only a command with sub-actions run without one prints its help, with status 2. So is a
refusal of the file system itself (read-only, full, over quota, not permitted: `FILE_SYSTEM_ERRNOS`),
whatever raised it: one line naming the path and the errno's words (`authoring render:
'cat/.r.mkv.1234-9b36e46f.tmp' (the temporary file of 'cat/r.mkv'): Read-only file system (EROFS)`).
Any other OSError is a bug and keeps its traceback. Logging goes to stderr at WARNING, `-v` INFO,
`-vv` DEBUG, or the level in the MIRRORSTIM_LOG_LEVEL environment variable (a developer's knob).
"""

from __future__ import annotations

import argparse
import errno
import importlib
import json
import logging
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any, NoReturn

from protocol.util.atomic_files import temp_target
from protocol.util.result_text import result_lines

__all__ = [
    "FILE_SYSTEM_ERRNOS",
    "OneLineErrors",
    "add_actions",
    "add_command",
    "add_json_option",
    "aspect_option",
    "command_parser",
    "configure_logging",
    "file_system_refusal",
    "frame_list",
    "non_negative_int",
    "number_in",
    "positive_int",
    "print_result",
    "run_command",
    "script_parser",
    "size_px",
]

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


# ---- parsers ----------------------------------------------------------------------------------------


def add_command(
    subparsers: Any,
    name: str,
    *,
    help: str,  # noqa: A002 - argparse's word
    description: str | None = None,
    examples: Sequence[str] = (),
) -> argparse.ArgumentParser:
    """A command's (or a sub-action's) parser: `help` in its parent's list, `description` above its
    options, `examples` lines under 'examples:' below them, all shown as written."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        name,
        help=help,
        description=description,
        epilog=_examples_epilog(examples),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser


def script_parser(script: str, *, description: str, examples: Sequence[str]) -> argparse.ArgumentParser:
    """The parser of a script of the repository's `benchmarks/` or `scripts/` (`script` is its
    `__file__`), shown as `benchmarks/latency.py`: a bad option is one line and status 1 as for the
    commands, `description` stands above the options and `examples` under 'examples:', as written."""
    path = Path(script)
    return OneLineErrors(
        prog=f"{path.parent.name}/{path.name}",
        description=description,
        epilog=_examples_epilog(examples),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def _examples_epilog(examples: Sequence[str]) -> str | None:
    if not examples:
        return None
    return "examples:\n" + "\n".join(f"  {line}" if line else "" for line in examples)


def add_actions(parser: argparse.ArgumentParser, *, dest: str = "sub_command") -> Any:
    """The subparsers of a command with sub-actions; each sub-action's parser sets `action` (its run
    function), and the command runs it, or prints its help (status 2) when none was named."""
    sub = parser.add_subparsers(dest=dest, metavar="ACTION")

    def run(args: argparse.Namespace) -> int:
        action = getattr(args, "action", None)
        if action is None:
            parser.print_help(sys.stderr)
            return 2
        return int(action(args))

    parser.set_defaults(func=run)
    return sub


def add_json_option(parser: argparse.ArgumentParser, help: str = "print one JSON object instead of text") -> None:  # noqa: A002
    """`--json`: the command's result as exactly one JSON object on stdout (`print_result`)."""
    parser.add_argument("--json", action="store_true", help=help)


def print_result(args: argparse.Namespace, result: dict[str, Any], text: Iterable[str] | str | None = None) -> None:
    """The one output rule: with --json, `result` as one JSON object on one line (a script reads it
    with one json.loads); otherwise `text`'s lines (by default `result` as `key: value` lines, with
    tables where it holds them: `protocol.util.result_text`)."""
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(result, allow_nan=False) + "\n")
        return
    if text is None:
        text = result_lines(result)
    sys.stdout.write((text if isinstance(text, str) else "\n".join(text)) + "\n")


# ---- option values ----------------------------------------------------------------------------------


def _whole(text: str) -> int | None:
    text = text.strip()
    return int(text) if text.isdigit() else None


def positive_int(text: str) -> int:
    """A whole number >= 1 (a count: refreshes, pairs, frames)."""
    value = _whole(text)
    if value is None or value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= 1")
    return value


def non_negative_int(text: str) -> int:
    """A whole number >= 0 (0 meaning none or off, as the option says)."""
    value = _whole(text)
    if value is None:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= 0")
    return value


def number_in(low: float, high: float, unit: str = "") -> Callable[[str], float]:
    """A finite number from `low` to `high` (`unit` names it in the message: "seconds")."""
    what = f"{unit} from {low:g} to {high:g}" if unit else f"a number from {low:g} to {high:g}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not low <= value <= high:  # NaN fails too
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}")
        return value

    parse.__name__ = "number"  # argparse names the type in some messages
    return parse


def size_px(
    minimum: tuple[int, int] = (1, 1), maximum: tuple[int, int] = (16384, 16384)
) -> Callable[[str], tuple[int, int]]:
    """WIDTHxHEIGHT in pixels (`768x288`; an upper-case X too), each within `minimum`..`maximum`."""

    def parse(text: str) -> tuple[int, int]:
        width, sep, height = text.strip().lower().partition("x")
        w, h = _whole(width), _whole(height)
        if not sep or w is None or h is None or not (minimum[0] <= w <= maximum[0] and minimum[1] <= h <= maximum[1]):
            raise argparse.ArgumentTypeError(
                f"size {text!r}: expected WIDTHxHEIGHT in pixels, {minimum[0]}x{minimum[1]} to "
                f"{maximum[0]}x{maximum[1]}, e.g. 1280x800"
            )
        return w, h

    parse.__name__ = "size"
    return parse


def aspect_option(parse: Callable[[str], Fraction | None]) -> Callable[[str], Fraction]:
    """A display aspect, W:H or W/H (16:9, 4/3), from 1:10 to 10:1, read by the stimulus format's own
    rule: `parse` is `protocol.stimulus.parse_aspect_text` (None for a value it refuses), given by the
    caller since the format's package imports these helpers (`type=aspect_option(parse_aspect_text)`)."""

    def parse_option(text: str) -> Fraction:
        value = parse(text.strip())
        if value is None:
            raise argparse.ArgumentTypeError(
                f"aspect {text!r}: expected W:H or W/H such as 16:9 or 4/3, from 1:10 to 10:1"
            )
        return value

    parse_option.__name__ = "aspect"
    return parse_option


def frame_list(most: int) -> Callable[[str], tuple[int, ...]]:
    """Frame numbers (0-based), one or up to `most` separated by commas; sorted, without repeats."""

    def parse(text: str) -> tuple[int, ...]:
        parts = text.split(",")
        numbers = [_whole(part) for part in parts]
        if not 1 <= len(parts) <= most or any(n is None for n in numbers):
            raise argparse.ArgumentTypeError(
                f"frame {text!r}: expected a frame number (0-based) or up to {most} of them separated by commas"
            )
        return tuple(sorted({n for n in numbers if n is not None}))

    parse.__name__ = "frames"
    return parse
