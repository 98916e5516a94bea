"""Real-time scheduling for the frame thread (`presenter serve --priority realtime`), Linux only.

On a busy machine a frame thread at normal priority wakes up late and misses vsyncs. With
`realtime` the loop thread alone asks for SCHED_FIFO (as Psychtoolbox's Priority() does): it then
runs as soon as its wait ends. Threads it creates afterwards inherit the policy, so the loader's
worker threads drop back to normal scheduling when they start (`normal_priority`), and with them
the decoder threads they start; the log writer's thread exists already and stays at normal priority.
The GL driver's drawing threads exist already too, and draw the images the frame thread shows: where
the driver is Mesa's software renderer (llvmpipe, whose threads are named `llvmpipe-N`; a GPU has no
such threads) they get SCHED_FIFO one step below the frame thread, so a decoder cannot hold a
standby image back past its vsync and the frame thread still runs first.
Needs CAP_SYS_NICE or an rtprio limit (`ulimit -r`); without it the request is refused clearly.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from presenter.service.errors import ServiceError

__all__ = ["REALTIME_PRIORITY", "drawing_threads", "normal_priority", "realtime_priority"]

log = logging.getLogger(__name__)

REALTIME_PRIORITY = 50  # SCHED_FIFO 1..99: above ordinary work, below the kernel's own threads
DRAWING_THREAD_PREFIX = "llvmpipe-"  # Mesa's software renderer names its drawing threads so


def realtime_priority(priority: int = REALTIME_PRIORITY) -> None:
    """Put the calling thread on SCHED_FIFO at `priority`, and the GL driver's drawing threads one
    below it; ServiceError naming why when refused."""
    if not hasattr(os, "sched_setscheduler"):
        raise ServiceError("--priority realtime: this platform has no SCHED_FIFO (Linux only)")
    _fifo(0, priority)
    log.info("frame thread on SCHED_FIFO priority %d", priority)
    drawing, below = drawing_threads(), max(1, priority - 1)
    for tid in drawing:
        _fifo(tid, below)
    if drawing:
        log.info("%d GL drawing thread(s) (llvmpipe) on SCHED_FIFO priority %d", len(drawing), below)


def drawing_threads() -> list[int]:
    """The ids of this process' threads that the GL driver draws on (llvmpipe's); none on a GPU."""
    found = []
    for task in Path("/proc/self/task").glob("*"):
        try:
            name = (task / "comm").read_text(encoding="utf-8", errors="replace").strip()
        except OSError:  # the thread ended while it was listed
            continue
        if name.startswith(DRAWING_THREAD_PREFIX) and task.name.isdigit():
            found.append(int(task.name))
    return sorted(found)


def normal_priority() -> None:
    """Put the calling thread back on normal scheduling if it inherited a real-time policy."""
    if hasattr(os, "sched_getscheduler") and os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def _fifo(tid: int, priority: int) -> None:
    """SCHED_FIFO at `priority` for thread `tid` (0: the calling thread)."""
    try:
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError as exc:
        raise ServiceError(
            f"--priority realtime: SCHED_FIFO {priority} refused ({exc.strerror}); run with CAP_SYS_NICE or "
            "raise the rtprio limit (ulimit -r), or use --priority normal"
        ) from exc
    except ProcessLookupError:  # a drawing thread that ended since it was listed
        pass
