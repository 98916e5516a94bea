"""The stimulus manifest as frozen dataclasses, its validation and the layout geometry.

The format is defined in `protocol.stimulus` (read that docstring); this module holds `Manifest`,
`Media`, `Layout`, `Checksums`, `validate_manifest` and the pure helpers both sides of the format use:
which streams a layout stores (`stream_roles`, `stream_sources`), their frame size and count, and the
frame files of an image folder.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

from protocol.checksum import CHECKSUM_ALGORITHMS, is_digest
from protocol.errors import StimulusFormatError
from protocol.stimulus_fields import Table, check_choice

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
    "RowParity",
    "StreamRole",
    "StreamSource",
    "check_description",
    "check_id",
    "check_layout_and_media",
    "list_image_frames",
    "resolve_media",
    "stored_frame_size",
    "stream_frame_count",
    "stream_roles",
    "stream_sources",
    "validate_manifest",
]

SCHEMA_VERSION = 1

LayoutKind = Literal["separate", "side-by-side", "top-bottom", "row-interleaved", "frame-sequential", "image-folders"]
LAYOUTS: tuple[LayoutKind, ...] = (
    "separate",
    "side-by-side",
    "top-bottom",
    "row-interleaved",
    "frame-sequential",
    "image-folders",
)
RowParity = Literal["even", "odd"]
ROW_PARITIES: tuple[RowParity, ...] = ("even", "odd")
Eye = Literal["left", "right"]
EYES: tuple[Eye, ...] = ("left", "right")
StreamRole = Literal["left", "right", "frames"]
ColorMatrix = Literal["bt601", "bt709"]
COLOR_MATRICES: tuple[ColorMatrix, ...] = ("bt601", "bt709")
ColorRange = Literal["full", "limited"]
COLOR_RANGES: tuple[ColorRange, ...] = ("full", "limited")
ProvenanceValue = str | int | float | bool

IMAGE_SUFFIXES: tuple[str, ...] = (".bmp", ".jpeg", ".jpg", ".png", ".tif", ".tiff")

MAX_FPS = 1000
MAX_FRAME_COUNT = 10_000_000
MAX_EYE_SIDE = 16384  # one eye's picture must fit one GPU texture
MIN_ASPECT, MAX_ASPECT = Fraction(1, 10), Fraction(10)
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")
_CODEC_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}$")
_PROVENANCE_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]{0,63}$")
ID_ALLOWED = "an id of 1-128 letters, digits, '.', '_' or '-' starting with a letter or digit"


@dataclass(frozen=True, slots=True, kw_only=True)
class Layout:
    """How the eyes are stored. `left_rows` only for row-interleaved, `first_eye` only for frame-sequential."""

    kind: LayoutKind
    left_rows: RowParity | None = None
    first_eye: Eye | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Media:
    """The media paths, relative to the manifest (or catalog) folder: `file`, or `left` and `right`."""

    file: str | None = None
    left: str | None = None
    right: str | None = None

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


def check_id(table: Table, value: object) -> str:
    """`value` if it is a safe stimulus id (usable as a file name stem), else the file/key error."""
    if not isinstance(value, str) or _ID_RE.fullmatch(value) is None:
        raise table.error("id", value, ID_ALLOWED)
    return value


def check_layout_and_media(table: Table, layout: Layout, media: Media, *, media_section: str = "media") -> None:
    """Refuse a layout with a missing/misplaced option and media keys that do not fit the layout."""
    check_choice(table, "layout", layout.kind, LAYOUTS)
    if layout.kind == "row-interleaved":
        if layout.left_rows is None:
            raise table.problem("layout 'row-interleaved' needs left_rows = 'even' or 'odd' (the left eye's rows)")
        check_choice(table, "left_rows", layout.left_rows, ROW_PARITIES)
    elif layout.left_rows is not None:
        raise table.error("left_rows", layout.left_rows, f"no left_rows for layout {layout.kind!r} (row-interleaved only)")
    if layout.kind == "frame-sequential":
        if layout.first_eye is None:
            raise table.problem("layout 'frame-sequential' needs first_eye = 'left' or 'right'")
        check_choice(table, "first_eye", layout.first_eye, EYES)
    elif layout.first_eye is not None:
        raise table.error(
            "first_eye", layout.first_eye, f"no first_eye for layout {layout.kind!r} (frame-sequential only)"
        )
    section = Table({}, kind=table.kind, path=table.path, section=media_section)
    keys = {key for key, _ in media.items()}
    if layout.kind == "image-folders":
        allowed = [{"left", "right"}]
        wanted = "left and right (one image folder per eye)"
    elif layout.kind == "separate":
        allowed = [{"file"}, {"left", "right"}]
        wanted = "file (one Matroska file with streams titled left/right) or left and right (two files)"
    else:
        allowed = [{"file"}]
        wanted = f"file (layout {layout.kind!r} stores both eyes in one stream)"
    if keys not in allowed:
        raise section.problem(f"media keys {sorted(keys)} do not fit layout {layout.kind!r}: expected {wanted}")
    for key, value in media.items():
        if not isinstance(value, str) or not value.strip() or "\0" in value:
            raise section.error(key, value, "a non-empty path relative to the manifest's folder")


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


def check_description(table: Table, description: Description) -> None:
    """Range checks of the video fields a manifest requires and a catalog entry may give (None: absent)."""
    frame_rate, frame_count, eye_size = description.frame_rate, description.frame_count, description.eye_size
    if frame_rate is not None and not (0 < frame_rate <= MAX_FPS):
        raise table.error("fps", frame_rate, f"a positive frame rate up to {MAX_FPS} (e.g. 25, 50, '30000/1001')")
    if frame_count is not None and (
        isinstance(frame_count, bool) or not isinstance(frame_count, int) or not 1 <= frame_count <= MAX_FRAME_COUNT
    ):
        raise table.error("frame_count", frame_count, f"an integer from 1 to {MAX_FRAME_COUNT} (frames per eye)")
    if eye_size is not None:
        ok = len(eye_size) == 2 and all(
            isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= MAX_EYE_SIDE for v in eye_size
        )
        if not ok:
            raise table.error("eye_size", eye_size, f"[width, height] of one eye, integers from 1 to {MAX_EYE_SIDE}")
    aspect = description.display_aspect
    if aspect is not None and not (MIN_ASPECT <= aspect <= MAX_ASPECT):
        raise table.error("display_aspect", aspect, "a width/height ratio from 1/10 to 10, e.g. '4/3'")
    if description.color_matrix is not None:
        check_choice(table, "color_matrix", description.color_matrix, COLOR_MATRICES)
    if description.color_range is not None:
        check_choice(table, "color_range", description.color_range, COLOR_RANGES)


def validate_manifest(manifest: Manifest, path: Path | str = "<manifest>") -> None:
    """Refuse a manifest whose fields break the format; messages name `path`, the field and the value."""
    table = Table({}, kind="stimulus manifest", path=path)
    if manifest.schema_version != SCHEMA_VERSION:
        raise table.error("schema_version", manifest.schema_version, f"{SCHEMA_VERSION}")
    check_id(table, manifest.id)
    check_layout_and_media(table, manifest.layout, manifest.media)
    if not isinstance(manifest.swap_eyes, bool):
        raise table.error("swap_eyes", manifest.swap_eyes, "true or false")
    check_description(table, Description.of(manifest))
    if not isinstance(manifest.codec, str) or _CODEC_RE.fullmatch(manifest.codec) is None:
        raise table.error("codec", manifest.codec, "a codec name such as mjpeg, ffv1, h264 or png")
    if manifest.checksums is not None:
        _check_checksums(Table({}, kind=table.kind, path=path, section="checksums"), manifest)
    _check_provenance(Table({}, kind=table.kind, path=path, section="provenance"), manifest.provenance)


def _check_checksums(table: Table, manifest: Manifest) -> None:
    checksums = manifest.checksums
    if checksums is None:
        return
    check_choice(table, "algorithm", checksums.algorithm, CHECKSUM_ALGORITHMS)
    roles = manifest.roles
    for role in checksums.streams:
        if role not in roles:
            raise table.problem(
                f"unknown key {role!r}; layout {manifest.layout.kind!r} stores streams {', '.join(roles)}"
            )
    expected = manifest.stream_frames
    for role in roles:
        if role not in checksums.streams:
            raise table.problem(f"missing key {role!r} (layout {manifest.layout.kind!r} stores {', '.join(roles)})")
        digests = checksums.streams[role]
        if len(digests) != expected:
            raise table.problem(
                f"{role} lists {len(digests)} digests: expected {expected}, one per stored frame of the stream"
            )
        for index, digest in enumerate(digests):
            if not is_digest(digest):
                raise table.error(f"{role}[{index}]", digest, "16 lower-case hex digits")


def _check_provenance(table: Table, provenance: Mapping[str, object]) -> None:
    for key, value in provenance.items():
        if not isinstance(key, str) or _PROVENANCE_KEY_RE.fullmatch(key) is None:
            raise table.problem(f"key {key!r}: expected 1-64 letters, digits, '_', '.' or '-' starting with a letter")
        number_ok = isinstance(value, int) or (isinstance(value, float) and math.isfinite(value))
        if not (isinstance(value, str) or number_ok):
            raise table.error(key, value, "a string, a finite number or a boolean (provenance is a flat table)")
