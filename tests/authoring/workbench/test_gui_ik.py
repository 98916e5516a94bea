"""Joint locks and the IK cost's parameters in the live IK, under Xvfb: a DOF locked by its checkbox
stays as keyed while the IK bends the others toward a snapped tip's goal; the lock and the prior
weight are undone and redone (they are in the project, where `keyframes ik` sets them too)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from authoring import project as projects
from authoring.workbench import posing
from authoring.workbench.animation_section import section_of
from tests.authoring.workbench.scripted import cli_project, launch, run_command, section_at
from tests.authoring.workbench.synthetic import cameras, feature_xyz

pytestmark = pytest.mark.window

LOCKED = "r_wrist_flexion"
POSE = {"root": {"position": [0.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "dofs": {LOCKED: 0.3}}
UNDO: list[dict[str, Any]] = [{"key": "z", "keys": ["left_ctrl"]}]
REDO: list[dict[str, Any]] = [{"key": "y", "keys": ["left_ctrl"]}]


@pytest.fixture(scope="module")
def solved(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("ik")
    marks = [{"feature": "tip", "frame": 0, "eye": eye, "uv": cameras()[e].project(feature_xyz(0))[0].tolist()}
             for e, eye in enumerate(("left", "right"))]  # fmt: skip
    project = cli_project(folder, take, marks, POSE)
    run_command("keyframes", "snap", project, "r_index_distal_tip", "tip")
    steps = [
        {"frames": 2}, {"key": "f3"},
        {"click": f"lock {LOCKED}"}, {"screenshot": "locked.png"}, *UNDO, {"screenshot": "unlocked.png"}, *REDO,
        {"click": "prior weight"}, {"key": "a", "keys": ["left_ctrl"]}, {"text": "0.25"}, {"key": "enter"},
        {"screenshot": "weight.png"}, *UNDO, {"screenshot": "weight-undone.png"}, *REDO,
        {"click": "Reset pose"},  # the keyed pose again: the live IK solves it with the lock
        {"click": "Set key"},
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, [], "grasp.project.json")
    return folder


def test_a_locked_dof_stays_while_the_live_ik_bends_the_others(solved: Path) -> None:
    assert section_at(solved, "locked").locks == (LOCKED,) and section_at(solved, "unlocked").locks == ()
    project = projects.load(solved / "grasp.project.json")
    section = section_of(project)
    assert section.locks == (LOCKED,) and section.animation is not None
    keyed = section.animation.dofs
    assert keyed[LOCKED].values_rad[0] == pytest.approx(0.3, abs=1e-12)  # locked: as keyed
    model = posing.model_of(project, solved / "grasp.project.json")
    rest = dict(zip(model.dofs.names, model.dofs.rest(), strict=True))
    bent = [n for n in keyed if n.startswith("r_index") and abs(keyed[n].values_rad[0] - rest[n]) > 1e-3]
    assert bent, "the IK bent no index joint toward the snapped goal"


def test_the_ik_prior_weight_is_set_undone_and_redone(solved: Path) -> None:
    assert section_at(solved, "weight").ik == {"prior_weight": 0.25}
    assert section_at(solved, "weight-undone").ik == {}
    assert section_of(projects.load(solved / "grasp.project.json")).ik == {"prior_weight": 0.25}
