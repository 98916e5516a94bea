"""What to load: a `StimulusSpec` from a manifest, a catalog entry, or a foreign movie plus a layout.

A spec is everything known about a stimulus before its media is opened: the stored streams
(`protocol.stimulus.StreamSource`: role, path, video file or image folder, stream title), the layout,
`swap_eyes`, and what the manifest or catalog promises (frame count, rate, eye size, display aspect,
colour matrix and range, checksums). Fields left None are probed from the media (`presenter.media.probe`).
References are resolved by the format's own rules (`protocol.stimulus.ref`), as authoring's reader does.

    spec_from_manifest("grasp-01.stim.toml")
    spec_from_path("pal-recording", catalog="stimuli/")
    spec_from_path("film.mkv", layout="side-by-side")
    spec_from_path("left.mkv", right="right.mkv")       # separate layout, two files
    spec_from_path("film.mkv")                          # a manifest beside it, or the layout detected
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

from presenter.errors import StimulusError
from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    CHECKSUM_ALGORITHM,
    LAYOUT_KINDS,
    ColorMatrix,
    ColorRange,
    ForeignEntry,
    Layout,
    LayoutKind,
    Manifest,
    StimulusRef,
    StreamSource,
    movie_facts,
    ref_from_foreign,
    ref_from_manifest,
    resolve_stimulus,
)

__all__ = [
    "LAYOUT_KINDS",
    "StimulusSpec",
    "spec_from_foreign",
    "spec_from_manifest",
    "spec_from_path",
]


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
    checksum_algorithm: str = CHECKSUM_ALGORITHM
    origin: str = ""  # the manifest or catalog it came from, for messages
    codec: str = field(default="")
    notes: tuple[str, ...] = ()  # how a foreign movie's layout was told (for `inspect`)
    to_8bit: bool = False  # 10/12-bit YUV, 16-bit RGB sources: convert to 8 bits instead of keeping 16-bit planes

    @property
    def where(self) -> str:
        """'stimulus 'id' (file, ...)' for messages."""
        paths = ", ".join(dict.fromkeys(str(source.path) for source in self.sources))
        return f"stimulus {self.stimulus_id!r} ({paths})"


def _refuse(exc: StimulusFormatError) -> StimulusError:
    return StimulusError(str(exc))


def _spec(ref: StimulusRef) -> StimulusSpec:
    given, manifest = ref.description, ref.manifest
    return StimulusSpec(
        stimulus_id=ref.stimulus_id,
        layout=ref.layout,
        sources=ref.sources,
        swap_eyes=ref.swap_eyes,
        frame_count=given.frame_count,
        fps=given.frame_rate,
        eye_size=given.eye_size,
        display_aspect=given.display_aspect,
        color_matrix=given.color_matrix,
        color_range=given.color_range,
        checksums=dict(manifest.checksums.streams) if manifest is not None and manifest.checksums is not None else None,
        checksum_algorithm=manifest.checksums.algorithm
        if manifest is not None and manifest.checksums
        else CHECKSUM_ALGORITHM,
        origin=ref.origin,
        codec=manifest.codec if manifest is not None else "",
        notes=ref.notes,
    )


def spec_from_manifest(path: Path | str, manifest: Manifest | None = None) -> StimulusSpec:
    """The spec of a `<name>.stim.toml` (read here unless given)."""
    try:
        return _spec(ref_from_manifest(path, manifest))
    except StimulusFormatError as exc:
        raise _refuse(exc) from exc


def spec_from_foreign(folder: Path | str, entry: ForeignEntry) -> StimulusSpec:
    """The spec of a catalog entry for a foreign movie (media relative to the catalog folder)."""
    return _spec(ref_from_foreign(folder, entry))


def spec_from_path(
    path: Path | str,
    *,
    catalog: Path | str | None = None,
    layout: LayoutKind | None = None,
    **movie_options: object,
) -> StimulusSpec:
    """What the CLI's STIMULUS argument names: an id in `catalog`, a manifest, or a foreign movie."""
    try:
        return _spec(resolve_stimulus(path, catalog=catalog, layout=layout, facts=movie_facts, **movie_options))  # type: ignore[arg-type]
    except StimulusFormatError as exc:
        raise _refuse(exc) from exc
