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
first removes such leftovers (`remove_stale_temps`): only files of that exact pattern (`temp_pattern`:
16 hex digits, not a staged name below, not a longer name's temporary file), for that target, not
written to for `STALE_AFTER_S` seconds, so a save in progress in another process (its
file is milliseconds old) is left alone. A leftover that cannot be removed is logged, never raised:
it must not stop the save.

Errors are `OSError` as the system raised them; `write_file` turns them into the caller's error class,
naming what was written and the file. `fsync_file` and `fsync_folder` are the two flushes, for writers that stage several files
and rename them together (`authoring.export.staging`). `replacing(path)` is the same save for a library
that writes a file itself (pynwb's NWB file, a matplotlib PNG): it hands out the temporary path and
renames it when the block ends.

Staged media take longer: `authoring catalog add` copies a movie and then decodes every frame before
its rename, a render encodes for minutes, and a batch's workers stage into one catalog at once. So
their names say their writer (`staged_name`: `.<name>.<pid>-<token>.tmp`, `.tmpdir` for an image
folder), and the next run of such a command removes those whose writer is gone:

    removed = remove_dead_staging(catalog)       # -> [Leftover(path, size_bytes, why)]
    print(describe_removed(catalog, removed))     # one line: how many, how big, which and why

A staged name whose pid is alive is left alone (a run in progress, in this or another process)
unless it is a day old (the pid was reused); one without a pid (an older version's) once it is an
hour old. The pid is this machine's: a catalog on a network folder written by two machines at once
could lose a staged file of the other's run whose pid is not alive here. `temp_target` names the file
any of these hidden temporary names is written for (the one-line refusal of a full disk says it).
"""

from __future__ import annotations

import glob
import logging
import os
import re
import secrets
import shutil
import stat
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "STAGED_OF_DEAD_PID_AFTER_S",
    "STAGED_WITHOUT_PID_AFTER_S",
    "STALE_AFTER_S",
    "Leftover",
    "describe_removed",
    "fsync_file",
    "fsync_folder",
    "remove_dead_staging",
    "remove_stale_temps",
    "replacing",
    "staged_name",
    "temp_path",
    "temp_pattern",
    "temp_target",
    "write_atomic",
    "write_file",
]

log = logging.getLogger(__name__)

STALE_AFTER_S = 60.0  # a save writes a small file in milliseconds: a temp file this old is a dead save's
_NEW_FILE_MODE = 0o666  # what open() asks for; the umask takes its share
_TRIES = 16  # fresh random names before giving up (each is 64 random bits: a clash is a broken RNG)
_TOKEN_HEX = 16  # the hex digits of a save's random token (secrets.token_hex(8))


def temp_pattern(target: Path) -> str:
    """The glob of the temporary files an atomic save of `target` makes, and of no other name:
    `.catalog.toml.` then `_TOKEN_HEX` lower-case hex digits then `.tmp`. Not a staged file of the same
    target (`staged_name`: `.<name>.<pid>-<token>.tmp`, which `remove_dead_staging` judges by its
    writer's pid), nor a save of a longer name (`.catalog.toml.<token>.tmp` is not `catalog`'s)."""
    return f".{glob.escape(target.name)}.{'[0-9a-f]' * _TOKEN_HEX}.tmp"


def temp_path(target: Path, token: str) -> Path:
    """The temporary path of a save of `target` named by `token` (`_TOKEN_HEX` lower-case hex digits,
    so that the path is one of `temp_pattern`'s files)."""
    if len(token) != _TOKEN_HEX or token.strip("0123456789abcdef"):
        raise ValueError(f"temporary file token {token!r}: expected {_TOKEN_HEX} lower-case hex digits")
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


@contextmanager
def replacing(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A fresh temporary path beside `path` (one of `temp_pattern`'s, created empty) for a library that
    writes a file itself (pynwb, matplotlib); when the block ends, the file is fsynced and renamed over
    `path` as `write_atomic` does (the old file's mode kept); if the block raises, it is removed and
    `path` is untouched.

        with replacing(out) as partial:
            figure.savefig(partial, format="png")
    """
    target = Path(path)
    remove_stale_temps(target)
    try:
        mode: int | None = stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mode = None
    fd, tmp = _create_temp(target)
    replaced = False
    try:
        try:
            if mode is not None:
                os.fchmod(fd, mode)
        finally:
            os.close(fd)
        yield tmp
        fsync_file(tmp)
        os.replace(tmp, target)
        replaced = True
    finally:
        if not replaced:
            tmp.unlink(missing_ok=True)
    fsync_folder(target.parent)


def _create_temp(target: Path) -> tuple[int, Path]:
    # O_EXCL with a fresh random name: two writers of one target never share a temporary file, and the
    # mode is the umask's (mkstemp would make it 0600, which a rename would carry onto the target).
    for _ in range(_TRIES):
        tmp = temp_path(target, secrets.token_hex(_TOKEN_HEX // 2))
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


# --- the staged files of `authoring.export.staging.Staging` (media, manifests, image folders) ---------

STAGED_OF_DEAD_PID_AFTER_S = 24 * 3600.0  # a live pid this old is another process's (the pid was reused)
STAGED_WITHOUT_PID_AFTER_S = 3600.0  # a staged name of an older version, which did not say its pid
_STAGED = re.compile(r"^\.(?P<target>.+)\.(?:(?P<pid>[0-9]{1,10})-)?[0-9a-f]{8}\.(?P<kind>tmp|tmpdir|old)$")
# a staged name, an atomic save's (`temp_path`: 16 hex digits) or an older version's (mkstemp's 8 characters)
_ANY_TEMP = re.compile(r"^\.(?P<target>.+)\.(?:[0-9]{1,10}-)?(?:[a-z0-9_]{8}|[0-9a-f]{16})\.(?:tmp|tmpdir)$")


@dataclass(frozen=True, slots=True, kw_only=True)
class Leftover:
    """A staged file or folder that a killed run left, once removed: where, how big, and why it was stale."""

    path: Path
    size_bytes: int
    why: str


def staged_name(target: Path, token: str, kind: str) -> Path:
    """The hidden name a staged `target` is written under: `.<name>.<pid>-<token>.<kind>` beside it,
    so that a later run can tell whether its writer is still alive."""
    return target.parent / f".{target.name}.{os.getpid()}-{token}.{kind}"


def temp_target(path: Path) -> Path | None:
    """The file a hidden temporary name (a staged file, an atomic save's) is written for; None if it is none."""
    match = _ANY_TEMP.match(path.name)
    return None if match is None else path.parent / match["target"]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def _size(path: Path) -> int:
    if path.is_symlink() or not path.is_dir():
        return path.lstat().st_size
    return sum(p.lstat().st_size for p in path.rglob("*") if not p.is_dir() or p.is_symlink())


def _staleness(path: Path, now: float, alive: Callable[[int], bool]) -> str | None:
    """Why the staged `path` is a dead run's (None: its writer may be alive, or it is none of ours)."""
    match = _STAGED.match(path.name)
    if match is None:
        return None
    if match["kind"] == "old":  # a folder moved aside for its replacement: garbage once that is in place
        return "a replaced folder's old copy" if (path.parent / match["target"]).exists() else None
    age_s = now - path.lstat().st_mtime
    if match["pid"] is None:
        return f"untouched for {age_s / 3600:.1f} h" if age_s >= STAGED_WITHOUT_PID_AFTER_S else None
    pid = int(match["pid"])
    if not alive(pid):
        return f"writer pid {pid} gone"
    return f"untouched for {age_s / 3600:.1f} h" if age_s >= STAGED_OF_DEAD_PID_AFTER_S else None


def remove_dead_staging(
    folder: Path, *, now: float | None = None, alive: Callable[[int], bool] = _pid_alive
) -> list[Leftover]:
    """Remove what killed runs staged in `folder` and never renamed (see `staged_name`): a staged file or
    folder whose writer's pid is gone (on this machine), or that is older than the bounds above. What
    cannot be removed is logged, never raised (a read-only catalog is the write's to refuse)."""
    now = time.time() if now is None else now
    removed: list[Leftover] = []
    try:
        names = sorted(p for p in folder.iterdir() if p.name.startswith("."))
    except OSError:  # no folder yet, or one this process cannot list: nothing of ours to clean
        return removed
    for path in names:
        try:
            why = _staleness(path, now, alive)
            if why is None:
                continue
            size = _size(path)
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
        except FileNotFoundError:  # its writer renamed or removed it meanwhile
            continue
        except OSError as exc:
            log.warning("'%s': a killed run's staged file could not be removed: %s", path, exc.strerror or exc)
            continue
        log.info("'%s': removed (%s)", path, why)
        removed.append(Leftover(path=path, size_bytes=size, why=why))
    return removed


def describe_removed(folder: Path, removed: Sequence[Leftover], *, names: int = 4) -> str:
    """One line for what `remove_dead_staging` removed (it names the first few)."""
    total = sum(item.size_bytes for item in removed)
    shown = ", ".join(f"{item.path.name} ({item.why})" for item in removed[:names])
    more = f" and {len(removed) - names} more" if len(removed) > names else ""
    plural = "" if len(removed) == 1 else "s"
    return (f"removed {len(removed)} temporary file{plural} that killed runs left in '{folder}' "
            f"({total / 1e6:.1f} MB): {shown}{more}")  # fmt: skip
