"""A killed `authoring batch` takes its workers with it: SIGKILL or SIGTERM to the batch ends the pool's
worker processes and its resource tracker, and none of them puts a variant into the catalog after the
batch has gone. Without GL: a worker's commit is refused once its batch has gone."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring.batch.lifeline import bind_to_parent, check_parent, parent_alive
from authoring.errors import BatchError
from authoring.export import write_stimulus

WAIT_S = 120.0  # a bound on waiting for processes to start or end, never a timing asserted


def _children(pid: int) -> dict[int, str]:
    """The live (not zombie) processes whose parent is `pid`, with their command lines."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # it ended while being looked at
            continue
        state, ppid = stat.rpartition(")")[2].split()[:2]
        if int(ppid) == pid and state != "Z":
            found[int(entry.name)] = cmdline
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


def _poll(condition: Any, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {WAIT_S:g} s")
        time.sleep(0.05)


def _published(catalog: Path) -> dict[str, int]:
    """The catalog folder's visible files (a staged temporary file is hidden) and their mtimes."""
    if not catalog.is_dir():
        return {}
    return {p.name: p.stat().st_mtime_ns for p in catalog.iterdir() if not p.name.startswith(".")}


@pytest.fixture
def batch_process(batch: Path, tmp_path: Path) -> Iterator[tuple[subprocess.Popen[bytes], Path]]:
    catalog = tmp_path / "stimuli"
    process = subprocess.Popen(
        [str(Path(sys.executable).with_name("authoring")), "batch", str(batch), "--catalog", str(catalog), "--workers", "2"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        yield process, catalog
    finally:
        if process.poll() is None:
            process.kill()
        process.wait()


@pytest.mark.gl
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_a_killed_batch_takes_its_workers_and_commits_nothing_after(
    gl_ctx: Any, batch_process: tuple[subprocess.Popen[bytes], Path], signum: int
) -> None:
    process, catalog = batch_process
    workers: dict[int, str] = {}

    def started() -> bool:
        nonlocal workers
        workers = _children(process.pid)
        return sum("spawn_main" in line for line in workers.values()) == 2 or process.poll() is not None

    _poll(started, "the batch's two workers")
    assert process.poll() is None, "the batch ended before its workers could be seen"
    assert any("resource_tracker" in line for line in workers.values()) or len(workers) >= 2
    os.kill(process.pid, signum)
    process.wait()
    at_kill = _published(catalog)
    _poll(lambda: not any(_alive(pid) for pid in workers), f"the workers {sorted(workers)} ending")
    after = _published(catalog)
    assert after == at_kill, f"put into the catalog after the batch was killed: {sorted(set(after) - set(at_kill))}"


def test_a_commit_for_a_batch_that_has_gone_is_refused_and_leaves_nothing(tmp_path: Path) -> None:
    gone = os.getppid() + 1 if os.getppid() + 1 != os.getpid() else os.getppid() + 2
    assert parent_alive(os.getpid()) and not parent_alive(gone)
    frames = [np.zeros((8, 8, 3), np.uint8)] * 2
    with pytest.raises(BatchError, match=rf"the batch \(process {gone}\) has gone: the rendered variant is not put"):
        write_stimulus(tmp_path, "v", frames, frames, fps=25, before_commit=lambda: check_parent(gone))
    assert list(tmp_path.iterdir()) == []


def test_a_worker_whose_parent_has_died_ends() -> None:
    """A child binds itself to its parent, which then dies: the child ends (SIGKILL from the kernel, or
    the watchdog), without being signalled by anyone."""
    script = (
        "import os, subprocess, sys\n"
        "child = subprocess.Popen([sys.executable, '-c', 'import os, sys, time\\n"
        "from authoring.batch.lifeline import bind_to_parent\\n"
        "bind_to_parent(os.getppid())\\nprint(os.getpid(), flush=True)\\n"
        "sys.stdin.read()'], stdin=subprocess.PIPE, stdout=subprocess.PIPE)\n"
        "print(child.stdout.readline().decode().strip(), flush=True)\n"
        "os._exit(0)\n"  # the parent dies, its child's stdin still open (held by nobody else)
    )
    parent = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=WAIT_S)
    child = int(parent.stdout.strip())
    _poll(lambda: not _alive(child), f"the orphaned child {child} ending")
    assert bind_to_parent  # the API under test
