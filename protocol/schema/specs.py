"""The field specs of `protocol.schema` for single values: what one field of a message, rig, manifest
or file accepts.

    Int(lo, hi)                 an integer (true/false and 1.0 are refused)
    Float(lo, hi, lo_open)      a finite number; an integer becomes a float
    Ratio(lo, hi)               an exact rational: 25, 12.5 or "30000/1001" (a Fraction in Python)
    Bool()                      true or false
    Text(min_len, max_len)      a string without control characters (or matching a pattern)
    Choice(options)             one of a fixed set of strings (a Literal)
    EnumOf(enum)                a value of a string enum
    IntOrText(int, text)        an id: an integer or a string
    Scalar()                    a string, a finite number or a boolean (a flat table's values)
    FilePath()                  a path as a file writes it (a Path in Python)
    Version(number)             a file's schema_version: required, exactly `number`

The specs that hold other specs (Maybe, TupleOf, MapOf, Nested, Check) are in
`protocol.schema.compound_specs`. Each spec takes `rule`, words that replace its own description of
what is allowed; `{key}` in a rule stands for the field's name.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import re
import typing
from fractions import Fraction
from pathlib import Path, PurePath
from typing import ClassVar

from protocol.errors import ErrorCode, ValidationError
from protocol.schema.records import Spec, refusal

__all__ = [
    "Bool",
    "Choice",
    "EnumOf",
    "FilePath",
    "Float",
    "Int",
    "IntOrText",
    "Ratio",
    "Scalar",
    "Text",
    "Version",
    "format_fraction",
    "parse_fraction_text",
]


def _is_int(value: object) -> bool:
    return type(value) is int or (isinstance(value, int) and not isinstance(value, bool))


@dataclasses.dataclass(frozen=True, slots=True)
class Int(Spec):
    """An integer in [lo, hi]; true/false and 1.0 are refused."""

    lo: int
    hi: int
    rule: str = ""

    def coerce(self, value: object, path: str) -> object:
        if not _is_int(value):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        if not self.lo <= value <= self.hi:  # type: ignore[operator]  # an int, as checked
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe())
        return value

    def describe(self) -> str:
        return self.rule or f"an integer in [{self.lo}, {self.hi}]"


@dataclasses.dataclass(frozen=True, slots=True)
class Float(Spec):
    """A finite number in [lo, hi] (`(lo` when `lo_open`); integers are accepted and become floats."""

    lo: float
    hi: float
    lo_open: bool = False
    rule: str = ""
    infinite: bool = False  # also take an infinity within [lo, hi] (a prior's sigma: inf turns it off)

    def coerce(self, value: object, path: str) -> object:
        if type(value) is float:
            number = value
        elif _is_int(value) or isinstance(value, float):
            try:
                number = float(value)  # type: ignore[arg-type]  # an int or float, as checked
            except OverflowError:
                raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe()) from None
        else:
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        inside = (self.lo < number <= self.hi) if self.lo_open else (self.lo <= number <= self.hi)
        if not (inside and (math.isfinite(number) or self.infinite)):  # NaN fails every comparison
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe())
        return number

    def describe(self) -> str:
        bracket = "(" if self.lo_open else "["
        return self.rule or f"a {'' if self.infinite else 'finite '}number in {bracket}{self.lo:g}, {self.hi:g}]"


_FRACTION_RE = re.compile(r"\s*(\d{1,12})\s*(?:/\s*(\d{1,12}))?\s*")
_MAX_DENOMINATOR = 1_000_000
_MAX_FLOAT_DENOMINATOR = 1000  # 12.5 is exact; 29.97 is not the NTSC rate, write "30000/1001"


def parse_fraction_text(text: str) -> Fraction | None:
    """'25' or '30000/1001' as an exact Fraction; None when the text is not of that form or divides by 0."""
    match = _FRACTION_RE.fullmatch(text)
    if match is None:
        return None
    num, den = int(match.group(1)), int(match.group(2) or 1)
    if den == 0 or den > _MAX_DENOMINATOR:
        return None
    return Fraction(num, den)


def format_fraction(value: Fraction) -> str:
    """'25' for 25/1, '30000/1001' otherwise."""
    return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"


@dataclasses.dataclass(frozen=True, slots=True)
class Ratio(Spec):
    """An exact rational in [lo, hi] (`(lo` when `lo_open`): an integer, a float that is an exact
    ratio of small numbers (12.5), or a string "30000/1001"; a Fraction in Python."""

    lo: Fraction
    hi: Fraction
    lo_open: bool = False
    rule: str = ""

    def coerce(self, value: object, path: str) -> object:
        if isinstance(value, Fraction):
            number: Fraction | None = value
        elif _is_int(value):
            number = Fraction(typing.cast(int, value))
        elif isinstance(value, float):
            number = Fraction(value) if math.isfinite(value) else None
            if number is None or number.denominator > _MAX_FLOAT_DENOMINATOR:
                allowed = f"{self.describe()}; write inexact rates as a string like '30000/1001'"
                raise refusal(path, value, ErrorCode.OUT_OF_RANGE, allowed)
        elif isinstance(value, str):
            number = parse_fraction_text(value)
        else:
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        if number is None:
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        inside = (self.lo < number <= self.hi) if self.lo_open else (self.lo <= number <= self.hi)
        if not inside:
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe())
        return number

    def describe(self) -> str:
        bracket = "(" if self.lo_open else "["
        return (
            self.rule
            or f"a ratio in {bracket}{format_fraction(self.lo)}, {format_fraction(self.hi)}] such as 25 or '30000/1001'"
        )


@dataclasses.dataclass(frozen=True, slots=True)
class Bool(Spec):
    """true or false (not 0/1)."""

    def coerce(self, value: object, path: str) -> object:
        if not isinstance(value, bool):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        return value

    def describe(self) -> str:
        return "true or false"


# Unicode category Cc is exactly U+0000-U+001F and U+007F-U+009F; a lone surrogate cannot be UTF-8.
_FORBIDDEN = re.compile("[\x00-\x1f\x7f-\x9f\ud800-\udfff]")
_FORBIDDEN_IN_LINES = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\ud800-\udfff]")  # tab and newline allowed
_PATTERNS: dict[str, re.Pattern[str]] = {}


def _compiled(pattern: str) -> re.Pattern[str]:
    compiled = _PATTERNS.get(pattern)
    if compiled is None:
        _PATTERNS[pattern] = compiled = re.compile(pattern)
    return compiled


@dataclasses.dataclass(frozen=True, slots=True)
class Text(Spec):
    """A string of min_len..max_len characters: valid Unicode, no control characters unless `lines`.

    With `pattern`, the whole string must match that regular expression and `rule` says it in words.
    """

    min_len: int
    max_len: int
    lines: bool = False  # allow tab and newline (log and error messages)
    pattern: str = ""
    rule: str = ""

    def coerce(self, value: object, path: str) -> object:
        if not isinstance(value, str):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        if not self.min_len <= len(value) <= self.max_len:
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe(), f"{len(value)} characters")
        if self.pattern:
            if _compiled(self.pattern).fullmatch(value) is None:
                raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe())
            return value
        bad = (_FORBIDDEN_IN_LINES if self.lines else _FORBIDDEN).search(value)
        if bad is not None:
            what = "lone surrogate" if "\ud800" <= bad.group() <= "\udfff" else "control character"
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe(), what)
        return value

    def describe(self) -> str:
        if self.rule:
            return self.rule
        controls = "tab and newline allowed" if self.lines else "no control characters"
        return f"a string of {self.min_len} to {self.max_len} characters ({controls})"


@dataclasses.dataclass(frozen=True, slots=True)
class Choice(Spec):
    """One of a fixed set of option strings (the field's `Literal`); files list them unquoted."""

    options: tuple[str, ...]
    quoted: bool = True

    def coerce(self, value: object, path: str) -> object:
        if not isinstance(value, str):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        if value not in self.options:
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe())
        return value

    def describe(self) -> str:
        return "one of " + ", ".join(f"'{option}'" if self.quoted else option for option in self.options)


@dataclasses.dataclass(frozen=True, slots=True)
class EnumOf(Spec):
    """A value of a string enum; the wire carries the value, Python gets the member."""

    enum_type: type[enum.StrEnum]

    def coerce(self, value: object, path: str) -> object:
        if not isinstance(value, str):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        try:
            return self.enum_type(value)
        except ValueError:
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe()) from None

    def describe(self) -> str:
        return "one of " + ", ".join(f"'{member.value}'" for member in self.enum_type)


@dataclasses.dataclass(frozen=True, slots=True)
class IntOrText(Spec):
    """An id: an integer or a string, each with its own range."""

    integer: Int
    text: Text
    rule: str = ""

    def coerce(self, value: object, path: str) -> object:
        try:
            if isinstance(value, str):
                return self.text.coerce(value, path)
            if _is_int(value):
                return self.integer.coerce(value, path)
        except ValidationError as exc:
            if not self.rule:
                raise
            raise refusal(path, value, ErrorCode(exc.code), self.rule) from None
        raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())

    def describe(self) -> str:
        return self.rule or f"{self.integer.describe()} or {self.text.describe()}"


@dataclasses.dataclass(frozen=True, slots=True)
class Scalar(Spec):
    """A string (at most `max_len` characters), a finite number or a boolean: the values of a flat
    table such as a manifest's provenance."""

    max_len: int = 4096
    rule: str = ""

    def coerce(self, value: object, path: str) -> object:
        if isinstance(value, str):
            if len(value) > self.max_len or "\0" in value:
                raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe())
            return value
        if isinstance(value, bool | int) or (isinstance(value, float) and math.isfinite(value)):
            return value
        raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())

    def describe(self) -> str:
        return self.rule or f"a string of at most {self.max_len} characters, a finite number or a boolean"


@dataclasses.dataclass(frozen=True, slots=True)
class FilePath(Spec):
    """A path as a file or a command line writes it: 1 to `max_len` characters, not blank, no control
    characters; a `Path` in Python (relative ones as written: the reader resolves them)."""

    rule: str = "a path"
    max_len: int = 4096

    def coerce(self, value: object, path: str) -> object:
        if isinstance(value, PurePath):
            return value
        if not isinstance(value, str):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.rule)
        if not value.strip() or len(value) > self.max_len or _FORBIDDEN.search(value) is not None:
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.rule)
        return Path(value)

    def describe(self) -> str:
        return self.rule


@dataclasses.dataclass(frozen=True, slots=True)
class Version(Spec):
    """A file's `schema_version`: required in the file, and exactly `number`."""

    number: int
    rule: str = ""
    required: ClassVar[bool] = True

    def coerce(self, value: object, path: str) -> object:
        if type(value) is not int or value != self.number:
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe())
        return value

    def describe(self) -> str:
        return self.rule or str(self.number)
