"""Texture memory of a software rasteriser: mapped in one call per texture array, not a fault per page.

llvmpipe keeps texture arrays in process memory: it mallocs each array on the thread that makes it and
clears it there, so every 4 KiB page of a new array costs a page fault (on the development VM 0.6 to
1 ms per MB, about half the CPU that decoding the frames that fill it costs). `Prefault` has the
kernel map the memory an array is about to take in one `madvise(MADV_POPULATE_WRITE)` (Linux 5.14+),
which skips the fault per page (0.35 to 0.6 ms per MB there):

    prefault = Prefault.for_context(ctx)    # None unless llvmpipe or softpipe, glibc and Linux >= 5.14
    prefault.before_allocating(nbytes)      # on the thread that makes the arrays, just before

It mallocs blocks of `nbytes` in all, populates them and frees them; glibc then hands that memory to
the driver's next allocations. That holds because glibc's mmap threshold is set to its ceiling (32
MiB), so that blocks and arrays below it come from the thread's heap, and its trim threshold to 64
MiB, so that a freed block stays there until the arrays take it: the values glibc's own dynamic
thresholds reach after the first free of a large array (which a preload's chunks of ~8 MB reach
anyway), set at once, once per process, on the first use. Unloaded stimuli still go back to the
system: glibc trims a heap whose free top passes 64 MiB.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import threading
from typing import Any

__all__ = ["Prefault"]

log = logging.getLogger(__name__)

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD_BYTES = 32 << 20  # glibc's ceiling for its dynamic mmap threshold (64-bit)
_TRIM_THRESHOLD_BYTES = 2 * _MMAP_THRESHOLD_BYTES  # what glibc's dynamic rule pairs with it
_BLOCK_BYTES = 16 << 20  # below the mmap threshold: blocks come from the heap
_MADV_POPULATE_WRITE = 23
_PAGE = 4096
_SOFTWARE_RENDERERS = ("llvmpipe", "softpipe")

_setup_lock = threading.Lock()
_thresholds_set = False


def _load_libc() -> Any | None:
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        functions = (libc.malloc, libc.free, libc.madvise, libc.mallopt)
    except (OSError, AttributeError, TypeError):  # not glibc, or no C library to load
        return None
    malloc, free, madvise, mallopt = functions
    malloc.argtypes, malloc.restype = [ctypes.c_size_t], ctypes.c_void_p
    free.argtypes, free.restype = [ctypes.c_void_p], None
    madvise.argtypes, madvise.restype = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int], ctypes.c_int
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return libc


class Prefault:
    """Maps fresh heap memory for the texture arrays the calling thread makes next (module docstring)."""

    def __init__(self, libc: Any) -> None:
        self._libc = libc

    @classmethod
    def for_context(cls, ctx: Any) -> Prefault | None:
        """A `Prefault` where textures live in process memory and the C library and kernel allow it."""
        renderer = str(ctx.info.get("GL_RENDERER", "")).lower()
        if not any(name in renderer for name in _SOFTWARE_RENDERERS):
            return None
        libc = _load_libc()
        if libc is None or not _set_thresholds(libc):
            return None
        prefault = cls(libc)
        if not prefault._populate(_PAGE):  # EINVAL before Linux 5.14
            log.debug("madvise(MADV_POPULATE_WRITE) refused (errno %d): page faults as usual", ctypes.get_errno())
            return None
        return prefault

    def before_allocating(self, nbytes: int) -> None:
        """Map `nbytes` of the heap that the calling thread's next allocations will take."""
        blocks: list[int] = []
        try:
            for _ in range(-(-nbytes // _BLOCK_BYTES)):
                size = min(_BLOCK_BYTES, nbytes - len(blocks) * _BLOCK_BYTES)
                if not self._populate(size, keep=blocks):
                    break
        finally:
            for block in blocks:
                self._libc.free(block)

    def _populate(self, size: int, keep: list[int] | None = None) -> bool:
        """malloc `size` bytes and map their pages; the block is freed unless `keep` takes it."""
        block = self._libc.malloc(size + _PAGE)
        if not block:
            return False
        start = -(-block // _PAGE) * _PAGE
        populated = int(self._libc.madvise(start, size // _PAGE * _PAGE or _PAGE, _MADV_POPULATE_WRITE)) == 0
        if keep is None:
            self._libc.free(block)
        else:
            keep.append(block)
        return populated


def _set_thresholds(libc: Any) -> bool:
    global _thresholds_set
    with _setup_lock:
        if not _thresholds_set:
            _thresholds_set = bool(libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES)) and bool(
                libc.mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_BYTES)
            )
        return bool(_thresholds_set)
