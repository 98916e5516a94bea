"""Giving back to the system the memory a huge request took, once it is freed.

ZeroMQ holds a whole multipart message before handing it over, and has no limit on the number of its
frames (only on each frame's size): a request of 500 frames of 1 MB is half a gigabyte in ZeroMQ's
I/O thread until the transport has received and refused it. glibc keeps memory freed that way for
reuse instead of returning it (its mmap threshold grows after such frees), so without help the
presenter would stay that large for the rest of the session.

    trimmer = Trimmer()
    trimmer.after(received_bytes)     # from the frame thread: never blocks, never trims in this thread

After a message of at least `TRIM_AFTER_BYTES`, a short-lived thread calls glibc's `malloc_trim(0)`
(about 30 ms for half a gigabyte), so the frame thread never waits for it; at most one trim runs at a
time. `soon()` asks for the same without a size (the transport calls it when connections have gone,
whose queues and half-received frames ZeroMQ has just freed). Where the C library has no
`malloc_trim` (not glibc), nothing happens.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import threading
from collections.abc import Callable

__all__ = ["TRIM_AFTER_BYTES", "Trimmer", "malloc_trim"]

log = logging.getLogger(__name__)

TRIM_AFTER_BYTES = 16 << 20  # a request this large (all its frames) is trimmed after


def _load_malloc_trim() -> Callable[[int], int] | None:
    name = ctypes.util.find_library("c")
    try:
        function = ctypes.CDLL(name).malloc_trim
    except (OSError, AttributeError, TypeError):  # not glibc, or no C library to load
        return None
    function.argtypes = [ctypes.c_size_t]
    function.restype = ctypes.c_int
    return function


malloc_trim = _load_malloc_trim()


class Trimmer:
    """Trims freed memory in a thread of its own after huge requests (see the module docstring)."""

    def __init__(self, trim: Callable[[int], int] | None = malloc_trim) -> None:
        self._trim = trim
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._running = False
        self._again = False  # a huge request came: (another) trim is due
        self.trims = 0

    def after(self, received_bytes: int) -> None:
        """A request of `received_bytes` was received and let go: trim if it was huge."""
        if received_bytes >= TRIM_AFTER_BYTES:
            self.soon()

    def soon(self) -> None:
        """Trim in the trimming thread (after a huge request, or once peers that held memory have gone)."""
        if self._trim is None:
            return
        with self._lock:
            self._again = True
            if self._running:
                return  # the running thread trims once more before it ends
            self._running = True
        self._thread = threading.Thread(target=self._run, args=(self._trim,), name="malloc-trim", daemon=True)
        self._thread.start()

    def join(self) -> None:
        """Wait for a running trim (tests, and closing)."""
        if self._thread is not None:
            self._thread.join()

    def _run(self, trim: Callable[[int], int]) -> None:
        while True:
            with self._lock:
                if not self._again:
                    self._running = False
                    break
                self._again = False
            trim(0)
            self.trims += 1
        log.debug("freed memory given back to the system after a huge request (%d trims)", self.trims)
