"""What a test needs from the machine, and what happens where it is missing.

The facilities: an EGL context and an X display (the conftests), a dev dependency (`require_module`:
dask.distributed, pylsl), a C compiler with libzmq's headers (`c_toolchain`), real-time scheduling
(`require_realtime`: root or CAP_SYS_NICE), mounting a small tmpfs (`tmpfs`: root or CAP_SYS_ADMIN),
GNU Octave with octave-zeromq (`octave_zeromq`). A test that lacks one skips with the reason (a
developer's machine without Xvfb still runs the rest), except under `CI=true`, where it fails with the same
reason: scripts/setup.sh installs every one of them and CI runs as root, so a CI run in which such a
test never ran must not report green. Every skip for a missing facility goes through `skip_or_fail`.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import shutil
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

__all__ = ["NO_DISPLAY", "OCTAVE_ARGS", "c_toolchain", "octave_zeromq", "on_ci", "require_module", "require_realtime",
           "skip_or_fail", "tmpfs"]  # fmt: skip

# GNU Octave without its GUI, start-up files or history (Octave 7 prints an error at exit where it
# cannot save the history): what runs the Octave example, before `--eval CODE`
OCTAVE_ARGS = ("--no-gui", "--quiet", "--no-history", "--norc")

NO_DISPLAY = "no X display (DISPLAY is not set): window tests run under Xvfb (scripts/test.sh)"


def on_ci() -> bool:
    """The `CI` environment variable says true (as CI services set it)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def skip_or_fail(reason: str) -> None:
    """Skip the calling test for a missing facility; under CI=true fail it with the reason."""
    if on_ci():
        pytest.fail(f"CI=true: {reason}", pytrace=False)
    pytest.skip(reason)


def require_module(name: str, why: str) -> ModuleType:
    """The module `name`, imported; a missing one skips (fails under CI) naming `why` it is needed."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        skip_or_fail(f"{name} is not installed ({why}; scripts/setup.sh installs the dev extra): {exc}")
        raise  # not reached: skip_or_fail raises


def c_toolchain() -> str:
    """The C compiler that builds against libzmq; missing ones skip (fail under CI) naming the packages."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    headers = any(Path(folder, "zmq.h").is_file() for folder in ("/usr/include", "/usr/local/include"))
    if compiler is None or not headers:
        skip_or_fail(
            "no C compiler or no libzmq headers (Debian: gcc libc6-dev libzmq3-dev, which scripts/setup.sh installs)"
        )
    assert compiler is not None
    return compiler


def octave_zeromq() -> str:
    """GNU Octave with octave-zeromq loadable; missing ones skip (fail under CI) naming the packages.
    `octave-cli`, the build without Qt: `octave --no-gui` still starts Qt where a display exists (the
    suite's Xvfb), which warns on stderr about XDG_RUNTIME_DIR on a machine without a login session."""
    octave = shutil.which("octave-cli")
    why = "Debian: octave octave-zeromq, which scripts/setup.sh installs"
    if octave is None:
        skip_or_fail(f"no GNU Octave (octave-cli) on PATH ({why})")
    assert octave is not None
    try:
        done = subprocess.run([octave, *OCTAVE_ARGS, "--eval", "pkg load zeromq; zmq_close(zmq_socket(ZMQ_SUB));"],
                              capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    except (OSError, subprocess.TimeoutExpired) as exc:
        skip_or_fail(f"GNU Octave at {octave} does not run ({exc})")
        raise  # not reached: skip_or_fail raises
    if done.returncode != 0:
        skip_or_fail(f"GNU Octave cannot load octave-zeromq ({why}): {done.stderr.strip()[-300:]}")
    return octave


def require_realtime() -> None:
    """Skip (fail under CI, which runs as root) unless this process may put a thread on SCHED_FIFO."""
    if not hasattr(os, "sched_setscheduler"):
        skip_or_fail("no SCHED_FIFO on this platform (Linux only)")
    refused: list[str] = []

    def probe() -> None:  # a thread of its own, so the calling thread's policy never changes
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        except PermissionError as exc:
            refused.append(str(exc))

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    if refused:
        skip_or_fail(f"real-time scheduling is refused here ({refused[0]}): it needs root or CAP_SYS_NICE")


@contextlib.contextmanager
def tmpfs(folder: Path, options: str, why: str) -> Iterator[Path]:
    """A tmpfs mounted on `folder` (made) with `options` ("size=2M", "size=2M,ro"), unmounted on exit;
    a machine that cannot mount one skips (fails under CI) naming `why` the test needs it."""
    folder.mkdir(parents=True, exist_ok=True)
    if shutil.which("mount") is None:
        skip_or_fail(f"no mount command: {why}")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)],
                             capture_output=True, text=True, check=False)  # fmt: skip
    if mounted.returncode != 0:
        skip_or_fail(f"cannot mount a tmpfs (needs root or CAP_SYS_ADMIN; CI runs as root): {mounted.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)
