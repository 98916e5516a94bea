"""All-or-nothing writes of several files and folders: stage under temporary names, then rename.

A `Staging` hands out temporary paths next to their targets (hidden names in the same folder, so the
final rename never crosses a file system). `commit()` renames every staged path onto its target; if
the block is left without a commit (an exception, a frame iterator that raised midway), every
temporary is removed and no target is touched, so a failure never leaves a half-written stimulus.

A run killed outright (SIGKILL, a power cut) removes nothing: the temporary names say their writer's
pid (`protocol.tempfiles.staged_name`), and `sweep(folder)`, which `catalog add` and `render`
call before they stage into a catalog, removes those of writers that are gone.
"""

from __future__ import annotations

import errno
import logging
import os
import secrets
import shutil
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

from authoring.export.errors import ExportError
from protocol.tempfiles import describe_removed, remove_dead_staging, staged_name

__all__ = ["Staging", "sweep"]

log = logging.getLogger(__name__)


def sweep(folder: Path) -> str | None:
    """Remove what killed runs staged in `folder` (`protocol.tempfiles.remove_dead_staging`); one line
    saying what went, or None when nothing did."""
    removed = remove_dead_staging(folder)
    return describe_removed(folder, removed) if removed else None


class Staging:
    """Context manager: `file(target)` / `folder(target)` give temporary paths; `commit()` publishes them."""

    def __init__(
        self,
        *,
        overwrite: bool,
        before_commit: Callable[[], None] | None = None,
        replaceable: frozenset[Path] = frozenset(),
    ) -> None:
        self._overwrite = overwrite
        self._replaceable = replaceable  # targets replaced even without `overwrite` (a killed run's leftovers)
        self._before_commit = before_commit  # may raise to refuse the commit (a batch worker whose batch has gone)
        self._token = secrets.token_hex(4)
        self._staged: list[tuple[Path, Path, bool]] = []  # (temporary, target, is_folder)
        self._committed = False

    def _temporary(self, target: Path, suffix: str) -> Path:
        if target.exists() and not self._overwrite and target not in self._replaceable:
            raise ExportError(f"'{target}' exists: replace it with --overwrite (overwrite=True from Python)")
        if any(staged_target == target for _, staged_target, _ in self._staged):
            raise ExportError(f"'{target}' is staged twice")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise ExportError(f"'{target.parent}' is a file: expected a folder (or a path to create one at)") from None
        except OSError as exc:
            raise ExportError(f"cannot create the folder '{target.parent}': {exc.strerror or exc}") from None
        return staged_name(target, self._token, suffix)

    def file(self, target: Path) -> Path:
        """A temporary file path (not created) that `commit()` renames onto `target`."""
        temporary = self._temporary(target, "tmp")
        self._staged.append((temporary, target, False))
        return temporary

    def folder(self, target: Path) -> Path:
        """A temporary folder (created, empty) that `commit()` puts in place of `target`."""
        temporary = self._temporary(target, "tmpdir")
        temporary.mkdir()
        self._staged.append((temporary, target, True))
        return temporary

    def commit(self) -> None:
        """Flush every staged file to disk, then rename each onto its target (unless `before_commit` raises)."""
        if self._before_commit is not None:
            self._before_commit()
        for temporary, _, is_folder in self._staged:
            for path in sorted(temporary.iterdir()) if is_folder else [temporary]:
                _fsync(path)
        for temporary, target, is_folder in self._staged:
            if is_folder:
                _replace_folder(temporary, target, self._token)
            else:
                os.replace(temporary, target)
        self._committed = True

    def discard(self) -> None:
        for temporary, _, is_folder in self._staged:
            try:
                if is_folder:
                    shutil.rmtree(temporary)
                else:
                    temporary.unlink()
            except OSError as exc:  # never made (a read-only or full disk refused it), or cannot go
                if exc.errno not in (errno.ENOENT, errno.EROFS):
                    log.warning("'%s': a staged file could not be removed: %s", temporary, exc.strerror or exc)
        self._staged.clear()

    def __enter__(self) -> Staging:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if not self._committed:
            self.discard()


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _replace_folder(temporary: Path, target: Path, token: str) -> None:
    # os.replace cannot put a folder over a non-empty folder: move the old one aside first.
    if not target.exists():
        os.replace(temporary, target)
        return
    if not target.is_dir():
        raise ExportError(f"'{target}' exists and is not a folder: cannot replace it with an image folder")
    old = staged_name(target, token, "old")
    os.replace(target, old)
    os.replace(temporary, target)
    shutil.rmtree(old)
