"""The keys of a stimulus manifest and of a catalog's foreign-movie entry, each declared once.

A manifest (`ManifestFile`) and a foreign entry (`ForeignEntryFile`) share the keys that say how the
eyes are stored (`StorageKeys`: layout, left_rows, first_eye, swap_eyes, [media]) and the video keys
(fps, frame_count, eye_size, display_aspect, color_matrix, color_range), which a manifest requires
and a foreign entry may leave to the presenter's probe. The rules across keys are the records'
`check`s: a layout's option where it needs one and nowhere else, media keys that fit the layout, and
one checksum list per stored stream. `protocol.stimulus.manifest_io` and `protocol.stimulus.catalog` read files through
these records (`protocol.schema.files.read_record`), so every refusal names the file, the section
and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Annotated, ClassVar

from protocol.errors import ErrorCode, ValidationError
from protocol.schema.compound_specs import Check, MapOf, Maybe, Nested, TupleOf
from protocol.schema.records import Record
from protocol.schema.specs import Bool, Choice, Int, Ratio, Scalar, Text, Version
from protocol.schema.stimulus_values import MAX_EYE_SIDE, MAX_FPS, MAX_FRAME_COUNT
from protocol.stimulus.checksum import CHECKSUM_ALGORITHMS, is_digest
from protocol.stimulus.model import (
    COLOR_MATRICES,
    COLOR_RANGES,
    EYES,
    LAYOUTS,
    MAX_ASPECT,
    MIN_ASPECT,
    ROW_PARITIES,
    SCHEMA_VERSION,
    STIMULUS_ID,
    ColorMatrix,
    ColorRange,
    Eye,
    Layout,
    LayoutKind,
    Media,
    ProvenanceValue,
    RowParity,
    stream_frame_count,
    stream_roles,
)

__all__ = [
    "DISPLAY_ASPECT",
    "FPS",
    "ChecksumsTable",
    "ForeignEntryFile",
    "ManifestFile",
    "StorageKeys",
    "parse_aspect_text",
]

LAYOUT = Choice(LAYOUTS, quoted=False)
LEFT_ROWS = Choice(ROW_PARITIES, quoted=False)
FIRST_EYE = Choice(EYES, quoted=False)
FPS = Ratio(Fraction(0), Fraction(MAX_FPS), lo_open=True,
            rule=f"a positive frame rate up to {MAX_FPS} (e.g. 25, 50, '30000/1001')")  # fmt: skip
FRAME_COUNT = Int(1, MAX_FRAME_COUNT, rule=f"an integer from 1 to {MAX_FRAME_COUNT} (frames per eye)")
EYE_SIZE = TupleOf(Int(1, MAX_EYE_SIDE), 2, min_items=2,
                   rule=f"[width, height] of one eye, two integers from 1 to {MAX_EYE_SIDE}")  # fmt: skip
DISPLAY_ASPECT = Ratio(MIN_ASPECT, MAX_ASPECT, rule="a width/height ratio from 1/10 to 10, e.g. '4/3'")
COLOR_MATRIX = Choice(COLOR_MATRICES, quoted=False)
COLOR_RANGE = Choice(COLOR_RANGES, quoted=False)
CODEC = Text(1, 64, pattern=r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}", rule="a codec name such as mjpeg, ffv1, h264 or png")
DIGESTS = Maybe(TupleOf(Check(Text(16, 16), is_digest, "16 lower-case hex digits"), 2 * MAX_FRAME_COUNT),
                says_null=False)  # fmt: skip
PROVENANCE = MapOf(
    Text(1, 64, pattern=r"[A-Za-z_][A-Za-z0-9_.-]{0,63}", rule="1-64 letters, digits, '_', '.' or '-' starting with a letter"),
    Scalar(rule="a string, a finite number or a boolean (provenance is a flat table)"),
    4096,
)  # fmt: skip


def parse_aspect_text(text: str) -> Fraction | None:
    """A display aspect as people write it on a command line ('16:9', '4/3'; '1.5' is not exact),
    within the format's 1/10 .. 10; None when it is not one."""
    try:
        return DISPLAY_ASPECT.coerce(text.replace(":", "/"), "")  # type: ignore[return-value]
    except ValidationError:
        return None


def aspect_label(aspect: Fraction | float) -> str:
    """One eye's shown aspect as every command prints it: 'display aspect 4:3 (1.333)'."""
    exact = aspect if isinstance(aspect, Fraction) else Fraction(aspect).limit_denominator(1000)
    return f"display aspect {exact.numerator}:{exact.denominator} ({float(aspect):.4g})"


def _refuse(field_path: str, code: ErrorCode, allowed: str) -> None:
    raise ValidationError(f"field '{field_path}': expected {allowed}", code=code, field=field_path, allowed=allowed)


_MEDIA_KEYS: dict[str, tuple[tuple[frozenset[str], ...], str]] = {
    "image-folders": ((frozenset({"left", "right"}),), "left and right (one image folder per eye)"),
    "separate": (
        (frozenset({"file"}), frozenset({"left", "right"})),
        "file (one Matroska file with streams titled left/right) or left and right (two files)",
    ),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class StorageKeys(Record):
    """How the eyes are stored: the layout, its option, swap_eyes and the media."""

    ALLOWED: ClassVar[str] = "a table"
    layout: Annotated[LayoutKind, LAYOUT]
    left_rows: Annotated[RowParity | None, Maybe(LEFT_ROWS, says_null=False)] = None  # row-interleaved only
    first_eye: Annotated[Eye | None, Maybe(FIRST_EYE, says_null=False)] = None  # frame-sequential only
    swap_eyes: Annotated[bool, Bool()] = False
    media: Annotated[Media, Nested(Media)]

    @property
    def layout_of(self) -> Layout:
        return Layout(kind=self.layout, left_rows=self.left_rows, first_eye=self.first_eye)

    def check(self) -> None:
        for option, parity, needed_by in (("left_rows", "even or odd (the left eye's rows)", "row-interleaved"),
                                          ("first_eye", "left or right", "frame-sequential")):  # fmt: skip
            value = getattr(self, option)
            if self.layout == needed_by and value is None:
                _refuse(option, ErrorCode.MISSING_FIELD, f"{parity} for layout '{needed_by}'")
            if self.layout != needed_by and value is not None:
                _refuse(option, ErrorCode.OUT_OF_RANGE, f"no {option} for layout {self.layout!r} ({needed_by} only)")
        allowed, wanted = _MEDIA_KEYS.get(self.layout, ((frozenset({"file"}),), "file (both eyes in one stream)"))
        keys = frozenset(key for key, _ in self.media.items())
        if keys not in allowed:
            given = ", ".join(sorted(keys)) or "none"
            _refuse("media", ErrorCode.OUT_OF_RANGE, f"keys that fit layout {self.layout!r}: {wanted}; it has {given}")


@dataclass(frozen=True, slots=True, kw_only=True)
class ChecksumsTable(Record):
    """`[checksums]`: the algorithm and one digest per stored frame of each stream."""

    ALLOWED: ClassVar[str] = "a table"
    algorithm: Annotated[str, Choice(CHECKSUM_ALGORITHMS, quoted=False)]
    left: Annotated[tuple[str, ...] | None, DIGESTS] = None
    right: Annotated[tuple[str, ...] | None, DIGESTS] = None
    frames: Annotated[tuple[str, ...] | None, DIGESTS] = None

    def streams(self) -> dict[str, tuple[str, ...]]:
        return {role: digests for role in ("left", "right", "frames") if (digests := getattr(self, role)) is not None}


@dataclass(frozen=True, slots=True, kw_only=True)
class ManifestFile(StorageKeys):
    """A `<name>.stim.toml` manifest, key by key (`protocol.stimulus.manifest_io` turns it into a `Manifest`)."""

    schema_version: Annotated[
        int, Version(SCHEMA_VERSION, f"{SCHEMA_VERSION} (the version this reader understands)")
    ] = SCHEMA_VERSION
    id: Annotated[str, STIMULUS_ID]
    fps: Annotated[Fraction, FPS]
    frame_count: Annotated[int, FRAME_COUNT]
    eye_size: Annotated[tuple[int, int], EYE_SIZE]
    display_aspect: Annotated[Fraction, DISPLAY_ASPECT]
    color_matrix: Annotated[ColorMatrix, COLOR_MATRIX]
    color_range: Annotated[ColorRange, COLOR_RANGE]
    codec: Annotated[str, CODEC]
    checksums: Annotated[ChecksumsTable | None, Maybe(Nested(ChecksumsTable), says_null=False)] = None
    provenance: Annotated[dict[str, ProvenanceValue], PROVENANCE] = field(default_factory=dict)

    def check(self) -> None:
        StorageKeys.check(self)  # slots=True makes a new class: zero-argument super() cannot find it
        if self.checksums is None:
            return
        roles = stream_roles(self.layout_of, self.media)
        streams = self.checksums.streams()
        stored = f"layout {self.layout!r} stores streams {', '.join(roles)}"
        for role in streams:
            if role not in roles:
                _refuse(f"checksums.{role}", ErrorCode.UNKNOWN_FIELD, f"algorithm, {', '.join(roles)} ({stored})")
        expected = stream_frame_count(self.layout_of, self.frame_count)
        for role in roles:
            if role not in streams:
                _refuse(f"checksums.{role}", ErrorCode.MISSING_FIELD, f"{expected} digests ({stored})")
            if len(streams[role]) != expected:
                _refuse(f"checksums.{role}", ErrorCode.OUT_OF_RANGE,
                        f"{expected} digests, one per stored frame of the stream (it lists {len(streams[role])})")  # fmt: skip


@dataclass(frozen=True, slots=True, kw_only=True)
class ForeignEntryFile(StorageKeys):
    """A catalog entry for a foreign movie: its layout and media, and what the presenter would probe."""

    id: Annotated[str, STIMULUS_ID]
    fps: Annotated[Fraction | None, Maybe(FPS, says_null=False)] = None
    frame_count: Annotated[int | None, Maybe(FRAME_COUNT, says_null=False)] = None
    eye_size: Annotated[tuple[int, int] | None, Maybe(EYE_SIZE, says_null=False)] = None
    display_aspect: Annotated[Fraction | None, Maybe(DISPLAY_ASPECT, says_null=False)] = None
    color_matrix: Annotated[ColorMatrix | None, Maybe(COLOR_MATRIX, says_null=False)] = None
    color_range: Annotated[ColorRange | None, Maybe(COLOR_RANGE, says_null=False)] = None
