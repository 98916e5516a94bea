"""A render stopped on request: `should_stop` asked between pairs ends it with `RenderStopped` (how many
pairs were drawn of how many), and the catalog is left byte for byte as it was (no movie, no
manifest, no entry, no staged temporaries; a stimulus being replaced stays). `authoring render` sent
SIGINT or SIGTERM once its progress line shows a pair exits 1 with one line naming what it stopped."""

from __future__ import annotations

import hashlib
import os
import pty
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from authoring.cli import main
from authoring.errors import RenderStopped
from authoring.render.job import prepare
from authoring.render.pipeline import render_stimulus
from authoring.render.scene import load_scene
from protocol.stimulus import read_catalog, read_manifest

pytestmark = pytest.mark.gl

ROOT = Path(__file__).resolve().parents[3]
CHILD_TIMEOUT_S = 300.0  # only stops a hung child; the test waits for what the child prints


def _example(folder: Path, frames: int) -> Path:
    assert main(["render", "--example", str(folder / "scene"), "--example-frames", str(frames)]) == 0
    scene = folder / "scene" / "SCENE.toml"
    scene.write_text(scene.read_text(encoding="utf-8").replace("[768, 288]", "[96, 36]"), encoding="utf-8")
    return scene


def _contents(folder: Path) -> dict[str, str]:
    """Every file under `folder` (hidden ones too) by its path, with its content's hash."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}  # fmt: skip


class _StopAt:
    """A `should_stop` that answers True from its `n`-th question on (counted, from any thread)."""

    def __init__(self, n: int) -> None:
        self.n, self.asked = n, 0
        self._lock = threading.Lock()

    def __call__(self) -> bool:
        with self._lock:
            self.asked += 1
            return self.asked >= self.n


@pytest.mark.parametrize(("stop_at", "drawn"), [(4, 3), (7, 6)])  # before pair 4; after all 6, before the commit
def test_a_stopped_render_leaves_the_catalog_as_it_was(tmp_path: Path, stop_at: int, drawn: int) -> None:
    job = prepare(load_scene(_example(tmp_path, 6)))
    catalog = tmp_path / "catalog"
    render_stimulus(job, catalog=catalog, stimulus_id="grasp-01", frames=(0, 2))
    before = _contents(catalog)
    done: list[int] = []
    for stimulus_id, overwrite in (("grasp-01", True), ("grasp-02", False)):  # replacing one, and a new one
        stop = _StopAt(stop_at)
        with pytest.raises(RenderStopped, match=rf"'{stimulus_id}' stopped after .*: nothing written") as raised:
            render_stimulus(job, catalog=catalog, stimulus_id=stimulus_id, overwrite=overwrite, should_stop=stop,
                            progress=lambda d, _total: done.append(d))  # fmt: skip
        assert (raised.value.drawn, raised.value.total, stop.asked) == (drawn, 6, stop_at)
        assert _contents(catalog) == before
    assert max(done) <= drawn  # the pairs encoded are among those drawn
    assert read_catalog(catalog).ids == ("grasp-01",)
    assert read_manifest(catalog / "grasp-01.stim.toml").frame_count == 2  # the stimulus replaced stays
    assert main(["catalog", "verify", str(catalog)]) == 0


def _read_until(fd: int, wanted: str, child: subprocess.Popen[bytes]) -> str:
    """What the child writes to the terminal `fd`, until `wanted` is in it (or the child ends)."""
    seen = b""
    deadline = time.monotonic() + CHILD_TIMEOUT_S
    while wanted.encode() not in seen and time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 1.0)
        if ready:
            try:
                chunk = os.read(fd, 4096)
            except OSError:  # the child closed its end
                break
            seen += chunk
        elif child.poll() is not None:
            break
    return seen.decode(errors="replace")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_the_command_stopped_by_a_signal_writes_nothing_and_says_so(tmp_path: Path, signum: signal.Signals) -> None:
    scene = _example(tmp_path, 20000)  # far more pairs than it can draw before the signal reaches it
    catalog = tmp_path / "catalog"
    catalog.mkdir()
    command = [sys.executable, "-m", "authoring", "render", str(scene), "--catalog", str(catalog), "--id", "long"]
    primary, secondary = pty.openpty()  # stderr a terminal: the progress line is drawn every 0.2 s
    child = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=secondary,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip
    os.close(secondary)
    try:
        shown = _read_until(primary, "/20000 pairs", child)
        assert "render long: " in shown and "/20000 pairs" in shown, shown
        child.send_signal(signum)
        out, _ = child.communicate(timeout=CHILD_TIMEOUT_S)
        rest = _read_until(primary, "nothing written", child)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        if child.stdout is not None:
            child.stdout.close()
        os.close(primary)
    assert child.returncode == 1 and out == b"", rest
    lines = [line for line in rest.replace("\r", "\n").splitlines() if "stopped" in line]
    assert len(lines) == 1 and "Traceback" not in rest and "done in" not in rest, (
        rest
    )  # the progress line ends "ended after"
    assert f"{signum.name}: render of 'long' stopped after " in lines[0], lines[0]
    assert f"of 20000 pairs: nothing written to catalog '{catalog}'" in lines[0], lines[0]
    assert _contents(catalog) == {}  # no movie, no manifest, no catalog.toml, no staged temporaries
