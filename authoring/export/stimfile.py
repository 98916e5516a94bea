"""Write a stimulus: per-eye RGB frames -> media file(s) in a layout + `<id>.stim.toml` with checksums.

The canonical form (`layout="separate"`) is one Matroska file `<id>.mkv` with two video streams titled
`left` and `right` (M-JPEG yuvj420p, FFV1 yuv420p/yuv444p or H.264 yuv420p). The foreign layouts exist
so that readers can be tested on every input kind: two files (`<id>-left.mkv`, `<id>-right.mkv`),
side-by-side, top-bottom, row-interleaved, frame-sequential (each `<id>.mkv`, one stream with the
Matroska StereoMode tag) and image folders (`<id>-left/000000.png`, ...).

Frames are consumed lazily from two iterables of (H, W, 3) uint8 arrays, so a long clip is never in
memory. Checksums are computed by decoding what was written (see `authoring.export.planes`). Every
output is staged under a temporary name and renamed only when complete: an error, including a frame
iterator that raises midway, leaves nothing behind.
"""

from __future__ import annotations

import datetime as dt
import importlib.metadata
import logging
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np
import numpy.typing as npt

from authoring.export.encode import Encoding
from authoring.export.errors import ExportError
from authoring.export.planes import stimulus_digests
from authoring.export.staging import Staging
from authoring.export.writers import Job, eye_pairs, write_images, write_video
from protocol.schema import parse_fraction_text
from protocol.stimulus import (
    CHECKSUM_ALGORITHM,
    LAYOUTS,
    MANIFEST_SUFFIX,
    CatalogEntry,
    Checksums,
    Description,
    ForeignEntry,
    Layout,
    LayoutKind,
    Manifest,
    ManifestEntry,
    Media,
    ProvenanceValue,
    add_to_catalog,
    manifest_to_toml,
    stream_frame_count,
    validate_manifest,
)

__all__ = ["WrittenStimulus", "write_stimulus"]

log = logging.getLogger(__name__)

Frame = npt.NDArray[np.uint8]


@dataclass(frozen=True, slots=True, kw_only=True)
class WrittenStimulus:
    """What `write_stimulus` wrote: the manifest (also when not written to disk) and the paths."""

    manifest: Manifest
    manifest_path: Path | None
    media: Mapping[str, Path]


def write_stimulus(
    folder: Path | str,
    stimulus_id: str,
    left: Iterable[Frame],
    right: Iterable[Frame],
    *,
    fps: Fraction | int | str,
    layout: Layout | LayoutKind = "separate",
    two_files: bool = False,
    encoding: Encoding | None = None,
    display_aspect: Fraction | str | None = None,
    swap_eyes: bool = False,
    provenance: Mapping[str, ProvenanceValue] | Callable[[], Mapping[str, ProvenanceValue]] | None = None,
    manifest: bool = True,
    overwrite: bool = False,
    catalog: Path | str | None = None,
    before_commit: Callable[[], None] | None = None,
) -> WrittenStimulus:
    """Encode the eyes' frames into `folder` and write `<id>.stim.toml` next to them.

    layout: "separate" (with `two_files` for two files), "side-by-side", "top-bottom", "image-folders",
      or `Layout(kind="row-interleaved", left_rows="even"|"odd")` / `Layout(kind="frame-sequential",
      first_eye="left"|"right")`.
    fps: stereo pairs per second, exact: 25, Fraction(30000, 1001) or "30000/1001".
    encoding: codec, pixel format, colour matrix and range (default M-JPEG yuvj420p, BT.601, full range);
      image folders are PNG whatever it says.
    display_aspect: one eye's width/height as shown (default: square pixels, eye width / height).
    swap_eyes: store each eye where the other belongs and record `swap_eyes = true`, so a reader that
      honours the flag shows every eye its own frames (a file that tests swap handling).
    provenance: extra provenance keys, or a function giving them, called once the frames are written
      (for values known only then, such as the renderer that drew them).
    manifest: False writes only the media (a "foreign movie"); the returned manifest still describes it.
    overwrite: replace existing files of the same names (otherwise they are refused before encoding).
    catalog: a catalog folder to add (or replace) the stimulus in, by manifest or, without one, inline.
    before_commit: called once everything is written, before it is renamed into place; what it raises
      leaves nothing behind.
    """
    folder = Path(folder)
    aspect = None if display_aspect is None else _fraction(display_aspect, "display_aspect", stimulus_id)
    job = Job(
        stimulus_id=stimulus_id,
        layout=_layout(layout, stimulus_id),
        rate=_fraction(fps, "fps", stimulus_id),
        display_aspect=aspect,
        encoding=(encoding or Encoding()).resolved(),
        swap_eyes=swap_eyes,
    )
    media = _media_names(stimulus_id, job.layout, two_files)
    manifest_path = folder / f"{stimulus_id}{MANIFEST_SUFFIX}"
    validate_manifest(_manifest(job, media, 1, (1, 1), {}), manifest_path)  # bad ids, rates, aspects: before encoding
    if swap_eyes:
        left, right = right, left
    images = job.layout.kind == "image-folders"
    with Staging(overwrite=overwrite, before_commit=before_commit) as staging:
        staged = {key: (staging.folder if images else staging.file)(folder / name) for key, name in media.items()}
        staged_manifest = staging.file(manifest_path) if manifest else None
        write = write_images if images else write_video
        frame_count, eye_size = write(job, staged, eye_pairs(left, right, stimulus_id))
        checksums = _checksums(job, folder, staged, frame_count)
        extra = provenance() if callable(provenance) else provenance
        final = _manifest(job, media, frame_count, eye_size, _provenance(extra), checksums)
        if staged_manifest is not None:
            validate_manifest(final, manifest_path)
            staged_manifest.write_text(manifest_to_toml(final), encoding="utf-8")
        staging.commit()
    paths = {key: folder / name for key, name in media.items()}
    written_to = manifest_path if manifest else ", ".join(str(p) for p in paths.values())
    log.info(
        "wrote stimulus %r: %d frames per eye of %dx%d, %s -> %s",
        stimulus_id,
        frame_count,
        *eye_size,
        job.layout.kind,
        written_to,
    )
    if catalog is not None:
        add_to_catalog(catalog, _catalog_entry(Path(catalog), folder, final, manifest_path if manifest else None))
    return WrittenStimulus(manifest=final, manifest_path=manifest_path if manifest else None, media=paths)


def _checksums(job: Job, folder: Path, staged: Mapping[str, Path], frame_count: int) -> Checksums:
    """Decode the staged media back and digest every stored frame (the definition of protocol.stimulus)."""
    digests = stimulus_digests(folder, job.layout, Media(**{key: path.name for key, path in staged.items()}))
    expected = stream_frame_count(job.layout, frame_count)
    for role, listed in digests.items():
        if len(listed) != expected:
            raise ExportError(
                f"stimulus {job.stimulus_id!r}: decoded {len(listed)} frames of stream {role!r} back, wrote {expected}"
            )
    return Checksums(algorithm=CHECKSUM_ALGORITHM, streams={role: tuple(d) for role, d in digests.items()})


def _layout(layout: Layout | LayoutKind, stimulus_id: str) -> Layout:
    if isinstance(layout, Layout):
        return layout
    if layout not in LAYOUTS:
        raise ExportError(f"stimulus {stimulus_id!r}: layout {layout!r}: expected one of {', '.join(LAYOUTS)}")
    if layout == "row-interleaved":
        raise ExportError("layout 'row-interleaved': pass Layout(kind='row-interleaved', left_rows='even' or 'odd')")
    if layout == "frame-sequential":
        raise ExportError(
            "layout 'frame-sequential': pass Layout(kind='frame-sequential', first_eye='left' or 'right')"
        )
    return Layout(kind=layout)


def _fraction(value: Fraction | int | str, name: str, stimulus_id: str) -> Fraction:
    if isinstance(value, Fraction):
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return Fraction(value)
    parsed = parse_fraction_text(value) if isinstance(value, str) else None
    if parsed is None:
        raise ExportError(f"stimulus {stimulus_id!r}: {name} = {value!r}: expected a Fraction, an int or 'num/den'")
    return parsed


def _media_names(stimulus_id: str, layout: Layout, two_files: bool) -> dict[str, str]:
    if two_files and layout.kind != "separate":
        raise ExportError(f"two_files=True with layout {layout.kind!r}: only layout 'separate' has two files")
    if layout.kind == "image-folders":
        return {"left": f"{stimulus_id}-left", "right": f"{stimulus_id}-right"}
    if two_files:
        return {"left": f"{stimulus_id}-left.mkv", "right": f"{stimulus_id}-right.mkv"}
    return {"file": f"{stimulus_id}.mkv"}


def _manifest(
    job: Job,
    media: Mapping[str, str],
    frame_count: int,
    eye_size: tuple[int, int],
    provenance: Mapping[str, ProvenanceValue],
    checksums: Checksums | None = None,
) -> Manifest:
    image_folders = job.layout.kind == "image-folders"
    return Manifest(
        id=job.stimulus_id,
        media=Media(**media),
        layout=job.layout,
        swap_eyes=job.swap_eyes,
        frame_rate=job.rate,
        frame_count=frame_count,
        eye_size=eye_size,
        display_aspect=job.display_aspect or Fraction(*eye_size),
        color_matrix=job.encoding.color_matrix,
        color_range="full" if image_folders else (job.encoding.color_range or "full"),
        codec="png" if image_folders else job.encoding.codec,
        checksums=checksums,
        provenance=provenance,
    )


def _provenance(extra: Mapping[str, ProvenanceValue] | None) -> dict[str, ProvenanceValue]:
    try:
        version = importlib.metadata.version("mirrorstim")
    except importlib.metadata.PackageNotFoundError:
        version = "unknown"
    base: dict[str, ProvenanceValue] = {
        "tool": "mirrorstim.authoring.export",
        "tool_version": version,
        "created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
    }
    return base | dict(extra or {})


def _catalog_entry(catalog: Path, folder: Path, manifest: Manifest, manifest_path: Path | None) -> CatalogEntry:
    def relative(path: Path) -> str:
        return Path(os.path.relpath(path.resolve(), catalog.resolve())).as_posix()

    if manifest_path is not None:
        return ManifestEntry(id=manifest.id, manifest=relative(manifest_path))
    media = Media(**{key: relative(folder / value) for key, value in manifest.media.items()})
    return ForeignEntry(
        id=manifest.id,
        media=media,
        layout=manifest.layout,
        swap_eyes=manifest.swap_eyes,
        **Description.of(manifest).fields(),
    )
