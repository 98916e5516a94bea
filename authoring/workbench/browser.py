"""The in-window file browser's listing: a folder's sub-folders and the files a kind of file can be.

`portable_file_dialogs` (imgui-bundle's) runs zenity or kdialog as a separate program: on a machine
without them (a lab's acquisition PC, a headless test) it cannot open, so the workbench lists
folders itself. `list_folder` gives a folder's visible sub-folders and the files whose suffix the
kind takes (`SUFFIXES`), sorted, at most `MAX_ENTRIES` of them (the rest counted, not listed).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

__all__ = ["MAX_ENTRIES", "SUFFIXES", "FileKind", "Listing", "list_folder"]

FileKind = Literal["movie", "model", "object"]
SUFFIXES: dict[FileKind, tuple[str, ...]] = {
    "movie": (".mkv", ".mp4", ".mov", ".avi", ".webm", ".stim.toml"),  # a movie file, or a manifest
    "model": (".glb", ".gltf", ".wrl"),
    "object": (".json",),
}
MAX_ENTRIES = 2000


@dataclass(frozen=True, slots=True, kw_only=True)
class Listing:
    """What a folder holds for one kind of file; `error` says why it could not be read."""

    folder: Path
    folders: tuple[str, ...] = ()
    files: tuple[str, ...] = ()
    left_out: int = 0
    error: str | None = None


def list_folder(folder: str | os.PathLike[str], kind: FileKind) -> Listing:
    """The folder's sub-folders and its files of `kind` (hidden ones left out), each sorted."""
    where = Path(folder)
    try:
        entries = sorted(os.scandir(where), key=lambda e: e.name.lower())
    except OSError as exc:
        return Listing(folder=where, error=f"{where}: {exc.strerror or exc}")
    folders, files = [], []
    for entry in entries:
        if entry.name.startswith("."):
            continue
        try:
            if entry.is_dir():
                folders.append(entry.name)
            elif entry.name.lower().endswith(SUFFIXES[kind]):
                files.append(entry.name)
        except OSError:
            continue
    shown = folders[:MAX_ENTRIES] + files[: max(0, MAX_ENTRIES - len(folders))]
    return Listing(folder=where, folders=tuple(folders[:MAX_ENTRIES]), files=tuple(shown[len(folders[:MAX_ENTRIES]):]),
                   left_out=len(folders) + len(files) - len(shown))  # fmt: skip
