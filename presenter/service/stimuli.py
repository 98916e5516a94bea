"""The served catalog: what `catalog` lists and `load` finds, read when the service starts and on `rescan`.

    stimuli = ServedCatalog.read("stimuli/")        # catalog.toml, every manifest; probes foreign movies
    item = stimuli.get("grasp-01")                   # None when the catalog does not list it (or it is broken)
    stimuli.broken                                    # the entries that cannot be served, with their errors
    spec = stimuli.spec("grasp-01", LoadOptions(swap_eyes=True))   # in a loader thread: reads files

Reading happens before the service loop starts (never on the frame thread): the catalog file, each
entry's manifest and media paths, and for a foreign movie without `frame_count`/`fps` a probe of its
media. An entry that cannot be read or verified (a bad key, a missing manifest or media file, media
that cannot be probed) is kept as a `BrokenStimulus` with its error: logged as a warning, listed by
`catalog` with ok=false, answered with that error by `load`; the others are served. Only a catalog
file that cannot be read at all stops the start. A changed catalog is read again by `CatalogRescan`
(the `rescan` command, or `serve --watch` when the catalog's files change), in its own thread; the
service swaps it in between refreshes.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from presenter.errors import PresenterError, StimulusError
from presenter.media.probe import probe
from presenter.media.spec import StimulusSpec, spec_from_foreign, spec_from_manifest
from protocol.errors import ProtocolError, StimulusFormatError
from protocol.stimulus import ForeignEntry, Layout, LayoutKind, ManifestEntry, read_catalog_entries, read_entry_manifest

__all__ = ["BrokenStimulus", "CatalogChanges", "CatalogRescan", "LoadOptions", "ServedCatalog", "ServedStimulus"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadOptions:
    """A `load` command's overrides of the manifest (None: keep the manifest's)."""

    layout: LayoutKind | None = None
    left_rows: str | None = None
    first_eye: str | None = None
    swap_eyes: bool | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class ServedStimulus:
    """One listed stimulus: its id, frames per eye, rate, and the media path(s) for events.tsv."""

    stimulus_id: str
    frames: int
    fps: float
    stim_file: str
    entry: ManifestEntry | ForeignEntry
    layout: LayoutKind = "separate"
    eye_size: tuple[int, int] | None = None
    files: tuple[
        tuple[str, int, int], ...
    ] = ()  # (path, bytes, mtime ns) of its manifest and media: a rescan sees edits

    @property
    def duration_s(self) -> float:
        return self.frames / self.fps


@dataclass(frozen=True, slots=True, kw_only=True)
class BrokenStimulus:
    """A listed stimulus that cannot be served: its id and why (the file, entry and key at fault)."""

    stimulus_id: str
    error: str


class ServedCatalog:
    """The stimuli of one catalog folder (see the module docstring)."""

    def __init__(
        self, folder: Path, items: dict[str, ServedStimulus], broken: dict[str, BrokenStimulus] | None = None
    ) -> None:
        self.folder = folder
        self._items = items
        self._broken = dict(broken or {})

    @classmethod
    def read(cls, folder: Path | str) -> ServedCatalog:
        """Read the catalog; StimulusError when the catalog file itself cannot be read."""
        folder = Path(folder)
        try:
            catalog, unreadable = read_catalog_entries(folder)
        except StimulusFormatError as exc:
            raise StimulusError(f"--catalog '{folder}': {exc}") from exc
        items: dict[str, ServedStimulus] = {}
        broken: dict[str, BrokenStimulus] = {}
        for bad in unreadable:
            if bad.id is None:  # no id to list it under: the log is the only place to say so
                log.warning("catalog '%s': stimulus #%d left out: %s", folder, bad.index, bad.error)
            else:
                broken[bad.id] = BrokenStimulus(stimulus_id=bad.id, error=bad.error)
        for entry in catalog.entries:
            try:
                items[entry.id] = _served(folder, entry)
            except (PresenterError, ProtocolError) as exc:
                broken[entry.id] = BrokenStimulus(stimulus_id=entry.id, error=str(exc))
        for item in broken.values():
            log.warning("catalog '%s': stimulus %r cannot be served: %s", folder, item.stimulus_id, item.error)
        log.info("catalog '%s': %d stimuli, %d that cannot be served", folder, len(items), len(broken))
        return cls(folder, items, broken)

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(self._items)

    def get(self, stimulus_id: str) -> ServedStimulus | None:
        """The stimulus, if the catalog lists it and it can be served."""
        return self._items.get(stimulus_id)

    def problem(self, stimulus_id: str) -> str | None:
        """Why a listed stimulus cannot be served (None: it can, or it is not listed)."""
        broken = self._broken.get(stimulus_id)
        return None if broken is None else broken.error

    def items(self) -> tuple[ServedStimulus, ...]:
        return tuple(self._items.values())

    @property
    def broken(self) -> tuple[BrokenStimulus, ...]:
        return tuple(self._broken.values())

    def listing(self, limit: int = 60) -> str:
        """The ids for messages: 'a, b, c' (cut after `limit` characters)."""
        text = ", ".join([*self._items, *self._broken]) or "none (the catalog is empty)"
        return text if len(text) <= limit else text[: limit - 3] + "..."

    def spec(self, stimulus_id: str, options: LoadOptions) -> StimulusSpec:
        """The stimulus to decode, with the load's overrides (reads the manifest: call it off the frame thread)."""
        item = self._items.get(stimulus_id)
        if item is None:
            raise StimulusError(f"stimulus {stimulus_id!r}: not in the catalog '{self.folder}'")
        entry = item.entry
        try:
            if isinstance(entry, ManifestEntry):
                manifest = read_entry_manifest(self.folder, entry)
                layout, swap = _overridden(manifest.layout, manifest.swap_eyes, options)
                manifest = dataclasses.replace(manifest, layout=layout, swap_eyes=swap)
                return spec_from_manifest(self.folder / entry.manifest, manifest)
            layout, swap = _overridden(entry.layout, entry.swap_eyes, options)
            return spec_from_foreign(self.folder, dataclasses.replace(entry, layout=layout, swap_eyes=swap))
        except ProtocolError as exc:
            raise StimulusError(f"stimulus {stimulus_id!r}: {exc}") from exc


def _overridden(layout: Layout, swap_eyes: bool, options: LoadOptions) -> tuple[Layout, bool]:
    if options.layout is not None:
        layout = Layout(kind=options.layout, left_rows=options.left_rows, first_eye=options.first_eye)  # type: ignore[arg-type]
    return layout, swap_eyes if options.swap_eyes is None else options.swap_eyes


def _served(folder: Path, entry: ManifestEntry | ForeignEntry) -> ServedStimulus:
    if isinstance(entry, ManifestEntry):
        spec = spec_from_manifest(folder / entry.manifest, read_entry_manifest(folder, entry))
    else:
        spec = spec_from_foreign(folder, entry)
    eye_size = spec.eye_size
    if spec.frame_count is None or spec.fps is None or eye_size is None:
        description = probe(spec).description
        frames, fps = description.frame_count, description.fps
        eye_size = (description.pixels.width, description.pixels.height)
    else:
        frames, fps = spec.frame_count, float(spec.fps)
    paths = [folder / entry.manifest] if isinstance(entry, ManifestEntry) else []
    paths += [source.path for source in spec.sources]
    return ServedStimulus(
        stimulus_id=entry.id, frames=frames, fps=fps, stim_file=_stim_file(folder, spec), entry=entry,
        layout=spec.layout.kind, eye_size=eye_size, files=file_stamps(paths),
    )  # fmt: skip


Stamp = tuple[tuple[str, int, int], ...]  # (path, bytes, mtime ns) per file


def file_stamps(paths: list[Path]) -> Stamp:
    """(path, bytes, modification ns) of each path that exists, in order, each once."""
    stamps = []
    for path in dict.fromkeys(str(p) for p in paths):
        try:
            stat = os.stat(path)
        except OSError:
            continue
        stamps.append((path, stat.st_size, stat.st_mtime_ns))
    return tuple(stamps)


@dataclass(frozen=True, slots=True, kw_only=True)
class CatalogChanges:
    """What a rescan changed: ids added, removed, whose entry changed, and that cannot be served now."""

    added: tuple[str, ...]
    removed: tuple[str, ...]
    changed: tuple[str, ...]
    broken: tuple[str, ...]

    @classmethod
    def between(cls, old: ServedCatalog, new: ServedCatalog) -> CatalogChanges:
        before = {item.stimulus_id: item for item in old.items()}
        after = {item.stimulus_id: item for item in new.items()}
        listed_before = {*before, *(item.stimulus_id for item in old.broken)}
        listed_after = {*after, *(item.stimulus_id for item in new.broken)}
        return cls(
            added=tuple(sorted(listed_after - listed_before)),
            removed=tuple(sorted(listed_before - listed_after)),
            changed=tuple(sorted(i for i in before.keys() & after.keys() if before[i] != after[i])),
            broken=tuple(sorted(item.stimulus_id for item in new.broken)),
        )

    def parts(self, max_bytes: int, max_items: int) -> tuple[CatalogChanges, ...]:
        """The same ids in parts whose lists take at most `max_bytes` of JSON (an id costs its length
        and 3: quotes and a comma) and `max_items` ids each; at least one part (empty when nothing
        changed). So a rescan's event is sent in as many events as it takes, never dropped."""
        parts: list[CatalogChanges] = []
        lists: dict[str, list[str]] = {"added": [], "removed": [], "changed": [], "broken": []}
        room = max_bytes
        for kind in lists:
            for stimulus_id in getattr(self, kind):
                cost = len(stimulus_id) + 3
                if room < cost or len(lists[kind]) == max_items:
                    parts.append(CatalogChanges(**{k: tuple(v) for k, v in lists.items()}))
                    lists = {k: [] for k in lists}
                    room = max_bytes
                lists[kind].append(stimulus_id)
                room -= cost
        parts.append(CatalogChanges(**{k: tuple(v) for k, v in lists.items()}))
        return tuple(parts)

    def summary(self) -> str:
        parts = [f"{len(ids)} {what} ({_ids(ids)})" for what, ids in
                 (("added", self.added), ("removed", self.removed), ("changed", self.changed),
                  ("that cannot be served", self.broken)) if ids]  # fmt: skip
        return ", ".join(parts) or "nothing changed"


def _ids(ids: tuple[str, ...], limit: int = 10) -> str:
    return ", ".join(ids[:limit]) + (f" and {len(ids) - limit} more" if len(ids) > limit else "")


class CatalogRescan:
    """Reading the catalog again off the frame thread: `start()` from anywhere, `take()` on the frame thread.

    With `watch_s` a thread looks at `catalog.toml` and at the manifests and media files of the catalog
    last read every `watch_s` seconds, and starts a rescan when any of them changed (`serve --watch`).
    """

    def __init__(self, catalog: ServedCatalog, *, watch_s: float | None = None) -> None:
        self.folder = catalog.folder
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="catalog-rescan")
        self._lock = threading.Lock()
        self._future: Future[tuple[ServedCatalog, tuple[Path, ...], Stamp]] | None = None
        self._rebased: Stamp | None = None  # the files' stamps as the catalog taken last read them
        self._watched = _watched(catalog)
        self._stop = threading.Event()
        self._watcher: threading.Thread | None = None
        if watch_s is not None:  # what the files are now, before the thread starts: a change right after counts
            start = self._stamp()
            self._watcher = threading.Thread(
                target=self._watch, args=(watch_s, start), name="catalog-watch", daemon=True
            )
            self._watcher.start()

    def start(self) -> bool:
        """Start reading the catalog again; False when a rescan runs already (it will be the one taken)."""
        with self._lock:
            if self._future is not None:
                return False
            self._future = self._pool.submit(self._read)
            return True

    def _read(self) -> tuple[ServedCatalog, tuple[Path, ...], Stamp]:
        """In the rescan thread: the catalog, the files it lists, and those files' stamps once read."""
        catalog = ServedCatalog.read(self.folder)
        watched = _watched(catalog)
        return catalog, watched, file_stamps([self.folder / "catalog.toml", *watched])

    def take(self) -> ServedCatalog | Exception | None:
        """The catalog read by a finished rescan (or why it failed), once; None while none has finished."""
        with self._lock:
            future = self._future
            if future is None or not future.done():
                return None
            self._future = None
        error = future.exception()
        if error is not None:
            return error if isinstance(error, Exception) else RuntimeError(str(error))
        catalog, watched, stamp = future.result()
        with self._lock:  # the watcher compares what it sees next against what this catalog read
            self._watched, self._rebased = watched, stamp
        return catalog

    def _stamp(self) -> Stamp:
        return file_stamps([self.folder / "catalog.toml", *self._watched])

    def _watch(self, period_s: float, last: Stamp) -> None:
        while not self._stop.wait(period_s):
            with self._lock:
                rebased, self._rebased = self._rebased, None
            last = last if rebased is None else rebased
            stamp = self._stamp()
            if stamp != last:
                last = stamp
                log.info("catalog '%s' changed on disk: reading it again", self.folder)
                self.start()

    def close(self) -> None:
        self._stop.set()
        if self._watcher is not None:
            self._watcher.join(timeout=5.0)
        self._pool.shutdown(wait=True, cancel_futures=True)


def _watched(catalog: ServedCatalog) -> tuple[Path, ...]:
    return tuple(Path(path) for item in catalog.items() for path, _, _ in item.files)


def _stim_file(folder: Path, spec: StimulusSpec) -> str:
    """The media path(s) relative to the catalog folder (BIDS `stim_file`), comma-separated when two."""
    paths = dict.fromkeys(source.path for source in spec.sources)
    shown = []
    for path in paths:
        try:
            shown.append(str(Path(path).resolve().relative_to(folder.resolve())))
        except ValueError:
            shown.append(str(path))
    return ",".join(shown)
