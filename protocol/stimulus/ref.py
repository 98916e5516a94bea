"""What a stimulus reference names: an id in a catalog, a manifest, or a foreign movie with its layout.

Every reader resolves references the same way (the presenter's loader and CLI, authoring's movie
reader), before any media is opened:

    ref = resolve_stimulus("grasp-01", catalog="stimuli/")        # an id: its manifest or foreign entry
    ref = resolve_stimulus("grasp-01.stim.toml")                  # a manifest
    ref = resolve_stimulus("film.mkv")                            # a movie with film.stim.toml beside it,
    ref = resolve_stimulus("film.mkv", layout="side-by-side")     # or a foreign movie in a layout,
    ref = resolve_stimulus("film-sbs.mkv", facts=movie_facts)     # or one whose layout the file tells
    ref = resolve_stimulus("left.mkv", right="right.mkv")         # two files, the separate layout
    ref.sources, ref.layout, ref.description                      # what to open, how it splits, what is promised

`description` holds what a manifest or catalog entry says (frame count, rate, eye size, aspect,
colour); a field left None is for the reader to probe from the media. A foreign movie given without
a layout is detected (`protocol.stimulus.detect`) from the `MovieFacts` the reader's `facts` function
reads from the file; `notes` say what was detected and why. Errors are `StimulusFormatError`s naming
the file and the problem.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import get_args

from protocol.errors import StimulusFormatError
from protocol.stimulus.catalog import ForeignEntry, ManifestEntry, read_catalog, read_entry_manifest
from protocol.stimulus.detect import MovieFacts, detect_layout
from protocol.stimulus.manifest_io import MANIFEST_SUFFIX, read_manifest
from protocol.stimulus.model import (
    Description,
    Eye,
    Layout,
    LayoutKind,
    Manifest,
    Media,
    RowParity,
    StreamSource,
    stream_sources,
)

__all__ = [
    "LAYOUT_KINDS",
    "StimulusRef",
    "ref_from_catalog",
    "ref_from_foreign",
    "ref_from_manifest",
    "ref_from_movie",
    "resolve_stimulus",
]

LAYOUT_KINDS: tuple[LayoutKind, ...] = get_args(LayoutKind)


@dataclass(frozen=True, slots=True, kw_only=True)
class StimulusRef:
    """A resolved reference: where the stored streams are, how they split, what is promised about them."""

    stimulus_id: str
    origin: str  # the manifest, catalog or movie it came from, for messages
    layout: Layout
    swap_eyes: bool
    sources: tuple[StreamSource, ...]
    description: Description = field(default_factory=Description)
    manifest: Manifest | None = None  # set for a stimulus with a manifest (checksums, codec, provenance)
    notes: tuple[str, ...] = ()  # how a foreign movie's layout was told


def ref_from_manifest(path: Path | str, manifest: Manifest | None = None) -> StimulusRef:
    """The stimulus of a `<name>.stim.toml` (read here unless given)."""
    path = Path(path)
    if manifest is None:
        if not path.is_file():
            raise StimulusFormatError(f"stimulus manifest '{path}': file not found")
        manifest = read_manifest(path)
    return StimulusRef(
        stimulus_id=manifest.id, origin=str(path), layout=manifest.layout, swap_eyes=manifest.swap_eyes,
        sources=stream_sources(path.parent, manifest.layout, manifest.media), description=Description.of(manifest),
        manifest=manifest,
    )  # fmt: skip


def ref_from_foreign(folder: Path | str, entry: ForeignEntry) -> StimulusRef:
    """A catalog entry for a foreign movie (media relative to the catalog folder)."""
    return StimulusRef(
        stimulus_id=entry.id, origin=str(Path(folder) / "catalog.toml"), layout=entry.layout, swap_eyes=entry.swap_eyes,
        sources=stream_sources(Path(folder), entry.layout, entry.media), description=Description.of(entry),
    )  # fmt: skip


def ref_from_catalog(folder: Path | str, stimulus_id: str) -> StimulusRef:
    """Catalog entry `stimulus_id`: its manifest, or the catalog's description of a foreign movie."""
    folder = Path(folder)
    entry = read_catalog(folder).lookup(stimulus_id)
    if isinstance(entry, ManifestEntry):
        return ref_from_manifest(folder / entry.manifest, read_entry_manifest(folder, entry))
    return ref_from_foreign(folder, entry)


def _stimulus_id(path: Path) -> str:
    stem = path.name if path.is_dir() else path.name.split(".")[0]
    cleaned = re.sub(r"[^A-Za-z0-9._-]", "-", stem).strip("-._") or "movie"
    return cleaned[:128]


def ref_from_movie(
    path: Path | str,
    *,
    layout: LayoutKind = "separate",
    right: Path | str | None = None,
    left_rows: RowParity = "even",
    first_eye: Eye = "left",
    swap_eyes: bool = False,
    stimulus_id: str | None = None,
) -> StimulusRef:
    """A foreign movie (no manifest) in `layout`; `right` is the right eye's file or folder for the
    two-file `separate` layout and for `image-folders` (then `path` is the left eye's)."""
    if layout not in LAYOUT_KINDS:
        raise StimulusFormatError(f"layout {layout!r}: expected one of {', '.join(LAYOUT_KINDS)}")
    path = Path(path)
    the_layout = Layout(
        kind=layout,
        left_rows=left_rows if layout == "row-interleaved" else None,
        first_eye=first_eye if layout == "frame-sequential" else None,
    )
    if layout == "image-folders" or (layout == "separate" and right is not None):
        if right is None:
            raise StimulusFormatError(f"layout image-folders needs the right eye's folder too (left: '{path}')")
        media = Media(left=str(path.resolve()), right=str(Path(right).resolve()))
    elif right is not None:
        raise StimulusFormatError(
            f"layout {layout} stores both eyes in one file: no right eye file ('{right}') expected"
        )
    else:
        media = Media(file=str(path.resolve()))
    return StimulusRef(
        stimulus_id=stimulus_id or _stimulus_id(path), origin=str(path), layout=the_layout, swap_eyes=swap_eyes,
        sources=stream_sources(Path("/"), the_layout, media),
    )  # fmt: skip


def _detected(path: Path, facts: Callable[[Path], MovieFacts], swap_eyes: bool) -> StimulusRef:
    found = detect_layout(facts(path))
    layout = found.layout
    ref = ref_from_movie(
        path, layout=layout.kind, left_rows=layout.left_rows or "even", first_eye=layout.first_eye or "left",
        swap_eyes=found.swap_eyes != swap_eyes,
    )  # fmt: skip
    return replace(ref, description=Description(display_aspect=found.display_aspect), notes=found.reasons)


def resolve_stimulus(
    reference: Path | str,
    *,
    catalog: Path | str | None = None,
    layout: LayoutKind | None = None,
    right: Path | str | None = None,
    left_rows: RowParity = "even",
    first_eye: Eye = "left",
    swap_eyes: bool = False,
    facts: Callable[[Path], MovieFacts] | None = None,
) -> StimulusRef:
    """What a command's STIMULUS argument names (see the module docstring).

    Without `layout`, a movie is detected when the reader gives its `facts` function (else it is read
    as the separate layout, two streams in one file); `swap_eyes` then says the file is stored the
    other way round from what it says.
    """
    if catalog is not None:
        return ref_from_catalog(catalog, str(reference))
    path = Path(reference)
    if path.name.endswith(MANIFEST_SUFFIX):
        return ref_from_manifest(path)
    sidecar = path.with_name(path.name.split(".")[0] + MANIFEST_SUFFIX)
    if layout is None and path.is_file() and sidecar.is_file():
        return ref_from_manifest(sidecar)
    if layout is None and right is None and facts is not None and path.is_file():
        return _detected(path, facts, swap_eyes)
    return ref_from_movie(
        path, layout=layout or "separate", right=right, left_rows=left_rows, first_eye=first_eye, swap_eyes=swap_eyes
    )
