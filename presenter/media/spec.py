"""What to load: a `StimulusSpec` from a manifest, a catalog entry, or a foreign movie plus a layout.

A spec is everything known about a stimulus before its media is opened: the stored streams
(`protocol.stimulus.StreamSource`: role, path, video file or image folder, stream title), the layout,
`swap_eyes`, and what the manifest or catalog promises (frame count, rate, eye size, display aspect,
colour matrix and range, checksums). Fields left None are probed from the media (`presenter.media.probe`).

    spec_from_manifest("grasp-01.stim.toml")
    spec_from_catalog("stimuli/", "pal-recording")
    spec_from_movie("film.mkv", layout="side-by-side")
    spec_from_movie("left.mkv", right="right.mkv")      # separate layout, two files
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import get_args

from presenter.errors import StimulusError
from protocol.catalog import ForeignEntry, ManifestEntry, read_catalog, read_entry_manifest
from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    MANIFEST_SUFFIX,
    ColorMatrix,
    ColorRange,
    Eye,
    Layout,
    LayoutKind,
    Manifest,
    Media,
    RowParity,
    StreamSource,
    read_manifest,
    stream_sources,
)

__all__ = [
    "LAYOUT_KINDS",
    "StimulusSpec",
    "spec_from_catalog",
    "spec_from_foreign",
    "spec_from_manifest",
    "spec_from_movie",
    "spec_from_path",
]

LAYOUT_KINDS: tuple[LayoutKind, ...] = get_args(LayoutKind)


@dataclass(frozen=True, slots=True, kw_only=True)
class StimulusSpec:
    """A stimulus to load; None fields are probed from the media."""

    stimulus_id: str
    layout: Layout
    sources: tuple[StreamSource, ...]
    swap_eyes: bool = False
    frame_count: int | None = None
    fps: Fraction | None = None
    eye_size: tuple[int, int] | None = None
    display_aspect: Fraction | None = None
    color_matrix: ColorMatrix | None = None
    color_range: ColorRange | None = None
    checksums: Mapping[str, tuple[str, ...]] | None = None
    origin: str = ""  # the manifest or catalog it came from, for messages
    codec: str = field(default="")

    @property
    def where(self) -> str:
        """'stimulus 'id' (file, ...)' for messages."""
        paths = ", ".join(dict.fromkeys(str(source.path) for source in self.sources))
        return f"stimulus {self.stimulus_id!r} ({paths})"


def _refuse(exc: StimulusFormatError) -> StimulusError:
    return StimulusError(str(exc))


def spec_from_manifest(path: Path | str, manifest: Manifest | None = None) -> StimulusSpec:
    """The spec of a `<name>.stim.toml` (read here unless given)."""
    path = Path(path)
    if manifest is None:
        if not path.is_file():
            raise StimulusError(f"stimulus manifest '{path}': file not found")
        try:
            manifest = read_manifest(path)
        except StimulusFormatError as exc:
            raise _refuse(exc) from exc
    checksums = dict(manifest.checksums.streams) if manifest.checksums is not None else None
    return StimulusSpec(
        stimulus_id=manifest.id,
        layout=manifest.layout,
        sources=stream_sources(path.parent, manifest.layout, manifest.media),
        swap_eyes=manifest.swap_eyes,
        frame_count=manifest.frame_count,
        fps=manifest.frame_rate,
        eye_size=manifest.eye_size,
        display_aspect=manifest.display_aspect,
        color_matrix=manifest.color_matrix,
        color_range=manifest.color_range,
        checksums=checksums,
        origin=str(path),
        codec=manifest.codec,
    )


def spec_from_foreign(folder: Path | str, entry: ForeignEntry) -> StimulusSpec:
    """The spec of a catalog entry for a foreign movie (media relative to the catalog folder)."""
    return StimulusSpec(
        stimulus_id=entry.id,
        layout=entry.layout,
        sources=stream_sources(Path(folder), entry.layout, entry.media),
        swap_eyes=entry.swap_eyes,
        frame_count=entry.frame_count,
        fps=entry.frame_rate,
        eye_size=entry.eye_size,
        display_aspect=entry.display_aspect,
        color_matrix=entry.color_matrix,
        color_range=entry.color_range,
        origin=str(Path(folder) / "catalog.toml"),
    )


def spec_from_catalog(folder: Path | str, stimulus_id: str) -> StimulusSpec:
    """The spec of catalog entry `stimulus_id` (a manifest entry or a foreign movie)."""
    folder = Path(folder)
    try:
        entry = read_catalog(folder).lookup(stimulus_id)
        if isinstance(entry, ManifestEntry):
            return spec_from_manifest(folder / entry.manifest, read_entry_manifest(folder, entry))
    except StimulusFormatError as exc:
        raise _refuse(exc) from exc
    return spec_from_foreign(folder, entry)


def _stimulus_id(path: Path) -> str:
    stem = path.name if path.is_dir() else path.name.split(".")[0]
    cleaned = re.sub(r"[^A-Za-z0-9._-]", "-", stem).strip("-._") or "movie"
    return cleaned[:128]


def spec_from_movie(
    path: Path | str,
    *,
    layout: LayoutKind = "separate",
    right: Path | str | None = None,
    left_rows: RowParity = "even",
    first_eye: Eye = "left",
    swap_eyes: bool = False,
    stimulus_id: str | None = None,
) -> StimulusSpec:
    """A foreign movie (no manifest) in `layout`; `right` is the right eye's file or folder for the
    two-file `separate` layout and for `image-folders` (then `path` is the left eye's)."""
    if layout not in LAYOUT_KINDS:
        raise StimulusError(f"layout {layout!r}: expected one of {', '.join(LAYOUT_KINDS)}")
    path = Path(path)
    the_layout = Layout(
        kind=layout,
        left_rows=left_rows if layout == "row-interleaved" else None,
        first_eye=first_eye if layout == "frame-sequential" else None,
    )
    if layout == "image-folders" or (layout == "separate" and right is not None):
        if right is None:
            raise StimulusError(f"layout image-folders needs the right eye's folder too (left: '{path}')")
        media = Media(left=str(path.resolve()), right=str(Path(right).resolve()))
    elif right is not None:
        raise StimulusError(f"layout {layout} stores both eyes in one file: no right eye file ('{right}') expected")
    else:
        media = Media(file=str(path.resolve()))
    return StimulusSpec(
        stimulus_id=stimulus_id or _stimulus_id(path),
        layout=the_layout,
        sources=stream_sources(Path("/"), the_layout, media),
        swap_eyes=swap_eyes,
        origin=str(path),
    )


def spec_from_path(
    path: Path | str,
    *,
    catalog: Path | str | None = None,
    layout: LayoutKind | None = None,
    **movie_options: object,
) -> StimulusSpec:
    """What the CLI's STIMULUS argument names: an id in `catalog`, a manifest, or a foreign movie."""
    if catalog is not None:
        return spec_from_catalog(catalog, str(path))
    path = Path(path)
    if path.name.endswith(MANIFEST_SUFFIX):
        return spec_from_manifest(path)
    sidecar = path.with_name(path.name.split(".")[0] + MANIFEST_SUFFIX)
    if layout is None and path.is_file() and sidecar.is_file():
        return spec_from_manifest(sidecar)
    return spec_from_movie(path, layout=layout or "separate", **movie_options)  # type: ignore[arg-type]
