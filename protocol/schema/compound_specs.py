"""The field specs of `protocol.schema` that hold other specs (the single values are in `protocol.schema.specs`).

    Maybe(inner)                the inner value, or null (None)
    TupleOf(inner, max_items)   an array (a tuple in Python); with `rule`, refused as a whole
    MapOf(key, value)           a flat table of free keys (a dict in Python)
    Nested(record)              an object or table holding another record
    Check(inner, test, rule)    the inner value, and a test of it that `rule` says in words

Each spec takes `rule`, words that replace its own description of what is allowed; `{key}` in a rule
stands for the field's name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

from protocol.errors import ErrorCode, ValidationError
from protocol.schema.records import Record, Spec, from_data, refusal, show
from protocol.schema.specs import Text

__all__ = ["Check", "MapOf", "Maybe", "Nested", "TupleOf"]


@dataclasses.dataclass(frozen=True, slots=True)
class Maybe(Spec):
    """The inner spec, or null (None). `says_null=False` for TOML files, which have no null: there
    None is what a key left out defaults to, and errors describe only the inner spec."""

    inner: Spec
    says_null: bool = True

    def coerce(self, value: object, path: str) -> object:
        if value is None:
            return None
        try:
            return self.inner.coerce(value, path)
        except ValidationError as exc:
            if not self.says_null:
                raise
            inner = self.inner.describe()
            message = str(exc)
            if exc.field != path or exc.allowed != inner or not message.endswith(inner):
                raise  # an item's or a nested field's own rule
            raise ValidationError(
                message[: -len(inner)] + self.describe(), code=exc.code, field=path, allowed=self.describe()
            ) from None

    def describe(self) -> str:
        inner = self.inner.describe()
        return f"{inner}, or null" if self.says_null else inner


@dataclasses.dataclass(frozen=True, slots=True)
class TupleOf(Spec):
    """A JSON or TOML array of min_items..max_items items of the inner spec (a tuple in Python).

    Without `rule`, a bad item is reported as itself (`stimuli[3]`); with one, the array is refused
    as a whole and the rule says what it holds ("[width, height], whole pixels 1..16384")."""

    inner: Spec
    max_items: int
    min_items: int = 0
    rule: str = ""

    def coerce(self, value: object, path: str) -> object:
        if not isinstance(value, list | tuple):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        count = len(value)
        if count > self.max_items or count < self.min_items:
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe(), f"{count} items")
        try:
            items = tuple(self.inner.coerce(item, f"{path}[{index}]") for index, item in enumerate(value))
        except ValidationError as exc:
            if not self.rule:
                raise
            raise refusal(path, value, ErrorCode(exc.code), self.rule) from None
        unchanged = isinstance(value, tuple) and all(new is old for new, old in zip(items, value, strict=True))
        return value if unchanged else items

    def describe(self) -> str:
        if self.rule:
            return self.rule
        if self.min_items == self.max_items:
            return f"an array of {self.max_items} items, each {self.inner.describe()}"
        least = f"{self.min_items} to " if self.min_items else "at most "
        return f"an array of {least}{self.max_items} items, each {self.inner.describe()}"


@dataclasses.dataclass(frozen=True, slots=True)
class MapOf(Spec):
    """A table of up to `max_items` free keys (each `key`) to values (each `value`): a dict in Python,
    or with `pairs` a tuple of (key, value) pairs in the file's order."""

    key: Text
    value: Spec
    max_items: int
    rule: str = ""
    pairs: bool = False

    def coerce(self, value: object, path: str) -> object:
        if self.pairs and isinstance(value, tuple):
            value = dict(value)
        if not isinstance(value, Mapping):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        if len(value) > self.max_items:
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.describe(), f"{len(value)} keys")
        prefix = f"{path}." if path else ""
        out: dict[str, Any] = {}
        for key, item in value.items():
            if not _accepts(self.key, key):
                raise ValidationError(
                    f"key {show(key)} in '{path}': expected {self.key.describe()}",
                    code=ErrorCode.UNKNOWN_FIELD, field=f"{prefix}{key}", allowed=self.key.describe(),
                )  # fmt: skip
            out[key] = self.value.coerce(item, f"{prefix}{key}")
        return tuple(out.items()) if self.pairs else out

    def describe(self) -> str:
        return self.rule or f"a table of at most {self.max_items} keys, each {self.value.describe()}"


def _accepts(spec: Spec, value: object) -> bool:
    try:
        spec.coerce(value, "")
    except ValidationError:
        return False
    return True


@dataclasses.dataclass(frozen=True, slots=True)
class Nested(Spec):
    """A JSON object or TOML table holding another record (a nested dataclass in Python)."""

    message_type: type[Record]

    def coerce(self, value: object, path: str) -> object:
        if isinstance(value, self.message_type):
            return value
        if not isinstance(value, Mapping):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        return from_data(self.message_type, value, path=path)

    def describe(self) -> str:
        return self.message_type.ALLOWED or f"an object ({self.message_type.__name__})"


@dataclasses.dataclass(frozen=True, slots=True)
class Check(Spec):
    """The inner spec's value, which must also pass `test`; `rule` says both in words (any refusal of
    the inner spec is reported with the rule too)."""

    inner: Spec
    test: Callable[[Any], bool]
    rule: str

    def coerce(self, value: object, path: str) -> object:
        try:
            checked = self.inner.coerce(value, path)
        except ValidationError as exc:
            raise refusal(path, value, ErrorCode(exc.code), self.rule) from None
        if not self.test(checked):
            raise refusal(path, value, ErrorCode.OUT_OF_RANGE, self.rule)
        return checked

    def describe(self) -> str:
        return self.rule
