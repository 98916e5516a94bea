"""The front doors of protocol and its subpackages, as httpx's tests/test_exported_members.py checks its own.

Each `__all__` is sorted, names only what exists, holds every public name its `__init__` binds, and
its classes and functions come from inside protocol; and it matches the list below exactly, so that a
name added to or dropped from a front door is a decision made here, not an accident. A front door that
imports on first use names each export three times (imported under `typing.TYPE_CHECKING`, in
`__all__`, in the table it imports from): the three agree.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import types
from pathlib import Path

import pytest

EXPECTED: dict[str, frozenset[str]] = {
    "protocol": frozenset(
        {
            "Arm",
            "ArmResult",
            "Blank",
            "BlankResult",
            "COMMANDS",
            "CatalogRescanned",
            "CatalogResult",
            "ChecksumMismatchError",
            "ClientError",
            "ClientKeys",
            "ClockSync",
            "Command",
            "CommandError",
            "DEFAULT_COMMANDS",
            "DEFAULT_EVENTS",
            "DecodeError",
            "EVENTS",
            "EYES",
            "EndReason",
            "ErrorCode",
            "ErrorInfo",
            "ErrorReply",
            "Event",
            "Eye",
            "Fixation",
            "FixationState",
            "FrameMissed",
            "FrameShown",
            "Hello",
            "HelloResult",
            "LAYOUTS",
            "LayoutKind",
            "ListCatalog",
            "ListedStimulus",
            "Load",
            "LoadResult",
            "LogEvent",
            "LogLevel",
            "Manifest",
            "OkReply",
            "OnEnd",
            "PROTOCOL_VERSION",
            "Play",
            "PlayResult",
            "PresenterClient",
            "PresenterState",
            "ProtocolError",
            "ROW_PARITIES",
            "Reply",
            "Request",
            "RequestId",
            "RequestTimeoutError",
            "Rescan",
            "RescanResult",
            "Result",
            "RowParity",
            "SeqGap",
            "Shutdown",
            "ShutdownResult",
            "Status",
            "StatusResult",
            "StimulusFormatError",
            "StimulusLoaded",
            "Stop",
            "StopResult",
            "TOPICS",
            "TagError",
            "Time",
            "TimeResult",
            "TrialEnd",
            "TrialId",
            "TrialOnset",
            "UnknownStimulusError",
            "Unload",
            "UnloadResult",
            "ValidationError",
            "read_manifest",
        }
    ),
    "protocol.client": frozenset(
        {
            "ClientKeys",
            "ClockSync",
            "DEFAULT_COMMANDS",
            "DEFAULT_EVENTS",
            "PresenterClient",
            "SeqGap",
            "TimeSample",
            "estimate_offset",
        }
    ),
    "protocol.schema": frozenset(
        {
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
        }
    ),
    "protocol.stimulus": frozenset(
        {
            "BrokenEntry",
            "CATALOG_FILE",
            "CHECKSUM_ALGORITHM",
            "CHECKSUM_ALGORITHMS",
            "COLOR_MATRICES",
            "COLOR_RANGES",
            "Catalog",
            "CatalogEntry",
            "ChecksumMismatch",
            "ChecksumMismatchError",
            "Checksums",
            "ColorMatrix",
            "ColorRange",
            "Description",
            "Detection",
            "EYES",
            "Eye",
            "EyePlanes",
            "ForeignEntry",
            "FrameTiming",
            "IMAGE_SUFFIXES",
            "LAYOUTS",
            "LAYOUT_KINDS",
            "LAYOUT_OPTIONS",
            "Layout",
            "LayoutKind",
            "MANIFEST_SUFFIX",
            "Manifest",
            "ManifestEntry",
            "Media",
            "MediaError",
            "MediaProblem",
            "MovieFacts",
            "PIXEL_FORMATS",
            "ProvenanceValue",
            "ROW_PARITIES",
            "RowParity",
            "SCHEMA_VERSION",
            "SHA256_ALGORITHM",
            "StimulusRef",
            "StreamFacts",
            "StreamRole",
            "StreamSource",
            "UnknownStimulusError",
            "add_to_catalog",
            "aspect_label",
            "catalog_path",
            "check_entry",
            "default_color_matrix",
            "detect_layout",
            "eye_of_title",
            "eye_streams",
            "find_mismatch",
            "frame_digest",
            "frame_timing",
            "image_digest",
            "list_image_frames",
            "manifest_from_toml",
            "manifest_to_toml",
            "movie_facts",
            "native_planes",
            "open_media",
            "open_stream",
            "other_eye",
            "parse_aspect_text",
            "pick_eye_stream",
            "pick_stream",
            "plane_dtype",
            "plane_header",
            "plane_shapes",
            "probe_stream",
            "read_catalog",
            "read_catalog_entries",
            "read_entry_manifest",
            "read_manifest",
            "ref_from_catalog",
            "ref_from_foreign",
            "ref_from_manifest",
            "ref_from_movie",
            "resolve_media",
            "resolve_stimulus",
            "split_stored",
            "stored_frame_size",
            "stream_frame_count",
            "stream_roles",
            "stream_sources",
            "tight_planes",
            "validate_catalog",
            "validate_manifest",
            "verify_checksums",
            "verify_stream",
            "write_catalog",
            "write_manifest",
        }
    ),
    "protocol.testpattern": frozenset(
        {
            "BlockReading",
            "COPY_BOXES",
            "EYE_TINTS",
            "Eye",
            "INDEX_MAX",
            "MAX_SIZE_PX",
            "MIN_HEIGHT_PX",
            "MIN_WIDTH_PX",
            "Tag",
            "decode_tag",
            "find_tags",
            "iter_stereo_frames",
            "make_frame",
            "make_stereo_frames",
            "tag_grid",
        }
    ),
    "protocol.wire": frozenset(
        {
            "Arm",
            "ArmResult",
            "Blank",
            "BlankResult",
            "COMMANDS",
            "CatalogRescanned",
            "CatalogResult",
            "Command",
            "EVENTS",
            "EndReason",
            "ErrorCode",
            "ErrorInfo",
            "ErrorReply",
            "Event",
            "Fixation",
            "FixationState",
            "FrameMissed",
            "FrameShown",
            "Hello",
            "HelloResult",
            "ListCatalog",
            "ListedStimulus",
            "Load",
            "LoadResult",
            "LogEvent",
            "LogLevel",
            "MAX_LIST_ITEMS",
            "MAX_MESSAGE_BYTES",
            "MAX_SAFE_INT",
            "MAX_TIME_S",
            "Message",
            "OkReply",
            "OnEnd",
            "PROTOCOL_VERSION",
            "Play",
            "PlayResult",
            "PresenterState",
            "Reply",
            "Request",
            "RequestId",
            "Rescan",
            "RescanResult",
            "Result",
            "Shutdown",
            "ShutdownResult",
            "Status",
            "StatusResult",
            "StimulusLoaded",
            "Stop",
            "StopResult",
            "TOPICS",
            "Time",
            "TimeResult",
            "TrialEnd",
            "TrialId",
            "TrialOnset",
            "Unload",
            "UnloadResult",
            "decode_event",
            "decode_reply",
            "decode_request",
            "encode_event",
            "encode_reply",
            "encode_request",
            "encode_time_reply",
            "encode_time_request",
            "error_reply",
            "time_reply",
            "time_request_id",
        }
    ),
}
FUTURE_IMPORT = "annotations"  # `from __future__ import annotations` binds it in every module


@pytest.mark.parametrize("package", sorted(EXPECTED))
def test_all_lists_exactly_the_expected_names(package: str) -> None:
    exported = importlib.import_module(package).__all__
    assert len(exported) == len(set(exported)), f"{package}.__all__ names something twice"
    added, dropped = set(exported) - EXPECTED[package], EXPECTED[package] - set(exported)
    assert (sorted(added), sorted(dropped)) == ([], []), f"{package}.__all__: (added, dropped)"


@pytest.mark.parametrize("package", sorted(EXPECTED))
def test_all_is_sorted(package: str) -> None:
    exported = importlib.import_module(package).__all__
    assert exported == sorted(exported)


@pytest.mark.parametrize("package", sorted(EXPECTED))
def test_every_exported_name_exists_and_comes_from_protocol(package: str) -> None:
    module = importlib.import_module(package)
    for name in module.__all__:
        assert hasattr(module, name), f"{package}.__all__ names {name!r}, which it does not have"
        member = getattr(module, name)
        if inspect.isclass(member) or inspect.isfunction(member):
            assert member.__module__.split(".")[0] == "protocol", f"{package}.{name} comes from {member.__module__}"


@pytest.mark.parametrize("package", sorted(EXPECTED))
def test_every_public_name_the_front_door_binds_is_exported(package: str) -> None:
    module = importlib.import_module(package)
    public = {
        name
        for name, value in vars(module).items()
        if not name.startswith("_") and name != FUTURE_IMPORT and not isinstance(value, types.ModuleType)
    }
    assert sorted(public - set(module.__all__)) == [], f"{package} binds public names it does not export"


LAZY_FRONT_DOORS = ("protocol", "protocol.stimulus")  # import on first use: protocol.util.lazy_exports


def type_checking_imports(package: str) -> dict[str, tuple[str, ...]]:
    """The names the `if typing.TYPE_CHECKING:` block of `package`'s `__init__` imports, by module."""
    path = Path(importlib.import_module(package).__file__ or "")
    tree = ast.parse(path.read_text(encoding="utf-8"))
    blocks = [
        node for node in tree.body if isinstance(node, ast.If) and ast.unparse(node.test) == "typing.TYPE_CHECKING"
    ]
    assert len(blocks) == 1, f"{path}: expected one `if typing.TYPE_CHECKING:` block"
    return {
        node.module or "": tuple(alias.name for alias in node.names)
        for node in blocks[0].body
        if isinstance(node, ast.ImportFrom)
    }


@pytest.mark.parametrize("package", LAZY_FRONT_DOORS)
def test_a_lazy_front_door_imports_on_first_use_what_mypy_sees(package: str) -> None:
    module = importlib.import_module(package)
    seen_by_mypy = type_checking_imports(package)
    assert vars(module)["_EXPORTS"] == seen_by_mypy
    assert sorted(name for names in seen_by_mypy.values() for name in names) == module.__all__
    assert set(module.__all__) <= set(dir(module))
    for source, names in seen_by_mypy.items():
        for name in names:
            assert getattr(module, name) is getattr(importlib.import_module(source), name)


def test_a_lazy_front_door_refuses_an_unknown_name_and_still_reaches_its_modules() -> None:
    import protocol.stimulus

    with pytest.raises(AttributeError, match="'protocol.stimulus' has no attribute 'Catalogue'"):
        _ = protocol.stimulus.Catalogue
    from protocol.stimulus import catalog

    assert catalog.read_catalog is protocol.stimulus.read_catalog
