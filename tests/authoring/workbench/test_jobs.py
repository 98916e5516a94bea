"""The window's worker jobs (no window): a fit's job stops at the frame boundary after `stop()`, a
held one waits at the boundary its `hold` names, and work that never asks runs to its end."""

from __future__ import annotations

import threading
from collections.abc import Callable

from authoring.workbench.gui.pose_render import Job

FRAMES = 10


def _fit(reached: dict[int, threading.Event]) -> Callable[[Callable[[int, int], None], Callable[[], bool]], int]:
    """A stand-in for a fit: asks `should_stop` before each of FRAMES frames; the frames fitted."""

    def work(progress: Callable[[int, int], None], should_stop: Callable[[], bool]) -> int:
        for done in range(FRAMES):
            if should_stop():
                return done
            progress(done + 1, FRAMES)
            if done + 1 in reached:
                reached[done + 1].set()
        return FRAMES

    return work


def test_a_held_job_waits_at_its_boundary_and_stops_there() -> None:
    reached = {2: threading.Event()}
    job = Job("fit", _fit(reached), held=True)
    try:
        job.hold(2)
        assert reached[2].wait(30.0)
        assert not job.wait(0.05) and job.progress == (2, FRAMES)  # waiting at the third boundary
        job.stop()
        assert job.wait(30.0) and job.result == 2 and job.stopping and job.error is None
    finally:
        job.stop()
        job.wait(30.0)


def test_a_held_job_released_runs_to_its_end_and_work_that_never_asks_ignores_stop() -> None:
    job = Job("fit", _fit({}), held=True)
    try:
        assert not job.wait(0.05) and job.progress == (0, 0)  # held before its first frame
        job.hold(None)
        assert job.wait(30.0) and job.result == FRAMES
    finally:
        job.stop()
        job.wait(30.0)
    started = threading.Event()
    go = threading.Event()

    def render(progress: Callable[[int, int], None], should_stop: Callable[[], bool]) -> str:
        started.set()
        go.wait(30.0)
        return "rendered"

    other = Job("preview", render)
    try:
        assert started.wait(30.0)
        other.stop()
        go.set()
        assert other.wait(30.0) and other.result == "rendered"
    finally:
        go.set()
        other.wait(30.0)
