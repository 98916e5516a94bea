"""The frame thread's helpers: the garbage collector under the loop's control, real-time scheduling."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from presenter.service.collector import Collector
from presenter.service.errors import ServiceError
from presenter.service.priority import (
    drawing_threads,
    frame_priority,
    llvmpipe_thread_count,
    normal_priority,
    realtime_priority,
)
from tests.facilities import require_realtime

ROOT = Path(__file__).resolve().parents[3]


def test_the_collector_is_frozen_off_and_given_back() -> None:
    assert gc.isenabled()
    collector = Collector(full_every_s=10.0)
    collector.start()
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        garbage = []
        for _ in range(gc.get_threshold()[0] + 10):  # cycles only a collection can free
            cycle: list[object] = []
            cycle.append(cycle)
            garbage.append(cycle)
        del garbage, cycle
        collector.after_swap(now=0.0, quiet=False)
        assert gc.get_count()[0] < gc.get_threshold()[0]  # the young generation was collected
        collector.after_swap(now=1.0, quiet=True)
        collector.after_swap(now=2.0, quiet=True)  # not again within full_every_s
        collector.after_swap(now=11.5, quiet=True)
        assert collector.full_collections == 2
    finally:
        collector.stop()
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_realtime_applies_to_the_calling_thread_and_workers_drop_it() -> None:
    require_realtime()
    seen: list[object] = []

    def frame_thread() -> None:
        realtime_priority(10)
        seen.append(os.sched_getscheduler(0))
        seen.append(os.sched_getparam(0).sched_priority)
        normal_priority()  # what the loader's worker threads run first
        seen.append(os.sched_getscheduler(0))

    thread = threading.Thread(target=frame_thread)
    thread.start()
    thread.join()
    assert seen == [os.SCHED_FIFO, 10, os.SCHED_OTHER]
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the test's own thread never changed


def test_a_refused_realtime_priority_says_what_to_do(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(tid: int, policy: int, param: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)  # what a user without CAP_SYS_NICE gets
    with pytest.raises(ServiceError) as refused:
        realtime_priority(10)
    message = str(refused.value)
    assert "SCHED_FIFO 10 refused (Operation not permitted)" in message
    assert "CAP_SYS_NICE" in message and "ulimit -r" in message and "--priority normal" in message


def test_frame_priority_prefers_realtime_and_says_what_it_used(monkeypatch: pytest.MonkeyPatch) -> None:
    assert frame_priority("normal").text() == "normal (--priority normal)"

    def refuse(tid: int, policy: int, param: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    used = frame_priority(None)  # realtime only where the process may have it
    assert used.priority == "normal" and used.text().startswith(
        "normal (realtime not allowed here: --priority realtime"
    )
    with pytest.raises(ServiceError, match="SCHED_FIFO 50 refused"):
        frame_priority("realtime")  # asked for: refused clearly, never quietly normal


# In a child process: real-time scheduling there must not reach the test suite's own GL threads.
DRAWING_PROBE = """
import os
from presenter.output.offscreen import create_offscreen_context
from presenter.service.priority import drawing_threads, realtime_priority
ctx = create_offscreen_context()
threads = drawing_threads()
realtime_priority(10)
print(len(threads), *[os.sched_getparam(t).sched_priority if os.sched_getscheduler(t) == os.SCHED_FIFO else -1
                      for t in threads])
ctx.release()
"""


@pytest.mark.parametrize(("lp_threads", "expected"), [("1", "1 9"), ("2", "2 9 9"), ("0", "0")])
def test_realtime_puts_llvmpipes_drawing_threads_just_below_the_frame_thread(lp_threads: str, expected: str) -> None:
    require_realtime()
    env = {key: value for key, value in os.environ.items() if key != "MIRRORSTIM_LOG_LEVEL"}
    env["LP_NUM_THREADS"] = lp_threads
    done = subprocess.run([sys.executable, "-c", DRAWING_PROBE], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, env=env, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == expected.split()


def _named_thread(name: str, delay_s: float, done: threading.Event) -> threading.Thread:
    def run() -> None:
        done.wait(delay_s)  # as a drawing thread that the loaded machine runs late
        Path("/proc/thread-self/comm").write_text(name)
        done.wait()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def test_drawing_threads_waits_for_the_ones_not_named_yet(monkeypatch: pytest.MonkeyPatch) -> None:
    already = drawing_threads(settle_s=0.0)  # the suite's own GL context's, where one is open
    monkeypatch.setenv("LP_NUM_THREADS", str(len(already) + 2))
    done = threading.Event()
    threads = [_named_thread("llvmpipe-90", 0.0, done), _named_thread("llvmpipe-91", 0.3, done)]
    try:
        while len(drawing_threads(settle_s=0.0)) < len(already) + 1:  # the first one has named itself
            done.wait(0.001)
        assert len(drawing_threads(settle_s=30.0)) == len(already) + 2  # returns as soon as the second has
        monkeypatch.setenv("LP_NUM_THREADS", str(len(already) + 3))  # one that never comes: the wait is bounded
        assert len(drawing_threads(settle_s=0.05)) == len(already) + 2
    finally:
        done.set()
        for thread in threads:
            thread.join()
    assert drawing_threads(settle_s=0.0) == already


def test_llvmpipe_starts_a_thread_per_cpu_unless_told(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("LP_NUM_THREADS", "0")
    assert llvmpipe_thread_count() == 0
    monkeypatch.setenv("LP_NUM_THREADS", "64")
    assert llvmpipe_thread_count() == 32
    monkeypatch.delenv("LP_NUM_THREADS")
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    assert llvmpipe_thread_count() == 0
    monkeypatch.setattr(os, "cpu_count", lambda: 6)
    assert llvmpipe_thread_count() == 6
