"""The catalog: a folder of stimuli with a `catalog.toml` listing ids and files; presenters load by id.

    # mirrorstim catalog; the format is defined in protocol/stimulus/catalog.py
    schema_version = 1

    [[stimulus]]                      # a stimulus with a manifest (written by authoring)
    id = "grasp-01"
    manifest = "grasp-01.stim.toml"   # relative to the catalog folder

    [[stimulus]]                      # a foreign movie: no manifest, its layout given here
    id = "pal-recording"
    layout = "row-interleaved"
    left_rows = "even"                # as in a manifest: left_rows / first_eye where the layout needs it
    swap_eyes = false                 # optional
    fps = 25                          # optional, like every key below: the presenter probes what is absent
    frame_count = 250
    eye_size = [768, 288]
    display_aspect = "4/3"
    color_matrix = "bt601"
    color_range = "limited"

    [stimulus.media]                  # the same media keys as a manifest's [media]
    file = "recordings/pal.mkv"

An entry with `manifest` has only `id` and `manifest`; an entry without has `layout` and `[media]`.
Ids are unique; every manifest and media path must exist; unknown keys are refused. Errors are
`StimulusFormatError`s naming the file, the entry (`[stimulus #2]`, counting from 1) and the key; an
unknown id in `Catalog.lookup` is an `UnknownStimulusError` that lists the known ids.

`read_catalog` refuses the whole file for one bad entry (what a writer wants). A presenter serves the
rest instead: `read_catalog_entries` returns the good entries as a `Catalog` and each bad one as a
`BrokenEntry` with its error (and its id, where it has a valid one); only a catalog file that cannot
be read at all is refused.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from typing import Annotated, Any, ClassVar

import tomli_w

from protocol.errors import ErrorCode, StimulusFormatError, ValidationError
from protocol.schema.compound_specs import Check, TupleOf
from protocol.schema.files import load_toml, missing_reason, read_record, refuse
from protocol.schema.records import Record, Spec
from protocol.schema.specs import Text, Version
from protocol.stimulus.manifest_io import MANIFEST_SUFFIX, check_media_exist, read_manifest, storage_to_toml
from protocol.stimulus.manifest_schema import ForeignEntryFile
from protocol.stimulus.model import STIMULUS_ID, ColorMatrix, ColorRange, Layout, Manifest, Media
from protocol.util.atomic_files import write_atomic
from protocol.util.toml_text import inline_short_arrays

__all__ = [
    "CATALOG_FILE",
    "CATALOG_SCHEMA_VERSION",
    "BrokenEntry",
    "Catalog",
    "CatalogEntry",
    "ForeignEntry",
    "ManifestEntry",
    "UnknownStimulusError",
    "add_to_catalog",
    "catalog_path",
    "check_entry",
    "read_catalog",
    "read_catalog_entries",
    "read_entry_manifest",
    "validate_catalog",
    "write_catalog",
]

CATALOG_FILE = "catalog.toml"
CATALOG_SCHEMA_VERSION = 1
KIND = "catalog"
MAX_ENTRIES = 100_000
_HEADER = "# mirrorstim catalog; the format is defined in protocol/stimulus/catalog.py\n"


class UnknownStimulusError(StimulusFormatError):
    """`Catalog.lookup` of an id the catalog does not list; `.stimulus_id`, `.known_ids` say which."""

    def __init__(self, message: str, *, stimulus_id: str, known_ids: tuple[str, ...]) -> None:
        super().__init__(message)
        self.stimulus_id = stimulus_id
        self.known_ids = known_ids


MANIFEST_PATH = Check(
    Text(1, 4096), lambda path: path.endswith(MANIFEST_SUFFIX), f"a path to a <name>{MANIFEST_SUFFIX} file"
)


@dataclass(frozen=True, slots=True, kw_only=True)
class ManifestEntry(Record):
    """A stimulus with a manifest; `manifest` is relative to the catalog folder."""

    ALLOWED: ClassVar[str] = "a table"
    id: Annotated[str, STIMULUS_ID]
    manifest: Annotated[str, MANIFEST_PATH]


@dataclass(frozen=True, slots=True, kw_only=True)
class ForeignEntry:
    """A foreign movie without a manifest: layout and media given in the catalog; None = probe the file
    (its keys and their rules: `protocol.stimulus.manifest_schema.ForeignEntryFile`)."""

    id: str
    media: Media
    layout: Layout
    swap_eyes: bool = False
    frame_rate: Fraction | None = None
    frame_count: int | None = None
    eye_size: tuple[int, int] | None = None
    display_aspect: Fraction | None = None
    color_matrix: ColorMatrix | None = None
    color_range: ColorRange | None = None

    @property
    def fps(self) -> float | None:
        return None if self.frame_rate is None else float(self.frame_rate)


CatalogEntry = ManifestEntry | ForeignEntry


@dataclass(frozen=True, slots=True, kw_only=True)
class BrokenEntry:
    """A catalog entry that cannot be used: its place (`[stimulus #index]`, from 1), its id when it has
    a valid one (None otherwise), and the error naming the file, entry and key."""

    index: int
    id: str | None
    error: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Catalog:
    """The parsed `catalog.toml`. `source` (the file it was read from) only names it in messages."""

    schema_version: int = CATALOG_SCHEMA_VERSION
    entries: tuple[CatalogEntry, ...] = ()
    source: Path | None = field(default=None, compare=False)

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(entry.id for entry in self.entries)

    def lookup(self, stimulus_id: str) -> CatalogEntry:
        for entry in self.entries:
            if entry.id == stimulus_id:
                return entry
        where = f"catalog '{self.source}'" if self.source is not None else "catalog"
        known = ", ".join(self.ids) if self.entries else "none (the catalog is empty)"
        raise UnknownStimulusError(
            f"{where}: no stimulus with id {stimulus_id!r}; known ids: {known}",
            stimulus_id=stimulus_id,
            known_ids=self.ids,
        )

    def with_entry(self, entry: CatalogEntry, *, replace_existing: bool = True) -> Catalog:
        """A catalog with `entry` added, or replacing the entry of the same id in place."""
        if entry.id not in self.ids:
            return replace(self, entries=(*self.entries, entry))
        if not replace_existing:
            raise StimulusFormatError(
                f"catalog '{self.source or '<catalog>'}': id {entry.id!r} is already listed (replace_existing=False)"
            )
        return replace(self, entries=tuple(entry if e.id == entry.id else e for e in self.entries))


def catalog_path(folder: Path | str) -> Path:
    return Path(folder) / CATALOG_FILE


@dataclass(frozen=True, slots=True)
class _Entry(Spec):
    """One [[stimulus]] entry as written, read on its own afterwards (`_Entries.parse`): a bad entry
    need not refuse the others."""

    def coerce(self, value: object, path: str) -> object:
        return value

    def describe(self) -> str:
        return _ENTRY_TABLE


_ENTRY_TABLE = "a [[stimulus]] table"


@dataclass(frozen=True, slots=True, kw_only=True)
class _CatalogFile(Record):
    schema_version: Annotated[
        int, Version(CATALOG_SCHEMA_VERSION, f"{CATALOG_SCHEMA_VERSION} (the version this reader understands)")
    ]
    stimulus: Annotated[
        tuple[object, ...], TupleOf(_Entry(), MAX_ENTRIES, rule="[[stimulus]] tables, one per entry")
    ] = ()


class _Entries:
    """The entries of one catalog file's data, read and checked one by one (messages name the file,
    the entry and the key)."""

    def __init__(self, folder: Path, raw: tuple[object, ...]) -> None:
        self.folder = folder
        self.path = catalog_path(folder)
        self.raw = raw
        self.first_index: dict[str, int] = {}  # id -> index of the entry that has it, as entries pass

    def fail(self, index: int, field_path: str, code: ErrorCode, allowed: str) -> Exception:
        return refuse(self.raw[index], field_path, code, allowed, kind=KIND, path=self.path, at=f"stimulus[{index}]")

    def parse(self, index: int) -> CatalogEntry:
        raw, at = self.raw[index], f"stimulus[{index}]"
        if not isinstance(raw, Mapping):
            raise refuse({"stimulus": self.raw}, at, ErrorCode.BAD_TYPE, _ENTRY_TABLE, kind=KIND, path=self.path)
        if "manifest" in raw:
            return read_record(ManifestEntry, raw, kind=KIND, path=self.path, at=at)
        if "layout" not in raw:
            raise self.fail(index, "layout", ErrorCode.MISSING_FIELD,
                            "the movie's layout (an entry without a manifest is a foreign movie and needs its layout)")  # fmt: skip
        keys = read_record(ForeignEntryFile, raw, kind=KIND, path=self.path, at=at)
        return ForeignEntry(id=keys.id, media=keys.media, layout=keys.layout_of, swap_eyes=keys.swap_eyes,
                            frame_rate=keys.fps, frame_count=keys.frame_count, eye_size=keys.eye_size,
                            display_aspect=keys.display_aspect, color_matrix=keys.color_matrix,
                            color_range=keys.color_range)  # fmt: skip

    def check(self, index: int, entry: CatalogEntry, *, check_files: bool, unique: bool = True) -> None:
        """The checks beyond one entry's keys: a unique id, and (with `check_files`) files that exist."""
        if unique and entry.id in self.first_index:
            raise self.fail(index, "id", ErrorCode.OUT_OF_RANGE,
                            f"a unique id; stimulus #{self.first_index[entry.id] + 1} has it already")  # fmt: skip
        if check_files and isinstance(entry, ManifestEntry) and not (self.folder / entry.manifest).is_file():
            reason = missing_reason(self.folder / entry.manifest)
            raise self.fail(index, "manifest", ErrorCode.OUT_OF_RANGE, f"an existing manifest ({reason})")
        if check_files and isinstance(entry, ForeignEntry):
            check_media_exist(self.folder, entry.layout, entry.media, kind=KIND, path=self.path,
                              data=self.raw[index], at=f"stimulus[{index}]")  # fmt: skip
        if unique:
            self.first_index[entry.id] = index


def _read_file(folder: Path) -> _Entries:
    """The catalog file's entries, its top table (schema version, [[stimulus]]) checked."""
    if not folder.is_dir():
        raise StimulusFormatError(f"{KIND} folder '{folder}': not a folder (expected a folder holding {CATALOG_FILE})")
    path = catalog_path(folder)
    top = read_record(_CatalogFile, load_toml(path, KIND), kind=KIND, path=path)
    return _Entries(folder, top.stimulus)


def read_catalog(folder: Path | str, *, check_files: bool = True) -> Catalog:
    """Read and validate `<folder>/catalog.toml`: any bad entry refuses the whole file."""
    folder = Path(folder)
    entries = _read_file(folder)
    parsed = []
    for index in range(len(entries.raw)):
        entry = entries.parse(index)
        entries.check(index, entry, check_files=check_files)
        parsed.append(entry)
    return Catalog(schema_version=CATALOG_SCHEMA_VERSION, entries=tuple(parsed), source=entries.path)


def read_catalog_entries(folder: Path | str) -> tuple[Catalog, tuple[BrokenEntry, ...]]:
    """Read `<folder>/catalog.toml` entry by entry: the good entries (files checked) and the bad ones.

    A `StimulusFormatError` only when the file itself is missing, unreadable or not a catalog."""
    folder = Path(folder)
    entries = _read_file(folder)
    good: list[CatalogEntry] = []
    broken: list[BrokenEntry] = []
    for index, raw in enumerate(entries.raw):
        try:
            entry = entries.parse(index)
            entries.check(index, entry, check_files=True)
        except StimulusFormatError as exc:
            stated = raw.get("id") if isinstance(raw, Mapping) else None
            named = (
                stated if isinstance(stated, str) and _valid_id(stated) and stated not in entries.first_index else None
            )
            broken.append(BrokenEntry(index=index + 1, id=named, error=str(exc)))
            continue
        good.append(entry)
    return Catalog(schema_version=CATALOG_SCHEMA_VERSION, entries=tuple(good), source=entries.path), tuple(broken)


def _valid_id(value: str) -> bool:
    try:
        STIMULUS_ID.coerce(value, "id")
    except ValidationError:
        return False
    return True


def _entry_to_dict(entry: CatalogEntry) -> dict[str, Any]:
    if isinstance(entry, ManifestEntry):
        return {"id": entry.id, "manifest": entry.manifest}
    video = {"fps": entry.frame_rate, "frame_count": entry.frame_count, "eye_size": entry.eye_size,
             "display_aspect": entry.display_aspect, "color_matrix": entry.color_matrix,
             "color_range": entry.color_range}  # fmt: skip
    return (
        {"id": entry.id} | storage_to_toml(entry.layout, entry.swap_eyes, video) | {"media": dict(entry.media.items())}
    )


def validate_catalog(catalog: Catalog, folder: Path | str, *, check_files: bool = True) -> None:
    """Refuse bad ids, duplicate ids, bad entries and (with `check_files`) paths that do not exist, as
    the catalog's file would be refused."""
    folder = Path(folder)
    if catalog.schema_version != CATALOG_SCHEMA_VERSION:
        data = {"schema_version": catalog.schema_version}
        read_record(_CatalogFile, data, kind=KIND, path=catalog_path(folder))
    entries = _Entries(folder, tuple(_entry_to_dict(entry) for entry in catalog.entries))
    for index in range(len(entries.raw)):
        entries.check(index, entries.parse(index), check_files=check_files)


def check_entry(folder: Path | str, index: int, entry: CatalogEntry, *, check_files: bool = True) -> None:
    """Refuse one bad entry, the `index`-th (from 0) of `<folder>/catalog.toml`: every check of
    `validate_catalog` but uniqueness. A lister that reads the catalog with `check_files=False` calls
    this per entry to report an entry whose files are missing without failing the others."""
    raw: list[object] = [{} for _ in range(index)]  # the entry's place, for its section's number
    entries = _Entries(Path(folder), (*raw, _entry_to_dict(entry)))
    entries.check(index, entries.parse(index), check_files=check_files, unique=False)


def _entry_to_toml(entry: CatalogEntry) -> str:
    body = _entry_to_dict(entry)
    media = body.pop("media", None)
    text = "\n[[stimulus]]\n" + tomli_w.dumps(body)
    return text if media is None else text + "\n[stimulus.media]\n" + tomli_w.dumps(media)


def write_catalog(folder: Path | str, catalog: Catalog, *, check_files: bool = True) -> Path:
    """Validate and write `<folder>/catalog.toml` atomically (removing what killed saves of it left);
    returns its path."""
    folder = Path(folder)
    validate_catalog(catalog, folder, check_files=check_files)
    text = _HEADER + tomli_w.dumps({"schema_version": catalog.schema_version})
    text += "".join(_entry_to_toml(entry) for entry in catalog.entries)
    path = catalog_path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_atomic(path, inline_short_arrays(text))
    return path


def add_to_catalog(
    folder: Path | str, entries: CatalogEntry | Iterable[CatalogEntry], *, replace_existing: bool = True
) -> Catalog:
    """Add (or replace, by id) entries in `<folder>/catalog.toml`, creating the catalog if there is none."""
    folder = Path(folder)
    catalog = read_catalog(folder) if catalog_path(folder).exists() else Catalog(source=catalog_path(folder))
    for entry in [entries] if isinstance(entries, ManifestEntry | ForeignEntry) else entries:
        catalog = catalog.with_entry(entry, replace_existing=replace_existing)
    write_catalog(folder, catalog)
    return catalog


def read_entry_manifest(folder: Path | str, entry: ManifestEntry) -> Manifest:
    """Read the manifest of a catalog entry; its id must be the entry's id."""
    folder = Path(folder)
    manifest = read_manifest(folder / entry.manifest)
    if manifest.id != entry.id:
        allowed = f"the id of its manifest '{entry.manifest}', which is {manifest.id!r}"
        raise refuse({"id": entry.id}, "id", ErrorCode.OUT_OF_RANGE, allowed, kind=KIND, path=catalog_path(folder))
    return manifest
