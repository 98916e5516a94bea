"""Small file helpers of the model, IK and animation code: atomic writes and the commands' JSON.

`write_atomic` writes a temporary file beside the target and renames it into place, so a reader
never sees half a file. `read_json("-")` reads standard input. Errors are the caller's error class
(a `ModelError` by default) naming the file and what went wrong.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from authoring.errors import AuthoringError, ModelError
from protocol.schema import parse_json

__all__ = ["dumps", "read_json", "read_text", "write_atomic", "write_json"]


def write_atomic(path: str | Path, payload: bytes | str, what: str, error: type[AuthoringError] = ModelError) -> None:
    """Write `payload` to `path` through a temporary file renamed into place."""
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    try:
        if isinstance(payload, str):
            tmp.write_text(payload, encoding="utf-8")
        else:
            tmp.write_bytes(payload)
        tmp.replace(p)
    except OSError as exc:
        raise error(f"writing {what} {str(p)!r}: {exc.strerror}") from exc


def read_text(path: str | Path, what: str, error: type[AuthoringError] = ModelError) -> str:
    """A UTF-8 text file (or stdin for "-"); `what` names it in errors (e.g. "pose file")."""
    try:
        return sys.stdin.read() if str(path) == "-" else Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"reading {what} {str(path)!r}: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise error(f"reading {what} {str(path)!r}: not UTF-8 text ({exc.reason})") from exc


def read_json(path: str | Path, what: str, error: type[AuthoringError] = ModelError) -> Any:
    """Parse a JSON file (or stdin for "-")."""
    text = read_text(path, what, error)
    return parse_json(text, f"reading {what} {str(path)!r}", error=error)


def dumps(data: Any) -> str:
    return json.dumps(data, indent=1, allow_nan=False)


def write_json(path: str | Path, data: Any, what: str) -> None:
    write_atomic(path, dumps(data) + "\n", what)
