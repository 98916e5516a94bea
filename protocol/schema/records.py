"""Declared records and the one validator behind messages, rigs, manifests, catalogs and authoring files.

A record is a frozen, slotted, keyword-only dataclass deriving from `Record` whose fields each carry
one `Spec` (the concrete specs are in `protocol.schema.specs`) in their annotation, with their default and a
comment or docstring saying what they mean:

    start_frame: Annotated[int, Int(0, MAX_FRAME_INDEX)] = 0

Specs in annotations are evaluated in the class's namespace first: build one that needs a module
name inside a function (a lambda's test) as a module constant, not inside the annotation.

The spec says which values a field takes and normalises them (`coerce`): an integer given for a
number becomes a float, a list for a tuple field a tuple, a mapping for a nested record that record.
Records validate themselves when constructed, so one built in Python obeys the same ranges as one
read from outside, and `from_data` / `to_data` convert between records and JSON- or TOML-shaped
dicts. Every refusal is a `ValidationError` carrying the protocol's error contract:

    code     bad_type, out_of_range, unknown_field or missing_field (`protocol.errors.ErrorCode`)
    field    the dotted path of the value: `fixation.radius`, `stimuli[3].fps`, `eyes.left.scale`
    allowed  what the spec allows, in words (the same words go into PROTOCOL.md and file errors)

The wire sends these as they are (`protocol.wire.fields`); a file reader turns them into a message
naming the file, the section and the key (`protocol.schema.files`).
"""

from __future__ import annotations

import dataclasses
import enum
import typing
from collections.abc import Callable, Mapping
from fractions import Fraction
from pathlib import PurePath
from typing import Any, ClassVar, TypeVar

from protocol.errors import ErrorCode, ValidationError

__all__ = [
    "FieldInfo",
    "Given",
    "Record",
    "Spec",
    "fields_of",
    "from_data",
    "prepare",
    "refusal",
    "show",
    "to_data",
]


def show(value: object, limit: int = 60) -> str:
    """`repr` of a bad value for an error message, cut to `limit` characters."""
    try:
        text = repr(value)
    except ValueError:  # an int beyond Python's int_max_str_digits
        text = f"<an integer of {typing.cast(int, value).bit_length()} bits>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def refusal(path: str, value: object, code: ErrorCode, allowed: str, what: str = "") -> ValidationError:
    """The error for a value at `path` that its spec refuses. In `allowed`, `{key}` stands for the
    field's own name (a rule such as "a number, 0 < {key} <= 1000" reads as the file spells it)."""
    if "{key}" in allowed:
        allowed = allowed.replace("{key}", path.rpartition(".")[2].partition("[")[0])
    name = path or "message"
    detail = f" ({what})" if what else ""
    return ValidationError(
        f"field '{name}' = {show(value)}{detail}: expected {allowed}", code=code, field=path, allowed=allowed
    )


class Spec:
    """What one field accepts. Subclasses implement `coerce` and `describe`.

    `required` makes a field required in data even though the class gives it a default (a file's
    `schema_version`: the reader insists on it, code that builds the record need not repeat it)."""

    __slots__ = ()
    required: ClassVar[bool] = False

    def coerce(self, value: object, path: str) -> object:
        """The normalised value, or a ValidationError naming `path`."""
        raise NotImplementedError

    def describe(self) -> str:
        """What is allowed, in words (goes into errors' `allowed` and into PROTOCOL.md)."""
        raise NotImplementedError


@dataclasses.dataclass(frozen=True, slots=True)
class Given(Spec):
    """A field the reader supplies (`from_data(..., given=...)`), never read from the data: the file a
    rig was read from, for example. Values built in Python are taken as they are."""

    what: str = "set by the reader"

    def coerce(self, value: object, path: str) -> object:
        return value

    def describe(self) -> str:
        return self.what


class Record:
    """Base of every declared record: validates (and normalises) its fields when constructed.

    `ALLOWED` is how a nested record is described where one is expected ("a table" in TOML files);
    empty: "an object (ClassName)"."""

    __slots__ = ()
    ALLOWED: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for info in fields_of(type(self)):
            value = getattr(self, info.name)
            normalised = info.spec.coerce(value, info.name)
            if normalised is not value:
                object.__setattr__(self, info.name, normalised)  # frozen: normalise in place once
        self.check()

    def check(self) -> None:
        """Cross-field rules (end after start, ...); raise ValidationError. Override where needed."""

    @classmethod
    def label(cls) -> str:
        """How errors name a record of this class ("'play'" for a command, else the class name)."""
        return cls.__name__


@dataclasses.dataclass(frozen=True, slots=True)
class FieldInfo:
    """One record field: its name, spec and whether data must carry it.

    `default` is the default value as the spec normalises it (None for a required field);
    `factory`, where the class gives a default factory, makes a fresh default each time."""

    name: str
    spec: Spec
    required: bool
    default: object = None
    factory: Callable[[], object] | None = None
    given: bool = False


_FIELDS: dict[type, tuple[FieldInfo, ...]] = {}
_NAMES: dict[type, frozenset[str]] = {}  # the keys data may hold
# What `from_data` reads (name, the spec's coerce, the field) and what `to_data` writes, per class:
# plain tuples, because a message's every field goes through them on the wire.
_READ: dict[type, tuple[tuple[str, Callable[[object, str], object], FieldInfo], ...]] = {}
_WRITTEN: dict[type, tuple[str, ...]] = {}
_GIVEN: dict[type, tuple[FieldInfo, ...]] = {}


def fields_of(record_type: type[Record]) -> tuple[FieldInfo, ...]:
    """The fields of a record class with their specs, in declaration order (computed once per class)."""
    cached = _FIELDS.get(record_type)
    if cached is not None:
        return cached
    hints = typing.get_type_hints(record_type, include_extras=True)
    infos = []
    for field in dataclasses.fields(record_type):  # type: ignore[arg-type]
        specs = [meta for meta in getattr(hints[field.name], "__metadata__", ()) if isinstance(meta, Spec)]
        if len(specs) != 1:
            raise TypeError(f"{record_type.__name__}.{field.name} needs exactly one Spec in Annotated[...]")
        spec = specs[0]
        factory = None if field.default_factory is dataclasses.MISSING else field.default_factory
        required = field.default is dataclasses.MISSING and factory is None
        default = None if required or factory is not None else spec.coerce(field.default, field.name)
        infos.append(FieldInfo(name=field.name, spec=spec, required=required or spec.required,
                               default=default, factory=factory, given=isinstance(spec, Given)))  # fmt: skip
    _FIELDS[record_type] = result = tuple(infos)
    _NAMES[record_type] = frozenset(info.name for info in result if not info.given)
    _READ[record_type] = tuple((info.name, info.spec.coerce, info) for info in result if not info.given)
    _WRITTEN[record_type] = tuple(info.name for info in result if not info.given)
    _GIVEN[record_type] = tuple(info for info in result if info.given)
    return result


def prepare(*record_types: type[Record]) -> None:
    """Compute now the field tables of these classes and of every record nested in them, so that the
    first record of a kind is read as fast as the rest (a session's first `play` must not pay for
    type introspection)."""
    for record_type in record_types:
        for info in fields_of(record_type):
            for nested in _nested_types(info.spec):
                prepare(nested)


def _nested_types(spec: Spec) -> tuple[type[Record], ...]:
    inner = getattr(spec, "inner", None)
    if isinstance(inner, Spec):
        return _nested_types(inner)
    nested = getattr(spec, "message_type", None)
    return (nested,) if isinstance(nested, type) else ()


# Values that go into data as they are (an enum member or a tuple is converted; see _data_value).
_PLAIN_TYPES = frozenset({int, float, str, bool, type(None)})


def to_data(record: Record) -> dict[str, Any]:
    """The record as a JSON-ready dict (tuples as lists, nested records as dicts, enums as values,
    fractions as 25 or "30000/1001", paths as strings);
    the fields a reader supplies (`Given`) are left out."""
    names = _WRITTEN.get(type(record))
    if names is None:
        fields_of(type(record))
        names = _WRITTEN[type(record)]
    data: dict[str, Any] = {}
    for name in names:
        value = getattr(record, name)
        data[name] = value if type(value) in _PLAIN_TYPES else _data_value(value)
    return data


def _data_value(value: object) -> object:
    """A value that is not plain (see `_PLAIN_TYPES`) as data; the wire's common cases first."""
    kind = type(value)
    if kind is tuple or kind is list:
        return [item if type(item) in _PLAIN_TYPES else _data_value(item) for item in value]  # type: ignore[attr-defined]
    if isinstance(value, Record):
        return to_data(value)
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, Fraction):  # as a file writes a rate: 25, or "30000/1001"
        return value.numerator if value.denominator == 1 else f"{value.numerator}/{value.denominator}"
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, Mapping):
        return {key: item if type(item) in _PLAIN_TYPES else _data_value(item) for key, item in value.items()}
    if isinstance(value, tuple | list):  # a subclass (a named tuple)
        return [item if type(item) in _PLAIN_TYPES else _data_value(item) for item in value]
    return value


_R = TypeVar("_R", bound=Record)


def from_data(
    record_type: type[_R],
    obj: Mapping[str, object],
    *,
    path: str = "",
    envelope: frozenset[str] = frozenset(),
    given: Mapping[str, object] | None = None,
) -> _R:
    """Build `record_type` from a decoded JSON object or TOML table, ignoring the `envelope` keys.

    Unknown keys are refused first (a misspelt field is reported as itself, not as the field it
    misses), then missing required fields, then each value against its spec, then the cross-field
    rules (`check`). Each value is checked once: the record is assembled from the checked values
    without running the constructor's validation a second time. `given` supplies the `Given` fields.
    """
    fields = _READ.get(record_type)
    if fields is None:
        fields_of(record_type)
        fields = _READ[record_type]
    names = _NAMES[record_type]
    prefix = f"{path}." if path else ""
    for key in obj:
        if key not in names and key not in envelope:
            allowed = ", ".join(sorted(names)) or "no fields"
            raise ValidationError(
                f"unknown field {show(prefix + key)} in {record_type.label()}: allowed fields are {allowed}",
                code=ErrorCode.UNKNOWN_FIELD,
                field=f"{prefix}{key}",
                allowed=allowed,
            )
    record = object.__new__(record_type)
    set_field = object.__setattr__
    for name, coerce, info in fields:
        if name in obj:
            value = coerce(obj[name], prefix + name)
        elif info.required:
            raise ValidationError(
                f"missing field '{prefix}{name}' in {record_type.label()}: expected {info.spec.describe()}",
                code=ErrorCode.MISSING_FIELD,
                field=f"{prefix}{name}",
                allowed=info.spec.describe(),
            )
        elif info.factory is not None:
            value = info.factory()
        else:
            value = info.default
        set_field(record, name, value)
    for info in _GIVEN[record_type]:
        set_field(record, info.name, _given(record_type, info, given))
    try:
        record.check()
    except ValidationError as exc:  # a cross-field rule: put the nested path in front
        if prefix and not exc.field.startswith(prefix):
            exc.field = f"{prefix}{exc.field}" if exc.field else path  # "": the record as a whole
        raise
    return record


def _given(record_type: type[Record], info: FieldInfo, given: Mapping[str, object] | None) -> object:
    if given is not None and info.name in given:
        return given[info.name]
    if info.required:
        raise TypeError(f"from_data({record_type.__name__}, ...) needs given={{'{info.name}': ...}}")
    return info.factory() if info.factory is not None else info.default
