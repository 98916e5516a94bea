"""A batch worker lives only as long as the batch that started it, and never commits for a dead one.

A worker process of the local pool calls `bind_to_parent(pid)` first (the pool's initializer): on
Linux the kernel sends it SIGKILL when its parent dies (`prctl(PR_SET_PDEATHSIG)`, set through
ctypes), and on every system a watchdog thread checks `os.getppid()` every `WATCH_S` seconds and ends
the worker when the parent has gone. So SIGKILL or SIGTERM to `authoring batch` ends its workers too
(and with them the pool's resource tracker, which exits when the last holder of its pipe has gone).

Between a worker's last check and its death a variant may be finished: `check_parent(pid)` is called
by the worker right before it renames a rendered stimulus into the catalog folder and refuses the
commit when the batch has gone. In a dask.distributed worker the batch is no parent process: there the
check asks whether the task is still wanted (a client that died or disconnected has its tasks
cancelled by the scheduler), so a cluster's worker does not commit for a batch that has gone either.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import signal
import sys
import threading

from authoring.errors import BatchError

__all__ = ["EXIT_ORPHANED", "WATCH_S", "bind_to_parent", "check_parent", "parent_alive"]

log = logging.getLogger(__name__)

PR_SET_PDEATHSIG = 1  # <sys/prctl.h>
WATCH_S = 0.5  # how often the watchdog looks for the parent: the longest an orphan outlives it
EXIT_ORPHANED = 3  # a worker's exit status when its parent has gone


def _parent_death_signal(signum: int) -> bool:
    """Ask the kernel for `signum` when the parent dies (Linux only); False where it cannot be had."""
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signum, 0, 0, 0) != 0:
        log.warning("prctl(PR_SET_PDEATHSIG) refused (%s): the watchdog alone ends this worker with its parent",
                    os.strerror(ctypes.get_errno()))  # fmt: skip
        return False
    return True


def _watch(parent_pid: int, stop: threading.Event) -> None:
    while not stop.wait(WATCH_S):
        if os.getppid() != parent_pid:
            os._exit(EXIT_ORPHANED)  # nothing of the batch is left to report to: no cleanup can matter


def bind_to_parent(parent_pid: int) -> threading.Event:
    """In a worker process, first thing: end it when `parent_pid` dies. Returns the event that stops
    its watchdog (for tests; a worker never stops it)."""
    _parent_death_signal(signal.SIGKILL)
    if os.getppid() != parent_pid:  # it died before the signal was asked for
        os._exit(EXIT_ORPHANED)
    stop = threading.Event()
    threading.Thread(target=_watch, args=(parent_pid, stop), name="parent-watchdog", daemon=True).start()
    return stop


def _dask_task_cancelled() -> bool | None:
    """In a dask.distributed worker: whether the running task is no longer wanted; None elsewhere."""
    distributed = sys.modules.get("distributed")
    if distributed is None:
        return None
    try:
        worker = distributed.get_worker()
        key = worker.get_current_task()
    except ValueError:  # not in a worker's task
        return None
    task = worker.state.tasks.get(key)
    return task is None or task.state in ("cancelled", "released", "forgotten")


def parent_alive(parent_pid: int) -> bool:
    """Whether the batch of `parent_pid` still waits for this worker's variants."""
    cancelled = _dask_task_cancelled()
    if cancelled is not None:
        return not cancelled
    return os.getpid() == parent_pid or os.getppid() == parent_pid  # a thread of the batch, or its pool's worker


def check_parent(parent_pid: int) -> None:
    """Refuse a commit for a batch that has gone (see the module docstring)."""
    if not parent_alive(parent_pid):
        raise BatchError(f"the batch (process {parent_pid}) has gone: the rendered variant is not put into the "
                         "catalog; run the batch again to render it")  # fmt: skip
