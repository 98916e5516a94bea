"""The one JSON reader and writer of both programs' own files (poses, cameras, animations, projects).

    data = read_json(path, "pose file", error=ModelError)       # "-" reads standard input
    write_json(path, data, "pose file", error=ModelError)       # atomic (protocol.util.atomic_files)
    print(dumps(summary))                                         # the text of both, and of `--json`

Reading is bounded as `protocol.schema.load_json` reads every data file (size checked before a
byte is read, UTF-8, nesting depth, finite numbers). Every failure is `error(message)`, the message
naming what was read or written and the file: `reading pose file 'a.json': not valid JSON (...)`.
JSON text is indented by two spaces, NaN and infinity refused (they are not JSON).
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from protocol.schema import load_json, parse_json
from protocol.util.atomic_files import write_file

__all__ = ["dumps", "read_json", "write_json"]

ErrorClass = Callable[[str], Exception]


def dumps(data: Any) -> str:
    """`data` as the JSON text every file and `--json` result is written in (no trailing newline)."""
    return json.dumps(data, indent=2, allow_nan=False)


def read_json(path: str | os.PathLike[str], what: str, *, error: ErrorClass) -> Any:
    """Parse the JSON file `path` (standard input for "-"); `what` names it in errors ("pose file")."""
    if str(path) == "-":
        try:
            text = sys.stdin.read()
        except (OSError, UnicodeDecodeError) as exc:
            raise error(f"reading {what} from standard input: {exc}") from exc
        return parse_json(text, f"reading {what} from standard input", error=error)
    return load_json(Path(path), f"reading {what}", error=error)


def write_json(path: str | os.PathLike[str], data: Any, what: str, *, error: ErrorClass) -> None:
    """Write `data` to `path` as JSON (`dumps` and a newline), atomically; `what` names it in errors."""
    try:
        text = dumps(data) + "\n"
    except (TypeError, ValueError) as exc:  # a value JSON has no form for (NaN, an object)
        raise error(f"writing {what} '{path}': {exc}") from exc
    write_file(path, text, what, error=error)
