"""A file of whole rows that outlives a full or vanished disk: what the session log writes through.

    rows = RowFile.create(Path("logs/ses-x_flips.tsv"), header=b"trial_id\\tposition\\n")   # OSError: none left
    rows.add(b"a\\t0\\na\\t1\\n", count=2)   # kept in memory in order; False (and counted lost) past the bound
    flushed = rows.flush()                  # written at the end of the last whole row, fsynced
    flushed.error                           # None, or why rows still wait (a full disk, a folder gone)
    rows.close()                            # a last try; what still waits is counted lost

Rows are never half written: each chunk (a row, or a trial's flips) goes to the file at the offset
after the last whole row (`pwrite`), and a write the disk cuts short is truncated back to that offset,
so the file always ends with a whole row. What the disk refuses waits in memory, at most
`max_waiting_bytes`, and goes out, in order and ahead of anything newer, at the next `flush` that the
disk takes; a chunk that would pass the bound is dropped and counted (`lost_rows`).

A file deleted while it is written (its folder removed, or moved away) is noticed at the next
`flush`: the folder and the file are made again at the same path, with everything written so far
(read back from the open descriptor, which keeps the deleted file's data), and `Flushed.recreated`
says so. Until that succeeds, rows wait as they do for a full disk.

The system calls go through a `Disk`, so tests can hand in one that fills up (`FillingDisk` in the
tests) instead of mounting a small file system.
"""

from __future__ import annotations

import errno
import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path

__all__ = ["MAX_WAITING_BYTES", "Disk", "Flushed", "RowFile"]

MAX_WAITING_BYTES = 32 << 20  # per file: about 400,000 flips (a 60 Hz session's 2 hours) or 150,000 trials
_COPY_BYTES = 1 << 20  # read back per call when a deleted file is made again
_NEW_FILE = os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)


class Disk:
    """The calls a RowFile makes on its descriptor (a test swaps in one that fails)."""

    def write(self, fd: int, data: memoryview, offset: int) -> int:
        return os.pwrite(fd, data, offset)

    def truncate(self, fd: int, size: int) -> None:
        os.ftruncate(fd, size)

    def sync(self, fd: int) -> None:
        os.fsync(fd)


SYSTEM_DISK = Disk()


@dataclass(slots=True)
class _Chunk:
    data: bytes
    rows: int
    delayed: bool = False  # a flush failed while it waited


@dataclass(frozen=True, slots=True, kw_only=True)
class Flushed:
    """What one `flush` did: rows written (of them `late`: ones a failed flush had left waiting), the
    error that stopped it (None: nothing waits), and whether the file had to be made again."""

    written: int = 0
    late: int = 0
    waiting: int = 0
    error: OSError | None = None
    recreated: bool = False


class RowFile:
    """One file of rows (see the module docstring); each RowFile is used by one thread."""

    def __init__(self, path: Path, fd: int, *, size: int, disk: Disk, max_waiting_bytes: int) -> None:
        self.path = path
        self._fd = fd
        self._inode = os.fstat(fd).st_ino
        self.size = size  # bytes of whole rows in the file
        self._disk = disk
        self.max_waiting_bytes = max_waiting_bytes
        self._waiting: deque[_Chunk] = deque()
        self._waiting_bytes = 0
        self.lost_rows = 0
        self.closed = False

    @classmethod
    def create(
        cls, path: Path, *, header: bytes, disk: Disk = SYSTEM_DISK, max_waiting_bytes: int = MAX_WAITING_BYTES
    ) -> RowFile:
        """A new file at `path` (FileExistsError if there is one) holding `header`, fsynced; on any
        OSError nothing is left at `path`."""
        fd = os.open(path, _NEW_FILE, 0o644)
        try:
            _write_whole(disk, fd, header, 0)
            disk.sync(fd)
        except OSError:
            os.close(fd)
            path.unlink(missing_ok=True)
            raise
        return cls(path, fd, size=len(header), disk=disk, max_waiting_bytes=max_waiting_bytes)

    @property
    def waiting_rows(self) -> int:
        """Rows kept in memory that are not in the file yet."""
        return sum(chunk.rows for chunk in self._waiting)

    def add(self, data: bytes, *, count: int) -> bool:
        """Queue `count` whole rows (`data` ends with a line break) behind the waiting ones; False, and
        the rows counted lost, when they would pass `max_waiting_bytes`."""
        if self._waiting and self._waiting_bytes + len(data) > self.max_waiting_bytes:
            self.lost_rows += count
            return False
        self._waiting.append(_Chunk(data, count))
        self._waiting_bytes += len(data)
        return True

    def flush(self) -> Flushed:
        """Write what waits, oldest first, and fsync; stops at the first chunk the disk refuses."""
        recreated = False
        written = late = 0
        try:
            if not self._present():
                self._recreate()
                recreated = True
            while self._waiting:
                chunk = self._waiting[0]
                _write_whole(self._disk, self._fd, chunk.data, self.size)
                self.size += len(chunk.data)
                self._waiting.popleft()
                self._waiting_bytes -= len(chunk.data)
                written += chunk.rows
                late += chunk.rows if chunk.delayed else 0
            if written or recreated:
                self._disk.sync(self._fd)
        except OSError as exc:
            for chunk in self._waiting:
                chunk.delayed = True
            return Flushed(written=written, late=late, waiting=self.waiting_rows, error=exc, recreated=recreated)
        return Flushed(written=written, late=late, recreated=recreated)

    def close(self) -> Flushed:
        """A last `flush`, then the file closed (idempotent); what still waits is counted lost."""
        if self.closed:
            return Flushed()
        flushed = self.flush()
        self.lost_rows += self.waiting_rows
        self._waiting.clear()
        self._waiting_bytes = 0
        self.closed = True
        try:
            self._disk.truncate(self._fd, self.size)  # a tail a failed truncate left (pwrite overwrites it)
        except OSError:
            pass  # the tail is past the last whole row; a reader drops it (presenter.service.report)
        os.close(self._fd)
        return flushed

    def _present(self) -> bool:
        """The file at `path` is still the one written (not deleted, nor moved away)."""
        try:
            return os.stat(self.path).st_ino == self._inode
        except FileNotFoundError:
            return False

    def _recreate(self) -> None:
        """The folder and the file made again at `path`, with the rows written so far."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, _NEW_FILE, 0o644)
        try:
            offset = 0
            while offset < self.size:
                data = os.pread(self._fd, min(_COPY_BYTES, self.size - offset), offset)
                if not data:
                    raise OSError(errno.EIO, f"'{self.path}': the deleted file's data ends at byte {offset}")
                _write_whole(self._disk, fd, data, offset)
                offset += len(data)
        except OSError:
            os.close(fd)
            self.path.unlink(missing_ok=True)
            raise
        os.close(self._fd)
        self._fd, self._inode = fd, os.fstat(fd).st_ino


def _write_whole(disk: Disk, fd: int, data: bytes, offset: int) -> None:
    """`data` at `offset`, all of it, or the file truncated back to `offset` and the error raised."""
    view = memoryview(data)
    done = 0
    try:
        while done < len(view):
            count = disk.write(fd, view[done:], offset + done)
            if count <= 0:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            done += count
    except OSError:
        if done:
            try:
                disk.truncate(fd, offset)
            except OSError:
                pass  # the next write at `offset` overwrites the cut-off part
        raise
