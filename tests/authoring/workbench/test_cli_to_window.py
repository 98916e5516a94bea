"""A new user's path: a project made with the command line's steps, then opened in the workbench.

As docs/animator.md does it: `project source`, `calibrate --project` of both eyes, marks imported,
a pose keyed into an ANIM.json by `animate new` / `animate key`, and `project import ...
animation`. The window (under Xvfb, scripted) then shows the keyed pose in the pose mode (not the
rest pose: deleting the key changes the picture, undoing it brings the very same picture back) and
renders the preview (its status line says so; the scene it rendered holds the imported keys).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from authoring import project as projects
from authoring.animation.io import animation_to_json, load_animation
from authoring.workbench.animation_section import section_of
from tests.authoring.workbench.scripted import assert_apart_and_inside, cli_project, launch
from tests.authoring.workbench.synthetic import cameras, feature_xyz

pytestmark = pytest.mark.window

POSE = {"root": {"position": [0.06, -0.04, 0.02], "quaternion": [0.7071068, 0.0, 0.7071068, 0.0]},
        "dofs": {"r_index_flexion1": 0.9, "r_middle_flexion1": 0.9}}  # fmt: skip
CLUSTER = ("r_index_distal_tip", "r_middle_distal_tip", "r_ring_distal_tip", "r_pinky_distal_tip")
EYE_VIEW = (slice(80, 340), slice(10, 360))  # the left eye view's upper part in the window


@pytest.fixture(scope="module")
def opened(take: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    folder = tmp_path_factory.mktemp("cli-to-window")
    # four features clicked within 2 px of one another: their labels must not overlap
    marks = [{"feature": name, "frame": 0, "eye": eye, "uv": (cameras()[e].project(feature_xyz(0))[0] + k * 0.6).tolist()}
             for k, name in enumerate(CLUSTER) for e, eye in enumerate(("left", "right"))]  # fmt: skip
    cli_project(folder, take, marks, POSE)
    steps = [
        {"frames": 2},
        {"key": "f2"},
        {"screenshot": "features.png"},
        {"key": "f3"},
        {"frames": 2},
        {"screenshot": "keyed.png"},
        {"click": "Delete key"},
        {"click": ">"},  # away and back: the pose shown is the animation's at the frame again
        {"click": "<"},
        {"screenshot": "unkeyed.png"},
        {"key": "z", "keys": ["left_ctrl"]},
        {"click": ">"},
        {"click": "<"},
        {"screenshot": "undone.png"},
        {"click": "Render preview"},
        {"frames": 2},
        {"close": True},
    ]
    return folder, launch(folder, steps, [], "grasp.project.json", log_info=True)


def test_the_pose_mode_shows_the_imported_keys(opened: tuple[Path, str]) -> None:
    folder, _ = opened
    shots = {name: cv2.imread(str(folder / "shots" / f"{name}.png")) for name in ("keyed", "unkeyed", "undone")}
    views = {name: shot[EYE_VIEW].astype(int) for name, shot in shots.items()}
    assert np.abs(views["keyed"] - views["unkeyed"]).mean() > 2  # the keyed pose is not the rest pose
    assert np.array_equal(views["keyed"], views["undone"])  # undo brings the key back, drawn the same
    section = section_of(projects.load(folder / "grasp.project.json"))
    assert section.animation is not None
    assert animation_to_json(section.animation) == animation_to_json(load_animation(folder / "grasp.anim.json"))


def test_the_labels_of_marks_clicked_close_together_do_not_overlap(opened: tuple[Path, str]) -> None:
    folder, _ = opened
    layout = json.loads((folder / "shots" / "features.layout.json").read_text())
    for eye in ("left", "right"):
        labels = layout["labels"][eye]
        assert sorted(label["text"] for label in labels) == sorted(CLUSTER)
        assert_apart_and_inside(labels, layout["panels"][eye])


def test_render_preview_renders_the_imported_keys(opened: tuple[Path, str]) -> None:
    folder, stderr = opened
    assert "preview of frame 0 rendered" in stderr, stderr
    assert "render:" not in stderr, stderr
    rendered = load_animation(folder / "grasp.project.scene" / "keys.anim.json")
    assert animation_to_json(rendered) == animation_to_json(load_animation(folder / "grasp.anim.json"))
