"""Real-time scheduling for the frame thread (`presenter serve --priority realtime`), Linux only.

On a busy machine a frame thread at normal priority wakes up late and misses vsyncs. With
`realtime` the loop thread alone asks for SCHED_FIFO (as Psychtoolbox's Priority() does): it then
runs as soon as its wait ends. Threads it creates afterwards inherit the policy, so the loader's
worker threads drop back to normal scheduling when they start (`normal_priority`), and with them
the decoder threads they start; the GL driver's and the log writer's threads exist already.
Needs CAP_SYS_NICE or an rtprio limit (`ulimit -r`); without it the request is refused clearly.
"""

from __future__ import annotations

import logging
import os

from presenter.service.errors import ServiceError

__all__ = ["REALTIME_PRIORITY", "normal_priority", "realtime_priority"]

log = logging.getLogger(__name__)

REALTIME_PRIORITY = 50  # SCHED_FIFO 1..99: above ordinary work, below the kernel's own threads


def realtime_priority(priority: int = REALTIME_PRIORITY) -> None:
    """Put the calling thread on SCHED_FIFO at `priority`; ServiceError naming why when refused."""
    if not hasattr(os, "sched_setscheduler"):
        raise ServiceError("--priority realtime: this platform has no SCHED_FIFO (Linux only)")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError as exc:
        raise ServiceError(
            f"--priority realtime: SCHED_FIFO {priority} refused ({exc.strerror}); run with CAP_SYS_NICE or "
            "raise the rtprio limit (ulimit -r), or use --priority normal"
        ) from exc
    log.info("frame thread on SCHED_FIFO priority %d", priority)


def normal_priority() -> None:
    """Put the calling thread back on normal scheduling if it inherited a real-time policy."""
    if hasattr(os, "sched_getscheduler") and os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
