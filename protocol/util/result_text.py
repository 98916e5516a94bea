"""A command's result as text a person reads: `key: value` lines, and tables where the result holds them.

    print_result(args, {"model": "hand-right", "tips": {"r_thumb_distal_tip": [0.075, 0.073, 0.086], ...}})

prints (what `protocol.util.command_line.print_result` prints without --json and without a text of
the command's own)::

    model: hand-right
    tips:
      r_thumb_distal_tip   0.075  0.073  0.086
      r_index_distal_tip  0.0388   0.16  0.0451

A value is a table when it holds rows of the same few cells: a list of records (objects; their keys
are the columns), an object of records (its keys are the first column), or an object of scalars or short lists of numbers (a name and its values). Cells are scalars
(numbers to 6 significant digits; None is "-") or lists of up to `MAX_SPREAD_CELLS` scalars (a named
value's spread over columns, a record's field in one cell); anything deeper stays one line of JSON,
as does a list of scalars. Numeric columns are aligned right,
the others left, two spaces apart. `text_table` lays out any rows so.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

__all__ = ["MAX_SPREAD_CELLS", "result_lines", "text_table"]

MAX_SPREAD_CELLS = 4  # a list of at most this many scalars is spread over columns (a position, a quaternion)
_INDENT = "  "


def result_lines(result: dict[str, Any]) -> list[str]:
    """`result` as text lines: a `key: value` line per key, a table under `key:` where its value is one."""
    lines = []
    for key, value in result.items():
        table = _table(value)
        if table is None:
            lines.append(f"{key}: {_plain(value)}")
        else:
            lines.append(f"{key}:")
            lines.extend(_INDENT + line for line in text_table(*table))
    return lines


def text_table(rows: Sequence[Sequence[str]], header: Sequence[str] | None = None) -> list[str]:
    """`rows` (and `header`, when given) as lines of aligned columns: right where every cell of a column
    is a number, left otherwise, two spaces apart, without trailing spaces."""
    every = [list(header or ()), *map(list, rows)] if header is not None else [list(row) for row in rows]
    width = max((len(row) for row in every), default=0)
    every = [row + [""] * (width - len(row)) for row in every]
    body = every[1:] if header is not None else every
    widths = [max(len(row[i]) for row in every) for i in range(width)]
    numeric = [all(_is_number(row[i]) for row in body if row[i] not in ("", "-")) for i in range(width)]
    return [
        "  ".join(
            cell.rjust(w) if right else cell.ljust(w) for cell, w, right in zip(row, widths, numeric, strict=True)
        ).rstrip()
        for row in every
    ]


def _table(value: Any) -> tuple[list[list[str]], list[str] | None] | None:
    """(rows, header) of `value` where it is a table (see the module docstring), else None."""
    if isinstance(value, list) and value and all(isinstance(item, dict) and item for item in value):
        columns = list(dict.fromkeys(key for item in value for key in item))
        rows = [[_cell(item.get(column, None)) for column in columns] for item in value]
        header: list[str] | None = [str(column) for column in columns]
    elif isinstance(value, dict) and value and all(isinstance(item, dict) and item for item in value.values()):
        columns = list(dict.fromkeys(key for item in value.values() for key in item))
        rows = [[str(key), *(_cell(item.get(column, None)) for column in columns)] for key, item in value.items()]
        header = ["", *(str(column) for column in columns)]
    elif isinstance(value, dict) and value:
        rows = [[str(key), *_spread(item)] for key, item in value.items()]
        header = None
    else:
        return None
    if any(cell is None for row in rows for cell in row):
        return None
    return [[cell for cell in row if cell is not None] for row in rows], header


def _cell(value: Any) -> str | None:
    """A record's field as one cell: a scalar, or a short list of scalars with spaces between; else None."""
    if _is_scalar(value):
        return _scalar(value)
    if isinstance(value, list) and 0 < len(value) <= MAX_SPREAD_CELLS and all(map(_is_scalar, value)):
        return " ".join(map(_scalar, value))
    return None


def _spread(value: Any) -> list[str | None]:
    """A named value's cells: a scalar's one, a short list's items one each; [None] for anything else."""
    if _is_scalar(value):
        return [_scalar(value)]
    if isinstance(value, list) and 0 < len(value) <= MAX_SPREAD_CELLS and all(map(_is_scalar, value)):
        return [_scalar(item) for item in value]
    return [None]


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def _scalar(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and math.isfinite(value):
        return f"{value:.6g}"
    return str(value)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _plain(value: Any) -> str:
    if isinstance(value, dict | list):
        return json.dumps(value, allow_nan=False)
    return str(value)
