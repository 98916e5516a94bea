"""The schema layer: declared records and their field specs, behind messages, rigs, manifests and files.

A record is a frozen, slotted, keyword-only dataclass deriving from `Record` whose fields each carry a
`Spec` in their annotation (`Annotated[int, Int(0, 9)]`); it validates itself when constructed, and
`from_data` / `to_data` convert records to and from JSON- or TOML-shaped dicts. `read_record`,
`load_toml` and `load_json` read files into records with errors naming the file, section and key.
Behind this front door: `records` (the validator), `specs` and `compound_specs` (the field specs),
`files` (file errors), `stimulus_values` (the values that name a stimulus on the wire and in files).
"""

from __future__ import annotations

from protocol.schema.compound_specs import Check, MapOf, Maybe, Nested, TupleOf
from protocol.schema.files import (
    MAX_FILE_BYTES,
    file_message,
    load_json,
    load_text,
    load_toml,
    locate,
    missing_reason,
    parse_json,
    read_record,
    refuse,
    show_value,
)
from protocol.schema.records import (
    FieldInfo,
    Given,
    Record,
    Spec,
    fields_of,
    from_data,
    prepare,
    refusal,
    show,
    to_data,
)
from protocol.schema.specs import (
    Bool,
    Choice,
    EnumOf,
    FilePath,
    Float,
    Int,
    IntOrText,
    Ratio,
    Scalar,
    Text,
    Version,
    format_fraction,
    parse_fraction_text,
)

__all__ = [
    "Bool",
    "Check",
    "Choice",
    "EnumOf",
    "FieldInfo",
    "FilePath",
    "Float",
    "Given",
    "Int",
    "IntOrText",
    "MAX_FILE_BYTES",
    "MapOf",
    "Maybe",
    "Nested",
    "Ratio",
    "Record",
    "Scalar",
    "Spec",
    "Text",
    "TupleOf",
    "Version",
    "fields_of",
    "file_message",
    "format_fraction",
    "from_data",
    "load_json",
    "load_text",
    "load_toml",
    "locate",
    "missing_reason",
    "parse_fraction_text",
    "parse_json",
    "prepare",
    "read_record",
    "refusal",
    "refuse",
    "show",
    "show_value",
    "to_data",
]
