"""Files on the schema layer: read a TOML or JSON file's data into a record, with errors that name
the file, the section and the key.

`read_record(Rig, data, kind="rig", path="lab2.toml", error=RigError)` is `protocol.schema.from_data`
whose `ValidationError` (code, field, allowed) becomes one line for a person editing the file:

    rig 'lab2.toml' [output] mode = 'quadbuffer': expected one of quad-buffer, dual-projector, ...
    catalog 'stim/catalog.toml' [stimulus #2.media]: unknown key 'sound'; allowed keys: file, left, right
    stimulus manifest 'a.stim.toml': missing key 'fps'; expected a positive frame rate up to 1000 ...

The field's dotted path gives the section and the key (`stimulus[1].media.file` is key `file` of
`[stimulus #2.media]`); the value is shown as the file spells it. `file_message` does the same for
a refusal raised after reading (a rule across sections). `load_toml` reads a TOML file, refusing a
missing, unreadable or malformed one with the same kind of message.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import stat
import tomllib
from collections.abc import Callable, Mapping
from fractions import Fraction
from pathlib import Path
from typing import Any, TypeVar

from protocol.errors import ErrorCode, StimulusFormatError, ValidationError
from protocol.schema.records import Record, from_data

__all__ = [
    "MAX_FILE_BYTES",
    "file_message",
    "load_json",
    "load_text",
    "load_toml",
    "locate",
    "missing_reason",
    "parse_json",
    "read_record",
    "refuse",
    "show_value",
]

_R = TypeVar("_R", bound=Record)
_MISSING = object()
_SHOWN_CHARS = 100
MAX_FILE_BYTES = 256 << 20  # the largest JSON or TOML file read (a feature file of hours of frames fits)


def read_record(
    record_type: type[_R],
    data: Mapping[str, Any],
    *,
    kind: str,
    path: Path | str,
    error: Callable[[str], Exception] = StimulusFormatError,
    given: Mapping[str, object] | None = None,
    at: str = "",
) -> _R:
    """`from_data(record_type, data)`; a refusal is raised as `error(message)` naming the file (`kind`
    and `path`), the section and the key. `at` is the data's own place in the file ("stimulus[2]")."""
    try:
        return from_data(record_type, data, path=at, given=given)
    except ValidationError as exc:
        raise error(file_message(exc, kind=kind, path=path, data=data, at=at)) from None


def refuse(
    data: object,
    field: str,
    code: ErrorCode,
    allowed: str,
    *,
    kind: str,
    path: Path | str,
    error: Callable[[str], Exception] = StimulusFormatError,
    at: str = "",
) -> Exception:
    """`error(message)` for a rule a reader checks beyond the records (a file that must exist, a key
    that needs another): `field` (under `at`) of the file's `data` breaks it, `allowed` says what is."""
    full = f"{at}.{field}" if at and field else at or field
    exc = ValidationError(f"field '{full}': expected {allowed}", code=code, field=full, allowed=allowed)
    return error(file_message(exc, kind=kind, path=path, data=data, at=at))


def file_message(exc: ValidationError, *, kind: str, path: Path | str, data: object, at: str = "") -> str:
    """The refusal `exc` of a file's `data` in the file's words (see the module docstring). `at` is
    the path of `data` within the file (fields of `exc` start with it)."""
    inner = exc.field[len(at) :].lstrip(".") if at and exc.field.startswith(at) else exc.field
    parts, value = locate(data, inner)
    if at:
        parts = locate(None, at)[0] + parts
    if isinstance(value, Mapping) and exc.code in (ErrorCode.OUT_OF_RANGE, ErrorCode.MISSING_FIELD):
        section = _section(parts)  # a rule about a whole table: `[actor #2]: expected exactly one of ...`
        return f"{kind} '{path}'" + (f" [{section}]" if section else "") + f": expected {exc.allowed}"
    key = ""
    if parts and isinstance(parts[-1], int) and len(parts) > 1 and isinstance(parts[-2], str):
        key = f"{parts[-2]}[{parts[-1]}]"  # an item of an array of values: checksums' left[3]
        parts = parts[:-2]
    elif parts and isinstance(parts[-1], str):
        key = parts[-1]
        parts = parts[:-1]
    section = _section(parts)
    where = f"{kind} '{path}'" + (f" [{section}]" if section else "")
    if exc.code == ErrorCode.UNKNOWN_FIELD:
        what = f"section [{_section([*parts, key])}]" if isinstance(value, Mapping) else f"key {key!r}"
        return f"{where}: unknown {what}; allowed keys: {exc.allowed}"
    if exc.code == ErrorCode.MISSING_FIELD and value is _MISSING:
        return f"{where}: missing key {key!r}; expected {exc.allowed}"
    if value is _MISSING:
        return f"{where} {key}: expected {exc.allowed}"
    return f"{where} {key} = {show_value(value)}: expected {exc.allowed}"


def locate(data: object, field: str) -> tuple[list[str | int], object]:
    """The parts of a dotted field path (`stimulus[1].media.file` -> ['stimulus', 1, 'media', 'file'])
    and the value there in `data` (a sentinel where there is none). A key that holds dots itself
    (`provenance` keys may) is matched against the keys the data has."""
    parts: list[str | int] = []
    node = data
    rest = field
    while rest:
        if rest.startswith("["):
            close = rest.find("]")
            text = rest[1:close] if close > 0 else ""
            if not text.isdigit():
                parts.append(rest)
                return parts, _MISSING
            index = int(text)
            parts.append(index)
            node = node[index] if isinstance(node, list | tuple) and index < len(node) else _MISSING
            rest = rest[close + 1 :].removeprefix(".")
            continue
        key = _key_at(node, rest)
        parts.append(key)
        node = node.get(key, _MISSING) if isinstance(node, Mapping) else _MISSING
        rest = rest[len(key) :].removeprefix(".")
    return parts, node


def _key_at(node: object, rest: str) -> str:
    if isinstance(node, Mapping):
        keys = [
            k for k in node if isinstance(k, str) and rest.startswith(k) and rest[len(k) : len(k) + 1] in ("", ".", "[")
        ]
        if keys:
            return max(keys, key=len)
    match = re.match(r"[^.\[]*", rest)
    return match.group() if match else rest


def _section(parts: list[str | int]) -> str:
    """['stimulus', 0, 'media'] -> 'stimulus #1.media' (entries of an array of tables counted from 1)."""
    names: list[str] = []
    for part in parts:
        if isinstance(part, int) and names:
            names[-1] = f"{names[-1]} #{part + 1}"
        else:
            names.append(str(part))
    return ".".join(names)


def show_value(value: object) -> str:
    """A value as the file would spell it (true, [1, 2], '30000/1001'), cut to a readable length."""
    text = _spelled(value)
    return text if len(text) <= _SHOWN_CHARS else text[: _SHOWN_CHARS - 3] + "..."


def _spelled(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, Fraction):
        return str(value.numerator) if value.denominator == 1 else repr(f"{value.numerator}/{value.denominator}")
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_spelled(item) for item in value[:20]) + (", ...]" if len(value) > 20 else "]")
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{key} = {_spelled(item)}" for key, item in list(value.items())[:20]) + "}"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _read_bounded(path: Path, kind: str, error: Callable[[str], Exception], max_bytes: int) -> bytes:
    """The file's bytes, its size checked before a byte is read: a huge (or sparse) file, a FIFO or a
    device named as a data file is refused without reading it, and at most `max_bytes + 1` are ever read
    (a file that grows meanwhile is refused too)."""
    try:
        if not stat.S_ISREG(path.stat().st_mode):
            raise error(f"{kind} '{path}': not a regular file: expected a file of at most {max_bytes} bytes")
        with path.open("rb") as handle:
            size = os.fstat(handle.fileno()).st_size
            if size > max_bytes:
                raise error(f"{kind} '{path}': {size} bytes: expected a file of at most {max_bytes} bytes "
                            "(nothing of it was read)")  # fmt: skip
            data = handle.read(max_bytes + 1)
    except FileNotFoundError:
        raise error(f"{kind} '{path}': file not found") from None
    except OSError as exc:
        raise error(f"{kind} '{path}': {missing_reason(path, exc)}") from None
    if len(data) > max_bytes:
        raise error(f"{kind} '{path}': more than {max_bytes} bytes: expected a file of at most {max_bytes} bytes")
    return data


def missing_reason(path: Path, exc: OSError | None = None, *, folder: bool = False) -> str:
    """Why `path` is no usable file (or `folder`), in words: not found, a symlink loop, the other kind,
    or the system's reason; `exc` is the error that opening it raised, if any."""
    if exc is None:
        try:
            mode = path.stat().st_mode
        except OSError as raised:
            exc = raised
        else:
            if folder and not stat.S_ISDIR(mode):
                return f"'{path}' is not a folder"
            if not folder and not stat.S_ISREG(mode):
                return f"'{path}' is a folder, not a file" if stat.S_ISDIR(mode) else f"'{path}' is not a regular file"
            return f"'{path}' is there"
    if exc.errno == errno.ELOOP:
        return f"'{path}' is a symbolic link loop (it leads back to itself): expected a link to an existing file"
    if isinstance(exc, FileNotFoundError):
        return f"there is no {'folder' if folder else 'file'} '{path}'"
    return f"cannot be read ({exc.strerror or exc})"


def load_toml(
    path: Path, kind: str, *, error: Callable[[str], Exception] = StimulusFormatError, max_bytes: int = MAX_FILE_BYTES
) -> dict[str, Any]:
    """Read a TOML file; a missing, unreadable, oversized (past `max_bytes`, checked before reading) or
    malformed file is `error(message)` naming `kind` and `path`."""
    text = _utf8(_read_bounded(path, kind, error, max_bytes), kind, path, error, "utf-8")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{kind} '{path}': not valid TOML ({exc})") from None
    except RecursionError:
        raise error(f"{kind} '{path}': nested too deeply: expected arrays and tables a few levels deep") from None


def load_text(
    path: Path, kind: str, *, error: Callable[[str], Exception] = StimulusFormatError, max_bytes: int = MAX_FILE_BYTES
) -> str:
    """Read a UTF-8 text file (a CSV: a byte-order mark is dropped), bounded as `load_toml` reads."""
    return _utf8(_read_bounded(path, kind, error, max_bytes), kind, path, error, "utf-8-sig")


def load_json(
    path: Path, kind: str, *, error: Callable[[str], Exception] = StimulusFormatError, max_bytes: int = MAX_FILE_BYTES
) -> Any:
    """Read a JSON file; a missing, unreadable, oversized, non-UTF-8, malformed or too deeply nested
    file, or one with a number that is not finite (NaN, Infinity, 1e999), is `error(message)` naming
    `kind` and `path`."""
    text = _utf8(_read_bounded(path, kind, error, max_bytes), kind, path, error, "utf-8-sig")
    return parse_json(text, f"{kind} '{path}'", error=error)


def _utf8(data: bytes, kind: str, path: Path, error: Callable[[str], Exception], encoding: str) -> str:
    """`data` as text (`encoding`: utf-8, or utf-8-sig where a byte-order mark may lead), else `error`."""
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise error(f"{kind} '{path}': not UTF-8 text ({exc.reason} at byte {exc.start})") from None


def parse_json(text: str, where: str, *, error: Callable[[str], Exception] = StimulusFormatError) -> Any:
    """`json.loads` with the refusals of `load_json`, each `error(message)` starting with `where`."""
    try:
        return json.loads(text, parse_constant=_no_constant, parse_float=_finite_float)
    except _NotFinite as exc:
        raise error(f"{where}: the number {exc} is not finite: expected finite numbers") from None
    except json.JSONDecodeError as exc:
        raise error(f"{where}: not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
    except RecursionError:
        raise error(f"{where}: nested too deeply: expected arrays and objects a few levels deep") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise error(f"{where}: not valid JSON ({exc})") from None


class _NotFinite(ValueError):
    pass


def _no_constant(name: str) -> Any:
    raise _NotFinite(name)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _NotFinite(text)
    return value
