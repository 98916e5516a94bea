"""The one way this repository replaces a file: durably, atomically, keeping its mode.

    write_atomic(folder / "catalog.toml", text)       # str (UTF-8, "\\n" line ends) or bytes

A reader sees the old file or the new one, never half of one, and after a crash the disk holds one of
the two as well: the payload goes to a temporary file `.<name>.<random>.tmp` beside the target (same
folder, so the rename never crosses a file system), which is flushed and fsynced, renamed over the
target with `os.replace`, and the folder is fsynced so that the rename itself is on disk. The temporary
file is made with mode 0666 less the umask, like any `open()`; when it replaces a file, that file's mode
is kept. When the write fails (the payload raises, the disk is full), the temporary file is removed and
the target is untouched.

A writer killed before its rename leaves its temporary file behind; every save of the same target
first removes such leftovers (`remove_stale_temps`): only files of that exact pattern, for that
target, not written to for `STALE_AFTER_S` seconds, so a save in progress in another process (its
file is milliseconds old) is left alone. A leftover that cannot be removed is logged, never raised:
it must not stop the save.

Errors are `OSError` as the system raised them; `write_file` turns them into the caller's error class,
naming what was written and the file. `fsync_file` and `fsync_folder` are the two flushes, for writers that stage several files
and rename them together (`authoring.export.staging`).
"""

from __future__ import annotations

import glob
import logging
import os
import secrets
import stat
import time
from collections.abc import Callable
from pathlib import Path

__all__ = [
    "STALE_AFTER_S",
    "fsync_file",
    "fsync_folder",
    "remove_stale_temps",
    "temp_path",
    "temp_pattern",
    "write_atomic",
    "write_file",
]

log = logging.getLogger(__name__)

STALE_AFTER_S = 60.0  # a save writes a small file in milliseconds: a temp file this old is a dead save's
_NEW_FILE_MODE = 0o666  # what open() asks for; the umask takes its share
_TRIES = 16  # fresh random names before giving up (each is 64 random bits: a clash is a broken RNG)


def temp_pattern(target: Path) -> str:
    """The glob of the temporary files an atomic save of `target` makes (`.catalog.toml.*.tmp`)."""
    return f".{glob.escape(target.name)}.*.tmp"


def temp_path(target: Path, token: str) -> Path:
    """The temporary path of a save of `target` named by `token` (one of `temp_pattern`'s files)."""
    return target.parent / f".{target.name}.{token}.tmp"


def write_atomic(path: str | os.PathLike[str], payload: str | bytes) -> None:
    """Replace `path` with `payload` (text is written as UTF-8 with "\\n" line ends) atomically and durably."""
    target = Path(path)
    folder = target.parent
    remove_stale_temps(target)
    data = payload.encode("utf-8") if isinstance(payload, str) else payload
    try:
        mode: int | None = stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mode = None
    fd, tmp = _create_temp(target)
    replaced = False
    try:
        if mode is not None:
            os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
        replaced = True
    finally:
        if not replaced:
            tmp.unlink(missing_ok=True)
    fsync_folder(folder)


def write_file(
    path: str | os.PathLike[str], payload: str | bytes, what: str, *, error: Callable[[str], Exception]
) -> None:
    """`write_atomic`, a failure being `error("writing <what> '<path>': <reason>")`."""
    try:
        write_atomic(path, payload)
    except OSError as exc:
        raise error(f"writing {what} '{path}': {exc.strerror or exc}") from exc


def _create_temp(target: Path) -> tuple[int, Path]:
    # O_EXCL with a fresh random name: two writers of one target never share a temporary file, and the
    # mode is the umask's (mkstemp would make it 0600, which a rename would carry onto the target).
    for _ in range(_TRIES):
        tmp = temp_path(target, secrets.token_hex(8))
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, _NEW_FILE_MODE), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"'{target}': no free temporary name after {_TRIES} tries")


def fsync_file(path: Path) -> None:
    """Flush `path`'s contents to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_folder(folder: Path) -> None:
    """Flush `folder`'s entries (a rename into it) to disk; where a platform cannot open a folder, nothing."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def remove_stale_temps(target: Path, *, older_than_s: float = STALE_AFTER_S, now: float | None = None) -> list[Path]:
    """Remove the temporary files of killed saves of `target`; returns the paths removed."""
    folder = target.parent
    if not folder.is_dir():
        return []
    now = time.time() if now is None else now
    removed = []
    for path in sorted(folder.glob(temp_pattern(target))):
        try:
            if not path.is_file() or now - path.stat().st_mtime < older_than_s:
                continue
            path.unlink()
        except FileNotFoundError:  # another save removed or renamed it meanwhile
            continue
        except OSError as exc:
            log.warning("'%s': a killed save's temporary file could not be removed: %s", path, exc)
            continue
        log.info("'%s': removed the temporary file of a killed save", path)
        removed.append(path)
    return removed
