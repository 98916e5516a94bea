"""The workbench window run in a child process under a scripted session (not a test module)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from authoring import project as projects
from authoring.cli import main
from authoring.workbench.animation_section import section_of
from tests.authoring.workbench.synthetic import FPS, FRAMES, OBJECT, SIZE, STIMULUS_ID, cameras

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


def run_command(*argv: str) -> None:
    assert main(list(argv)) == 0, argv


def cli_project(folder: Path, take: Path, marks: list[dict[str, Any]], pose: dict[str, Any]) -> str:
    """folder/grasp.project.json made with the command line's steps (docs/animator.md): the source
    movie, both cameras calibrated from all the object's points (`calibrate --project`), `marks`
    imported, and `pose` keyed at frame 0 into an ANIM.json (animate new / key) imported as the keys."""
    shutil.copytree(take / "stimuli", folder / "stimuli")
    shutil.copy(take / "OBJECT.json", folder / "OBJECT.json")
    project = str(folder / "grasp.project.json")
    run_command("project", "source", project, STIMULUS_ID, "--catalog", str(folder / "stimuli"))
    for e, eye in enumerate(("left", "right")):
        points = [{"xyz": p.tolist(), "uv": cameras()[e].project(p)[0].round(1).tolist()} for p in OBJECT]
        (folder / f"{eye}.points.json").write_text(json.dumps({"image_size": list(SIZE), "points": points}))
        run_command("calibrate", str(folder / f"{eye}.points.json"), "--out", str(folder / f"{eye}.cam.json"),
                    "--project", project, "--eye", eye)  # fmt: skip
    (folder / "marks.json").write_text(json.dumps({"marks": marks}))
    run_command("project", "import", project, "marks", str(folder / "marks.json"))
    (folder / "pose0.json").write_text(json.dumps(pose))
    anim = str(folder / "grasp.anim.json")
    run_command(
        "animate", "new", "--model", "hand-right", "--fps", str(FPS), "--frame-count", str(FRAMES), "--out", anim
    )
    run_command("animate", "key", anim, str(folder / "pose0.json"), "--time-s", "0")
    run_command("project", "import", project, "animation", anim)
    return project


def layout(folder: Path, shot: str) -> dict[str, Any]:
    """The layout file a screenshot step wrote beside shots/SHOT.png."""
    return json.loads((folder / "shots" / f"{shot}.layout.json").read_text())  # type: ignore[no-any-return]


def section_at(folder: Path, shot: str) -> Any:
    """The project's animation section as a screenshot's layout file held it."""
    return section_of(projects.from_json(layout(folder, shot)["project"]))
