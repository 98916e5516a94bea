"""The stimulus manifest as frozen dataclasses, its validation and the layout geometry.

The format is defined in `protocol.stimulus` (read that docstring); this module holds `Manifest`,
`Media`, `Layout`, `Checksums` and the pure helpers both sides of the format use: which streams a
layout stores (`stream_roles`, `stream_sources`), their frame size and count, and the frame files of
an image folder. The file's keys and their rules are declared in `protocol.stimulus.manifest_schema`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from protocol.errors import StimulusFormatError
from protocol.schema.compound_specs import Check, Maybe
from protocol.schema.records import Record
from protocol.schema.specs import Text
from protocol.schema.stimulus_values import (  # the values the wire shares, re-exported with the format
    EYES,
    LAYOUTS,
    ROW_PARITIES,
    STIMULUS_ID,
    Eye,
    LayoutKind,
    RowParity,
)

__all__ = [
    "COLOR_MATRICES",
    "COLOR_RANGES",
    "EYES",
    "IMAGE_SUFFIXES",
    "LAYOUTS",
    "ROW_PARITIES",
    "SCHEMA_VERSION",
    "Checksums",
    "ColorMatrix",
    "ColorRange",
    "DESCRIPTION_FIELDS",
    "Description",
    "Eye",
    "Layout",
    "LayoutKind",
    "Manifest",
    "Media",
    "ProvenanceValue",
    "STIMULUS_ID",
    "RowParity",
    "StreamRole",
    "StreamSource",
    "list_image_frames",
    "resolve_media",
    "stored_frame_size",
    "stream_frame_count",
    "stream_roles",
    "stream_sources",
]

SCHEMA_VERSION = 1

StreamRole = Literal["left", "right", "frames"]
ColorMatrix = Literal["bt601", "bt709"]
COLOR_MATRICES: tuple[ColorMatrix, ...] = ("bt601", "bt709")
ColorRange = Literal["full", "limited"]
COLOR_RANGES: tuple[ColorRange, ...] = ("full", "limited")
ProvenanceValue = str | int | float | bool

IMAGE_SUFFIXES: tuple[str, ...] = (".bmp", ".jpeg", ".jpg", ".png", ".tif", ".tiff")

MIN_ASPECT, MAX_ASPECT = Fraction(1, 10), Fraction(10)
MEDIA_PATH = Maybe(Check(Text(1, 4096), lambda text: bool(text.strip()), "a non-empty path relative to the manifest's folder"),
                   says_null=False)  # fmt: skip


@dataclass(frozen=True, slots=True, kw_only=True)
class Layout:
    """How the eyes are stored. `left_rows` only for row-interleaved, `first_eye` only for frame-sequential."""

    kind: LayoutKind
    left_rows: RowParity | None = None
    first_eye: Eye | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Media(Record):
    """The media paths, relative to the manifest (or catalog) folder: `file`, or `left` and `right`
    (the `[media]` table; which keys a layout takes is `protocol.stimulus.manifest_schema`'s rule)."""

    ALLOWED: ClassVar[str] = "a table"
    file: Annotated[str | None, MEDIA_PATH] = None
    left: Annotated[str | None, MEDIA_PATH] = None
    right: Annotated[str | None, MEDIA_PATH] = None

    def items(self) -> tuple[tuple[str, str], ...]:
        """The (key, path) pairs that are set, in the order file, left, right."""
        pairs = (("file", self.file), ("left", self.left), ("right", self.right))
        return tuple((key, value) for key, value in pairs if value is not None)


@dataclass(frozen=True, slots=True, kw_only=True)
class Checksums:
    """Per-stream frame digests: role ("left", "right" or "frames") -> one digest per decoded frame."""

    algorithm: str
    streams: Mapping[str, tuple[str, ...]]


@dataclass(frozen=True, slots=True, kw_only=True)
class Manifest:
    """One stimulus: the parsed `<name>.stim.toml`. `frame_rate` is exact; `fps` is the same as a float."""

    schema_version: int = SCHEMA_VERSION
    id: str
    media: Media
    layout: Layout
    swap_eyes: bool = False
    frame_rate: Fraction
    frame_count: int
    eye_size: tuple[int, int]
    display_aspect: Fraction
    color_matrix: ColorMatrix
    color_range: ColorRange
    codec: str
    checksums: Checksums | None = None
    provenance: Mapping[str, ProvenanceValue] = field(default_factory=dict)

    @property
    def fps(self) -> float:
        return float(self.frame_rate)

    @property
    def roles(self) -> tuple[StreamRole, ...]:
        return stream_roles(self.layout, self.media)

    @property
    def stored_size(self) -> tuple[int, int]:
        return stored_frame_size(self.layout, self.eye_size)

    @property
    def stream_frames(self) -> int:
        """Frames in each stored stream: frame_count, or 2 * frame_count for frame-sequential."""
        return stream_frame_count(self.layout, self.frame_count)

    @property
    def pixel_aspect(self) -> Fraction:
        """The sample aspect ratio of one eye's pixels: display_aspect / (width / height)."""
        width, height = self.eye_size
        return self.display_aspect / Fraction(width, height)


@dataclass(frozen=True, slots=True, kw_only=True)
class StreamSource:
    """Where one stored stream lives: a video file (and which stream in it) or an image folder.

    `title` is "left" or "right" for the two-stream `separate` file (pick the stream with that title);
    None means the file's first video stream. `kind` is "images" for an image folder.
    """

    role: StreamRole
    path: Path
    kind: Literal["video", "images"]
    title: Eye | None = None


def stream_roles(layout: Layout, media: Media) -> tuple[StreamRole, ...]:
    if layout.kind in ("separate", "image-folders"):
        return ("left", "right")
    return ("frames",)


def stream_sources(base_dir: Path, layout: Layout, media: Media) -> tuple[StreamSource, ...]:
    """The stored streams of a (validated) layout + media, paths resolved against `base_dir`."""
    paths = resolve_media(base_dir, media)
    if layout.kind == "image-folders":
        return tuple(StreamSource(role=eye, path=paths[eye], kind="images") for eye in EYES)
    if layout.kind == "separate" and "file" in paths:
        return tuple(StreamSource(role=eye, path=paths["file"], kind="video", title=eye) for eye in EYES)
    if layout.kind == "separate":
        return tuple(StreamSource(role=eye, path=paths[eye], kind="video") for eye in EYES)
    return (StreamSource(role="frames", path=paths["file"], kind="video"),)


def resolve_media(base_dir: Path, media: Media) -> dict[str, Path]:
    """Media key ("file", "left", "right") -> path, relative paths taken from `base_dir` (the manifest's
    folder; pass `manifest_path.parent`). Absolute paths stay as they are."""
    return {key: base_dir / value for key, value in media.items()}


def stored_frame_size(layout: Layout, eye_size: tuple[int, int]) -> tuple[int, int]:
    """[width, height] of one stored frame of the layout for the given per-eye size."""
    width, height = eye_size
    if layout.kind == "side-by-side":
        return (2 * width, height)
    if layout.kind in ("top-bottom", "row-interleaved"):
        return (width, 2 * height)
    return (width, height)


def stream_frame_count(layout: Layout, frame_count: int) -> int:
    return 2 * frame_count if layout.kind == "frame-sequential" else frame_count


def list_image_frames(folder: Path) -> list[Path]:
    """The frame files of an image folder in frame order (see the format's definition)."""
    if not folder.is_dir():
        raise StimulusFormatError(f"image folder '{folder}': not a folder")
    files = [
        path
        for path in folder.iterdir()
        if not path.name.startswith(".") and path.suffix.lower() in IMAGE_SUFFIXES and path.is_file()
    ]
    return sorted(files, key=lambda path: path.name)


@dataclass(frozen=True, slots=True, kw_only=True)
class Description:
    """The video fields of a manifest or a foreign catalog entry; None where a catalog entry omits one."""

    frame_rate: Fraction | None = None
    frame_count: int | None = None
    eye_size: tuple[int, int] | None = None
    display_aspect: Fraction | None = None
    color_matrix: ColorMatrix | None = None
    color_range: ColorRange | None = None

    @classmethod
    def of(cls, source: object) -> Description:
        """The video fields of anything that has them (a `Manifest`, a catalog `ForeignEntry`)."""
        return cls(**{name: getattr(source, name) for name in DESCRIPTION_FIELDS})

    def fields(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in DESCRIPTION_FIELDS}


DESCRIPTION_FIELDS = ("frame_rate", "frame_count", "eye_size", "display_aspect", "color_matrix", "color_range")
