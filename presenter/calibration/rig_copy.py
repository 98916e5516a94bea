"""A copy of a rig file with calibration keys set: the user's comments and layout kept where possible.

    kept = write_rig_copy(Path("lab.toml"), Path("lab-calibrated.toml"),
                          {"eyes.left": {"crosstalk": [0.031, 0.028, 0.04]},
                           "eyes.left.colour": {"gamma": [2.31, 2.2, 2.18]}},
                          remove={"eyes.left.colour": ("response",)})

The copy is the rig's own text with each key's line replaced (a value over several lines included) or,
where the table lacks the key, added after the table's last key; a table the file lacks is added after
its parent table (`[eyes.left.colour]` after `[eyes.left]`'s keys) or at the end. The edited text is
read back with `tomllib` and must equal the rig's data with the changes; where it does not (the file
sets the table with dotted keys or an inline table, which a line edit cannot follow), the copy is
written from the data instead (tomli-w: comments lost) and `write_rig_copy` returns False. The file is
written atomically (`protocol.util.atomic_files`); the source is read, never written, unless it is the
output itself.
"""

from __future__ import annotations

import copy
import json
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import tomli_w

from presenter.errors import CalibrationError, RigError
from presenter.rig.files import MAX_RIG_BYTES
from protocol.schema import load_text
from protocol.util.atomic_files import write_file
from protocol.util.toml_text import inline_short_arrays

__all__ = ["toml_value", "write_rig_copy"]

# A table header: names, dots, quotes and spaces, no comma (so that an array's row `[1, 2]` is none).
_HEADER = re.compile(r"^\s*\[\s*(?P<name>[A-Za-z0-9_.\-\"' ]+?)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^\s*(?P<key>[A-Za-z0-9_\-]+)\s*=")


def toml_value(value: Any) -> str:
    """`value` (a number, string, bool or nested list of them) as TOML text on one line."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    raise TypeError(f"no TOML text for {type(value).__name__}")


def _table_name(line: str) -> str | None:
    match = _HEADER.match(line)
    return None if match is None else ".".join(part.strip().strip("\"'") for part in match["name"].split("."))


def _tables(lines: list[str]) -> dict[str, tuple[int, int]]:
    """Each table's (header line, end line: the next header's, or the file's end)."""
    starts = [(i, name) for i, line in enumerate(lines) if (name := _table_name(line)) is not None]
    ends = [i for i, _ in starts[1:]] + ([len(lines)] if starts else [])
    return {name: (start, end) for (start, name), end in zip(starts, ends, strict=True)}


def _value_end(lines: list[str], start: int, end: int) -> int:
    """The line after the last of the key-value pair that begins at `start` (a value may span lines)."""
    for stop in range(start + 1, end + 1):
        try:
            tomllib.loads("".join(lines[start:stop]))
        except tomllib.TOMLDecodeError:
            continue
        return stop
    return start + 1


def _last_key_end(lines: list[str], header: int, end: int) -> int:
    last = header + 1
    i = header + 1
    while i < end:
        if _KEY.match(lines[i]):
            i = last = _value_end(lines, i, end)
        else:
            i += 1
    return last


def _edit_table(lines: list[str], name: str, keys: Mapping[str, Any], remove: Sequence[str]) -> list[str]:
    tables = _tables(lines)
    if name not in tables:
        parent = name.rsplit(".", 1)[0]
        block = [f"[{name}]\n", *(f"{key} = {toml_value(value)}\n" for key, value in keys.items())]
        if parent in tables and parent != name:
            at = _last_key_end(lines, *tables[parent])
            return [*lines[:at], "\n", *block, *lines[at:]]
        tail = [] if not lines or lines[-1].endswith("\n") else ["\n"]
        return [*lines, *tail, "\n", *block]
    header, end = tables[name]
    out = lines[: header + 1]
    pending = dict(keys)
    i = header + 1
    while i < end:
        match = _KEY.match(lines[i])
        if match is None:
            out.append(lines[i])
            i += 1
            continue
        stop = _value_end(lines, i, end)
        key = match["key"]
        if key in pending:
            indent = lines[i][: len(lines[i]) - len(lines[i].lstrip())]
            out.append(f"{indent}{key} = {toml_value(pending.pop(key))}\n")
        elif key not in remove:
            out.extend(lines[i:stop])
        i = stop
    at = _last_key_end(out, header, len(out))
    added = [f"{key} = {toml_value(value)}\n" for key, value in pending.items()]
    return [*out[:at], *added, *out[at:], *lines[end:]]


def _expected(data: dict[str, Any], changes: Mapping[str, Mapping[str, Any]],
              remove: Mapping[str, Sequence[str]]) -> dict[str, Any]:  # fmt: skip
    expected = copy.deepcopy(data)
    for name in {*changes, *remove}:
        node = expected
        for part in name.split("."):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise CalibrationError(f"rig: {name!r}: {part!r} is not a table")
            node = child
        for key in remove.get(name, ()):
            node.pop(key, None)
        node.update({key: list(value) if isinstance(value, tuple) else value
                     for key, value in changes.get(name, {}).items()})  # fmt: skip
    return expected


def write_rig_copy(
    source: Path,
    output: Path,
    changes: Mapping[str, Mapping[str, Any]],
    *,
    remove: Mapping[str, Sequence[str]] | None = None,
) -> bool:
    """Write `source`'s rig to `output` with `changes` (table -> keys) set and `remove`'s keys dropped;
    True when the rig's text (its comments) was kept, False when it was written afresh from the data."""
    remove = remove or {}
    text = load_text(source, "rig", error=RigError, max_bytes=MAX_RIG_BYTES)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RigError(f"rig '{source}': not valid TOML ({exc})") from None
    expected = _expected(data, changes, remove)
    lines = text.splitlines(keepends=True)
    for name in sorted(dict.fromkeys([*changes, *remove]), key=lambda n: n.count(".")):  # stable: as given
        lines = _edit_table(lines, name, changes.get(name, {}), remove.get(name, ()))
    edited = "".join(lines)
    try:
        kept = tomllib.loads(edited) == expected
    except tomllib.TOMLDecodeError:
        kept = False
    if not kept:
        edited = f"# {source.name} with calibration keys (written afresh: its comments are not kept)\n"
        edited += inline_short_arrays(tomli_w.dumps(expected))
    write_file(output, edited, "rig copy", error=CalibrationError)
    return kept
