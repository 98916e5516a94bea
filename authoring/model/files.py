"""Reading the model's text files (DOF tables, VRML graphs): UTF-8, standard input for "-".

Errors are the caller's error class (a `ModelError` by default) naming the file and what went wrong.
JSON files are read and written with `protocol.util.json_files`, other files written with
`protocol.util.atomic_files`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from authoring.errors import AuthoringError, ModelError

__all__ = ["read_text"]


def read_text(path: str | Path, what: str, error: type[AuthoringError] = ModelError) -> str:
    """A UTF-8 text file (or stdin for "-"); `what` names it in errors (e.g. "pose file")."""
    try:
        return sys.stdin.read() if str(path) == "-" else Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"reading {what} {str(path)!r}: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise error(f"reading {what} {str(path)!r}: not UTF-8 text ({exc.reason})") from exc
