"""Catalog tools for authoring: list a catalog's stimuli and verify them frame by frame.

    catalog, rows = list_catalog("stimuli/")        # one EntryRow per entry, unreadable ones included
    result = verify_entry(folder, index, entry)      # decode every frame, compare the checksums

The catalog format itself is `protocol.stimulus.catalog`; this package reads it for people (`authoring catalog`).
`probe` reads what a foreign movie says about itself without decoding it.
"""

from __future__ import annotations

from authoring.catalog.listing import (
    FIELDS,
    EntryRow,
    FieldSource,
    entry_row,
    layout_text,
    list_catalog,
    provenance_summary,
)
from authoring.catalog.probe import EyeGeometry, MediaProbe, eye_geometry, probe_media
from authoring.catalog.verify import VerifyResult, VerifyStatus, planned_frames, verify_entry

__all__ = [
    "FIELDS",
    "EntryRow",
    "EyeGeometry",
    "FieldSource",
    "MediaProbe",
    "VerifyResult",
    "VerifyStatus",
    "entry_row",
    "eye_geometry",
    "layout_text",
    "list_catalog",
    "planned_frames",
    "probe_media",
    "provenance_summary",
    "verify_entry",
]
