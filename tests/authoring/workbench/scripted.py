"""The workbench window run in a child process under a scripted session (not a test module)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

WINDOW = (1100, 720)
ROOT = Path(__file__).resolve().parents[3]


def launch(
    folder: Path, steps: list[dict[str, Any]], options: list[str], project: str = "gui.json", *, log_info: bool = False
) -> str:
    """`authoring workbench PROJECT` in a child process, driven by `steps`; its screenshots in
    folder/shots. Returns what it wrote to stderr (with `log_info`, its status lines too)."""
    (folder / "session.json").write_text(json.dumps({"steps": steps}))
    command = [sys.executable, "-m", "authoring", "workbench", project, *options, "--script", "session.json",
               "--screenshot-dir", "shots", "--size", f"{WINDOW[0]}x{WINDOW[1]}"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    if log_info:
        env["MIRRORSTIM_LOG_LEVEL"] = "INFO"
    # the child ends when its script closes the window; the timeout only stops a hung one
    done = subprocess.run(command, cwd=folder, env=env, capture_output=True, text=True, timeout=900, check=False)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    keep = os.environ.get("MIRRORSTIM_WORKBENCH_SHOTS")  # a developer's knob: where to copy the screenshots
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        for shot in (folder / "shots").iterdir():
            shutil.copy(shot, Path(keep) / shot.name)
    return done.stderr


def assert_apart_and_inside(labels: list[dict[str, Any]], panel: list[float]) -> None:
    """No two label boxes of a screenshot's layout share any area, and each lies in its view."""
    boxes = [label["box"] for label in labels]
    for i, a in enumerate(boxes):
        assert panel[0] <= a[0] and panel[1] <= a[1] and a[2] <= panel[2] and a[3] <= panel[3], (labels[i], panel)
        for j, b in enumerate(boxes[:i]):
            apart = a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]
            assert apart, (labels[i], labels[j])
