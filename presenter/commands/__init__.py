"""Subcommands of the `presenter` CLI, one module each (see presenter.cli).

Each module's `register(subparsers)` makes its parser with `add_command`: a help line for the command
list, a description (usually its docstring's paragraphs) and examples, shown as written.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

__all__ = ["add_command"]


def add_command(
    subparsers: Any,
    name: str,
    *,
    help: str,
    description: str,
    examples: Sequence[str],  # noqa: A002 - argparse's word
) -> argparse.ArgumentParser:
    """The subcommand's parser; `examples` are lines shown under 'examples:' in `--help`, as written."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        name,
        help=help,
        description=description,
        epilog="examples:\n" + "\n".join(f"  {line}" if line else "" for line in examples),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser
