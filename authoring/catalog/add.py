"""`authoring catalog add`: put a lab's existing stereo movie into a catalog, with a manifest and checksums.

The movie is read as the presenter reads it (`authoring.media.open_movie`): its layout is told from the
file (Matroska StereoMode, a hint in its name, its eye titles; `protocol.stimulus.detect`) unless the
options say it, and every detail can be overridden (display aspect, colour matrix and range). Every
frame is decoded once for the manifest's checksums, so a file that is truncated or damaged is refused
here and not in front of a monkey. The media stay where they are (referenced relative to the catalog
when inside it, absolute otherwise), or are copied or symlinked into the catalog; the manifest and the
copy are staged and renamed into place, and the catalog entry is added atomically.

A run killed between the two (its manifest renamed into place, `catalog.toml` not yet saved) leaves an
entry the catalog does not list. The next `catalog add` of that id replaces it (its manifest, and the
media it names inside the catalog), without `--overwrite`, and says so (`Added.replaced`): it redoes
the checks rather than adopt a manifest whose run never finished.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Literal

from authoring.errors import CatalogError
from authoring.export import ExportError, stimulus_digests
from authoring.export.staging import Staging
from authoring.media import MovieInfo, open_movie
from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    CHECKSUM_ALGORITHM,
    MANIFEST_SUFFIX,
    Catalog,
    Checksums,
    ColorMatrix,
    ColorRange,
    Eye,
    LayoutKind,
    Manifest,
    ManifestEntry,
    Media,
    RowParity,
    add_to_catalog,
    catalog_path,
    manifest_to_toml,
    read_catalog,
    read_manifest,
    stream_frame_count,
    validate_manifest,
)

__all__ = ["ADD_DOC", "AddOptions", "Added", "MediaMode", "add_movie"]

ADD_DOC = __doc__

MediaMode = Literal["reference", "copy", "link"]


@dataclass(frozen=True, slots=True, kw_only=True)
class AddOptions:
    """What the command line says about a movie; None: as the file says."""

    stimulus_id: str | None = None
    layout: LayoutKind | None = None
    right: Path | None = None
    left_rows: RowParity = "even"
    first_eye: Eye = "left"
    swap_eyes: bool = False
    display_aspect: Fraction | None = None
    color_matrix: ColorMatrix | None = None
    color_range: ColorRange | None = None
    media: MediaMode = "reference"
    overwrite: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class Added:
    manifest: Manifest
    manifest_path: Path
    notes: tuple[str, ...]  # what was detected and why
    replaced: str | None = None  # an unlisted entry a killed run left, which this one replaced


def _media_paths(info: MovieInfo) -> dict[str, Path]:
    """Media key -> the movie's file or folder, from its stored streams."""
    sources = info.sources
    if info.layout.kind == "image-folders" or (info.layout.kind == "separate" and sources[0].path != sources[1].path):
        return {"left": sources[0].path, "right": sources[1].path}
    return {"file": sources[0].path}


def _where_in_catalog(folder: Path, path: Path) -> str:
    """How the manifest (in `folder`) names `path`: relative when inside the catalog, else absolute."""
    resolved, root = path.resolve(), folder.resolve()
    return os.path.relpath(resolved, root) if resolved.is_relative_to(root) else str(resolved)


def add_movie(
    movie: Path, catalog: Path, options: AddOptions, *, on_frame: Callable[[int, int], None] | None = None
) -> Added:
    """Probe, check and checksum `movie`, then add it to `catalog` (see the module docstring).

    `on_frame(done, total)` is called after each decoded frame, all stored streams together.
    """
    opened = open_movie(
        movie, layout=options.layout, right=options.right, left_rows=options.left_rows, first_eye=options.first_eye,
        swap_eyes=options.swap_eyes,
    )  # fmt: skip
    info = opened.info
    stimulus_id = options.stimulus_id or info.stimulus_id
    folder = catalog
    manifest_path = folder / f"{stimulus_id}{MANIFEST_SUFFIX}"
    present = read_catalog(folder, check_files=False) if catalog_path(folder).exists() else None
    if present is not None and not options.overwrite and stimulus_id in present.ids:
        raise CatalogError(f"catalog '{folder}' lists {stimulus_id!r} already: pass --overwrite to replace it, or --id")
    replaceable, replaced = _unlisted(folder, manifest_path, present)
    sources = _media_paths(info)
    with Staging(overwrite=options.overwrite, replaceable=replaceable) as staging:
        staged: dict[str, Path] = {}
        named: dict[str, str] = {}
        for key, path in sources.items():
            if options.media == "reference":
                named[key] = _where_in_catalog(folder, path)
                staged[key] = path
                continue
            target = folder / path.name
            temporary = (staging.folder if path.is_dir() else staging.file)(target)
            if options.media == "copy":
                if path.is_dir():
                    shutil.copytree(path, temporary, dirs_exist_ok=True)
                else:
                    shutil.copyfile(path, temporary)
            else:
                if path.is_dir():
                    temporary.rmdir()
                os.symlink(path.resolve(), temporary)
            named[key], staged[key] = target.name, temporary
        expected = stream_frame_count(info.layout, info.frame_count)
        total, done = expected * len(info.sources), 0

        def tick() -> None:
            nonlocal done
            done += 1
            if on_frame is not None:
                on_frame(done, total)

        try:
            digests = stimulus_digests(Path("/"), info.layout, Media(**{k: str(p.resolve()) for k, p in staged.items()}),
                                       algorithm=CHECKSUM_ALGORITHM, on_frame=tick)  # fmt: skip
        except ExportError as exc:
            raise CatalogError(f"movie '{movie}': {exc}") from exc
        for role, listed in digests.items():
            if len(listed) != expected:
                stream = "its stream" if role == "frames" else f"its {role} stream"
                cause = (f"it is truncated: frame {len(listed)} and after are missing" if len(listed) < expected
                         else "it holds more frames than it says")  # fmt: skip
                raise CatalogError(f"movie '{movie}': {len(listed)} frames of {stream} decode, {info.origin} "
                                   f"says {expected}: {cause}")  # fmt: skip
        manifest = Manifest(
            id=stimulus_id, media=Media(**named), layout=info.layout, swap_eyes=info.swap_eyes, frame_rate=info.fps,
            frame_count=info.frame_count, eye_size=info.eye_size,
            display_aspect=options.display_aspect or info.display_aspect,
            color_matrix=options.color_matrix or info.color_matrix, color_range=options.color_range or info.color_range,
            codec=info.codec, checksums=Checksums(algorithm=CHECKSUM_ALGORITHM, streams={k: tuple(v) for k, v in digests.items()}),
            provenance={"tool": "mirrorstim.authoring.catalog.add", "source": str(movie.resolve()),
                        "detected": "; ".join(info.notes) or "layout given on the command line"},
        )  # fmt: skip
        validate_manifest(manifest, manifest_path)
        staging.file(manifest_path).write_text(manifest_to_toml(manifest), encoding="utf-8")
        staging.commit()
    add_to_catalog(folder, ManifestEntry(id=stimulus_id, manifest=manifest_path.name))
    return Added(manifest=manifest, manifest_path=manifest_path, notes=info.notes, replaced=replaced)


def _unlisted(folder: Path, manifest_path: Path, listed: Catalog | None) -> tuple[frozenset[Path], str | None]:
    """The files of an entry at `manifest_path` that `catalog.toml` does not list (a killed run's), which
    this run may replace, and the line saying so; nothing when there is no such entry."""
    if not manifest_path.is_file():
        return frozenset(), None
    entries = listed.entries if listed is not None else ()
    if any(isinstance(entry, ManifestEntry) and entry.manifest == manifest_path.name for entry in entries):
        return frozenset(), None
    # Its media inside the catalog go with it, unless a listed entry names them too.
    in_use = {name for entry in entries if isinstance(entry, ManifestEntry) for name in _media(folder / entry.manifest)}
    files = {manifest_path} | {folder / name for name in _media(manifest_path) - in_use if Path(name).name == name}
    names = ", ".join(sorted(path.name for path in files))
    return frozenset(files), (f"replaced an entry that catalog '{folder}' does not list ({names}: a catalog add "
                              "killed before it listed it) with this run's")  # fmt: skip


def _media(manifest_path: Path) -> set[str]:
    """The media names a manifest gives (none when it cannot be read)."""
    try:
        return {name for _, name in read_manifest(manifest_path, check_media=False).media.items()}
    except StimulusFormatError:
        return set()
