"""What `authoring catalog list` shows: one row per catalog entry, readable or not.

`list_catalog(folder)` reads `catalog.toml` (a catalog that cannot be read at all is an error) and
makes an `EntryRow` per entry:

- an entry with a manifest: the manifest's layout, eye size, frame rate, frame count, codec and
  provenance (every field `"manifest"`);
- a foreign entry (no manifest): what the catalog says (`"catalog"`); a field it leaves out is probed
  from the media without decoding (`"probe"`, see `authoring.catalog.probe`), or `"unknown"` where the
  media cannot say (an image folder has no frame rate);
- an entry that cannot be read (a broken manifest, a missing manifest or media file, media FFmpeg
  cannot open): a row with `error` set and the rest unknown, so one bad entry never hides the others.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

from authoring.catalog.probe import eye_geometry, probe_media
from authoring.errors import AuthoringError
from protocol.errors import ProtocolError
from protocol.schema import format_fraction
from protocol.stimulus import (
    Catalog,
    CatalogEntry,
    ForeignEntry,
    Layout,
    ProvenanceValue,
    check_entry,
    read_catalog,
    read_entry_manifest,
)

__all__ = ["FIELDS", "EntryRow", "FieldSource", "entry_row", "layout_text", "list_catalog", "provenance_summary"]

FieldSource = Literal["manifest", "catalog", "probe", "unknown"]
FIELDS = ("eye_size", "display_aspect", "frame_rate", "frame_count", "codec")

# provenance keys that say where a stimulus came from, the first present one is summarised
_SOURCE_KEYS = ("scene", "source_recording", "source", "animation", "model")
_SUMMARY_VALUE_CHARS = 48


@dataclass(frozen=True, slots=True, kw_only=True)
class EntryRow:
    """One listed stimulus. `sources` says where each of `FIELDS` came from; `error` marks an unreadable entry."""

    id: str
    kind: Literal["manifest", "foreign"]
    layout: Layout | None = None
    swap_eyes: bool = False
    eye_size: tuple[int, int] | None = None
    display_aspect: Fraction | None = None  # one eye's shown width / height
    frame_rate: Fraction | None = None
    frame_count: int | None = None
    codec: str | None = None
    provenance: Mapping[str, ProvenanceValue] = field(default_factory=dict)
    sources: Mapping[str, FieldSource] = field(default_factory=dict)
    error: str | None = None

    @property
    def duration_s(self) -> float | None:
        if self.frame_rate is None or self.frame_count is None:
            return None
        return float(self.frame_count / self.frame_rate)

    def source_of(self, name: str) -> FieldSource:
        return self.sources.get(name, "unknown")

    def to_json(self) -> dict[str, Any]:
        """The row as plain JSON values (fps as a float and exactly, as "num/den")."""
        layout: dict[str, str | bool] | None = None
        if self.layout is not None:
            layout = {"kind": self.layout.kind, "swap_eyes": self.swap_eyes}
            for key, value in (("left_rows", self.layout.left_rows), ("first_eye", self.layout.first_eye)):
                if value is not None:
                    layout[key] = value
        return {
            "id": self.id,
            "kind": self.kind,
            "layout": layout,
            "eye_size": None if self.eye_size is None else list(self.eye_size),
            "display_aspect": None if self.display_aspect is None else format_fraction(self.display_aspect),
            "fps": None if self.frame_rate is None else float(self.frame_rate),
            "fps_exact": None if self.frame_rate is None else format_fraction(self.frame_rate),
            "frame_count": self.frame_count,
            "duration_s": self.duration_s,
            "codec": self.codec,
            "provenance": dict(self.provenance),
            "provenance_summary": provenance_summary(self.provenance) if self.kind == "manifest" else None,
            "field_sources": {name: self.source_of(name) for name in FIELDS},
            "error": self.error,
        }


def list_catalog(folder: Path | str) -> tuple[Catalog, tuple[EntryRow, ...]]:
    """The catalog of `folder` and a row per entry; only a catalog.toml that cannot be read raises."""
    folder = Path(folder)
    catalog = read_catalog(folder, check_files=False)
    return catalog, tuple(entry_row(folder, index, entry) for index, entry in enumerate(catalog.entries))


def entry_row(folder: Path, index: int, entry: CatalogEntry) -> EntryRow:
    """The row of the `index`-th (from 0) entry of the catalog in `folder`; problems become `error`."""
    kind: Literal["manifest", "foreign"] = "foreign" if isinstance(entry, ForeignEntry) else "manifest"
    try:
        check_entry(folder, index, entry)
        if isinstance(entry, ForeignEntry):
            return _foreign_row(folder, entry)
        manifest = read_entry_manifest(folder, entry)
    except (AuthoringError, ProtocolError) as exc:
        return EntryRow(id=entry.id, kind=kind, error=str(exc))
    return EntryRow(
        id=manifest.id,
        kind="manifest",
        layout=manifest.layout,
        swap_eyes=manifest.swap_eyes,
        eye_size=manifest.eye_size,
        display_aspect=manifest.display_aspect,
        frame_rate=manifest.frame_rate,
        frame_count=manifest.frame_count,
        codec=manifest.codec,
        provenance=manifest.provenance,
        sources=dict.fromkeys(FIELDS, "manifest"),
    )


def _foreign_row(folder: Path, entry: ForeignEntry) -> EntryRow:
    given: dict[str, Any] = {
        "eye_size": entry.eye_size,
        "display_aspect": entry.display_aspect,
        "frame_rate": entry.frame_rate,
        "frame_count": entry.frame_count,
    }
    probe = probe_media(folder, entry.layout, entry.media, count_frames=entry.frame_count is None)
    geometry = eye_geometry(entry.layout, probe)
    probed: dict[str, Any] = {
        "eye_size": geometry.eye_size,
        "display_aspect": geometry.display_aspect,
        "frame_rate": geometry.frame_rate,
        "frame_count": geometry.frame_count,
        "codec": probe.codec,
    }
    values: dict[str, Any] = {}
    sources: dict[str, FieldSource] = {}
    for name in FIELDS:
        if given.get(name) is not None:
            values[name], sources[name] = given[name], "catalog"
        elif probed[name] is not None:
            values[name], sources[name] = probed[name], "probe"
        else:
            values[name], sources[name] = None, "unknown"
    return EntryRow(
        id=entry.id, kind="foreign", layout=entry.layout, swap_eyes=entry.swap_eyes, sources=sources, **values
    )


def layout_text(layout: Layout, swap_eyes: bool = False) -> str:
    """'separate', 'row-interleaved (left even)', 'frame-sequential (right first), eyes swapped'."""
    text = str(layout.kind)
    if layout.left_rows is not None:
        text += f" (left {layout.left_rows})"
    if layout.first_eye is not None:
        text += f" ({layout.first_eye} first)"
    return text + (", eyes swapped" if swap_eyes else "")


def _short(value: ProvenanceValue) -> str:
    text = str(value)
    return text if len(text) <= _SUMMARY_VALUE_CHARS else text[: _SUMMARY_VALUE_CHARS - 3] + "..."


def provenance_summary(provenance: Mapping[str, ProvenanceValue]) -> str:
    """A short text: tool and version, where it came from (scene, recording, ...), when it was made.

    e.g. 'authoring.export 0.1.0; source_recording: synthetic test pattern; created 2026-12-13T19:00:00+00:00'
    """
    parts = []
    tool = provenance.get("tool")
    if tool is not None:
        name = str(tool).removeprefix("mirrorstim.")
        version = provenance.get("tool_version")
        parts.append(_short(name if version is None else f"{name} {version}"))
    source = next((key for key in _SOURCE_KEYS if key in provenance), None)
    if source is not None:
        parts.append(f"{source}: {_short(provenance[source])}")
    if "created" in provenance:
        parts.append(f"created {_short(provenance['created'])}")
    shown = {"tool", "tool_version", "created", source}
    more = sum(1 for key in provenance if key not in shown)
    if more:
        parts.append(f"+{more} more")
    return "; ".join(parts) if parts else "no provenance"
