"""Temporary files that a killed atomic save left behind, and their removal on the next save.

An atomic save writes `.<name>.<random>.tmp` beside its target, fsyncs it and renames it over the
target (`protocol.toml_write.write_toml_atomic`); a save killed before the rename leaves that
file forever. The next save of the same target removes such leftovers first:

    remove_stale_temps(folder / "catalog.toml")      # -> the paths removed

Only files of that exact pattern, for that target, that have not been written to for `STALE_AFTER_S`
seconds are removed: a save in progress in another process (its file is milliseconds old) is left
alone. A leftover that cannot be removed is logged, never raised: it must not stop the save.

Staged media take longer: `authoring catalog add` copies a movie and then decodes every frame before
its rename, a render encodes for minutes, and a batch's workers stage into one catalog at once. So
their names say their writer (`staged_name`: `.<name>.<pid>-<token>.tmp`, `.tmpdir` for an image
folder), and the next run of such a command removes those whose writer is gone:

    removed = remove_dead_staging(catalog)       # -> [Leftover(path, size_bytes, why)]
    print(describe_removed(catalog, removed))     # one line: how many, how big, which and why

A staged name whose pid is alive is left alone (a run in progress, in this or another process)
unless it is a day old (the pid was reused); one without a pid (an older version's) once it is an
hour old. The pid is this machine's: a catalog on a network folder written by two machines at once
could lose a staged file of the other's run whose pid is not alive here.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "STAGED_OF_DEAD_PID_AFTER_S",
    "STAGED_WITHOUT_PID_AFTER_S",
    "STALE_AFTER_S",
    "Leftover",
    "describe_removed",
    "remove_dead_staging",
    "remove_stale_temps",
    "staged_name",
    "temp_pattern",
    "temp_target",
]

log = logging.getLogger(__name__)

STALE_AFTER_S = 60.0  # a save writes a small file in milliseconds: a temp file this old is a dead save's


def temp_pattern(target: Path) -> str:
    """The glob of the temporary files an atomic save of `target` makes (`.catalog.toml.*.tmp`)."""
    return f".{target.name}.*.tmp"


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
_ANY_TEMP = re.compile(r"^\.(?P<target>.+)\.(?:[0-9]{1,10}-)?[a-z0-9_]{8}\.(?:tmp|tmpdir)$")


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
