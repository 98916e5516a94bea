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

`frame_priority(requested)` is what a command that times refreshes runs (serve, selftest): the
priority asked for, or with None realtime where the process may have it and normal otherwise,
saying which it used and why (`PriorityUsed`); `release_priority` puts the threads it changed back
on normal scheduling, for a command run inside a longer-lived process.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from presenter.service.errors import ServiceError

__all__ = [
    "PRIORITIES",
    "REALTIME_PRIORITY",
    "Priority",
    "PriorityUsed",
    "drawing_threads",
    "frame_priority",
    "normal_priority",
    "realtime_priority",
    "release_priority",
]

log = logging.getLogger(__name__)

REALTIME_PRIORITY = 50  # SCHED_FIFO 1..99: above ordinary work, below the kernel's own threads
DRAWING_THREAD_PREFIX = "llvmpipe-"  # Mesa's software renderer names its drawing threads so
LLVMPIPE_MAX_THREADS = 32  # Mesa's LP_MAX_THREADS
DRAWING_THREADS_SETTLE_S = 2.0  # the longest wait for llvmpipe's threads to name themselves

Priority = Literal["normal", "realtime"]
PRIORITIES: tuple[Priority, ...] = ("normal", "realtime")


@dataclass(frozen=True, slots=True, kw_only=True)
class PriorityUsed:
    """The frame thread's scheduling as `frame_priority` left it: `priority`, the GL drawing threads
    put one step below it, and `why` (how it was chosen; the refusal where realtime was only preferred)."""

    priority: Priority
    why: str
    drawing_threads: tuple[int, ...] = ()

    def text(self) -> str:
        if self.priority == "normal":
            return f"normal ({self.why})"
        below = max(1, REALTIME_PRIORITY - 1)
        drawing = f", {len(self.drawing_threads)} llvmpipe drawing thread(s) at {below}" if self.drawing_threads else ""
        return f"realtime (SCHED_FIFO {REALTIME_PRIORITY} for the frame thread{drawing}; {self.why})"


def frame_priority(requested: Priority | None) -> PriorityUsed:
    """Schedule the calling (frame) thread as `requested`; None: realtime where the process may have
    it, else normal. ServiceError when realtime was asked for and is refused."""
    if requested == "normal":
        return PriorityUsed(priority="normal", why="--priority normal")
    try:
        realtime_priority()
    except ServiceError as exc:
        if requested == "realtime":
            raise
        return PriorityUsed(priority="normal", why=f"realtime not allowed here: {exc}")
    why = "--priority realtime" if requested == "realtime" else "the process may have it"
    return PriorityUsed(priority="realtime", why=why, drawing_threads=tuple(drawing_threads()))


def release_priority(used: PriorityUsed) -> None:
    """Put the calling thread and the drawing threads `frame_priority` raised back on normal scheduling."""
    if used.priority != "realtime":
        return
    normal_priority()
    for tid in used.drawing_threads:
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except (ProcessLookupError, PermissionError):  # ended since, or no longer ours to change
            continue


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


def llvmpipe_thread_count() -> int:
    """How many drawing threads llvmpipe starts with a context: LP_NUM_THREADS where it is a whole
    number, else one per CPU (none on one CPU), at most LP_MAX_THREADS (Mesa's lp_screen.c)."""
    text = os.environ.get("LP_NUM_THREADS", "").strip()
    count = int(text) if text.isdigit() else (os.cpu_count() or 1)
    if not text.isdigit() and count < 2:
        count = 0
    return min(count, LLVMPIPE_MAX_THREADS)


def _named_drawing_threads() -> list[int]:
    found = []
    for task in Path("/proc/self/task").glob("*"):
        try:
            name = (task / "comm").read_text(encoding="utf-8", errors="replace").strip()
        except OSError:  # the thread ended while it was listed
            continue
        if name.startswith(DRAWING_THREAD_PREFIX) and task.name.isdigit():
            found.append(int(task.name))
    return sorted(found)


def drawing_threads(*, settle_s: float = DRAWING_THREADS_SETTLE_S) -> list[int]:
    """The ids of this process' threads that the GL driver draws on (llvmpipe's); none on a GPU.

    Each llvmpipe thread names itself when it first runs, which on a loaded machine can be a while
    after its context exists: where some are named but fewer than llvmpipe starts
    (`llvmpipe_thread_count`), this waits up to `settle_s` for the others to name themselves."""
    found = _named_drawing_threads()
    deadline = time.monotonic() + settle_s
    while found and len(found) < llvmpipe_thread_count() and time.monotonic() < deadline:
        time.sleep(0.005)
        found = _named_drawing_threads()
    return found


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
