"""`authoring catalog add`: put a lab's existing stereo movie into a catalog, with a manifest and checksums.

The movie is read as the presenter reads it (`authoring.media.open_movie`): its layout is told from the
file (Matroska StereoMode, a hint in its name, its eye titles; `protocol.stimulus.detect`) unless the
options say it, and every detail can be overridden (display aspect, colour matrix and range). Every
frame is decoded once for the manifest's checksums, so a file that is truncated or damaged is refused
here and not in front of a monkey. The media stay where they are (referenced relative to the catalog
when inside it, absolute otherwise), or are copied or symlinked into the catalog; the manifest and the
copy are staged and renamed into place, and the catalog entry is added atomically.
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
from authoring.export import stimulus_digests
from authoring.export.staging import Staging
from authoring.media import MovieInfo, open_movie
from protocol.stimulus import (
    CHECKSUM_ALGORITHM,
    MANIFEST_SUFFIX,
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


def add_movie(movie: Path, catalog: Path, options: AddOptions, *, on_frame: Callable[[], None] | None = None) -> Added:
    """Probe, check and checksum `movie`, then add it to `catalog` (see the module docstring)."""
    opened = open_movie(
        movie, layout=options.layout, right=options.right, left_rows=options.left_rows, first_eye=options.first_eye,
        swap_eyes=options.swap_eyes,
    )  # fmt: skip
    info = opened.info
    stimulus_id = options.stimulus_id or info.stimulus_id
    folder = catalog
    manifest_path = folder / f"{stimulus_id}{MANIFEST_SUFFIX}"
    if (
        catalog_path(folder).exists()
        and not options.overwrite
        and stimulus_id in read_catalog(folder, check_files=False).ids
    ):
        raise CatalogError(f"catalog '{folder}' lists {stimulus_id!r} already: pass --overwrite to replace it, or --id")
    sources = _media_paths(info)
    with Staging(overwrite=options.overwrite) as staging:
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
        digests = stimulus_digests(Path("/"), info.layout, Media(**{k: str(p.resolve()) for k, p in staged.items()}),
                                   algorithm=CHECKSUM_ALGORITHM, on_frame=on_frame)  # fmt: skip
        expected = stream_frame_count(info.layout, info.frame_count)
        for role, listed in digests.items():
            if len(listed) != expected:
                raise CatalogError(f"movie '{movie}': decoded {len(listed)} frames of its {role} stream, the file "
                                   f"says {expected}: it is truncated or damaged")  # fmt: skip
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
    return Added(manifest=manifest, manifest_path=manifest_path, notes=info.notes)
