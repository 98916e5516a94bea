"""`authoring ik`: GOALS.json in, DOFs / tips / cost / residuals out, POSE.json for `fk`."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from authoring.cli import main
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.rotations import rigid_transform

ROOT = {"position": [0.05, -0.02, 0.45], "quaternion": [0.9, 0.1, 0.3, -0.2]}


def goals_file(tmp_path: Path, data: dict) -> Path:  # type: ignore[type-arg]
    path = tmp_path / "goals.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def reachable(names: list[str]) -> dict[str, list[float]]:
    hand = load_model("hand-right")
    q = hand.dofs.rest()
    for name, value in (("r_index_flexion1", 0.6), ("r_index_flexion2", 0.5), ("r_thumb_flexion2", 0.4)):
        q[hand.dofs.index(name)] = value
    tips = Kinematics(hand).tips(q, rigid_transform(ROOT["position"], ROOT["quaternion"]))[0]
    return {t: tips[hand.tips.index(t)].tolist() for t in names}


def test_ik_output_and_a_pose_that_fk_reproduces(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    goals = reachable(["r_index_distal_tip", "r_thumb_distal_tip"])
    path = goals_file(tmp_path, {"root": ROOT, "goals": goals})
    pose_path = tmp_path / "pose.json"
    assert (
        main(["ik", "--model", "hand-right", str(path), "--out", str(pose_path), "--prior-weight", "0", "--json"]) == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"dofs", "tips", "cost", "residual_m", "iterations", "solver", "converged"}
    assert out["solver"] == "fast" and out["converged"]
    assert set(out["residual_m"]) == set(goals)
    assert max(out["residual_m"].values()) < 1e-6
    np.testing.assert_allclose(out["tips"]["r_index_distal_tip"], goals["r_index_distal_tip"], atol=1e-6)
    assert main(["fk", "--model", "hand-right", str(pose_path), "--json"]) == 0
    fk = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(fk["tips"]["r_thumb_distal_tip"], out["tips"]["r_thumb_distal_tip"], atol=1e-12)


def test_paper_solver_locked_dofs_and_a_start(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    hand = load_model("hand-right")
    free = {"r_index_flexion1", "r_index_flexion2"}
    path = goals_file(
        tmp_path, {"root": ROOT, "goals": reachable(["r_index_distal_tip"]), "start": {"r_thumb_flexion2": 0.4}}
    )
    locks = [arg for n in hand.dofs.names if n not in free for arg in ("--lock", n)]
    assert main(["ik", "--model", "hand-right", str(path), "--solver", "paper", *locks, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["solver"] == "paper"
    assert out["dofs"]["r_thumb_flexion2"] == 0.4  # locked at its start value
    assert out["residual_m"]["r_index_distal_tip"] < 5e-3


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"goals": {"r_elbow_tip": [0, 0, 0]}}, "ik goal 'r_elbow_tip': not a tip of model 'hand-right'"),
        (
            {"goals": {"r_index_distal_tip": [0, 0]}},
            r"goal 'r_index_distal_tip' = \[0, 0\]: expected \[x, y, z\] in metres",
        ),
        ({"goals": {}}, "goals: expected an object of tip name"),
        ({"goals": {"r_index_distal_tip": [0, 0, 0]}, "weights": {}}, "unknown key 'weights'"),
        (
            {"goals": {"r_index_distal_tip": [0, 0, 0]}, "start": {"r_index_flexion1": "bent"}},
            "expected a number of radians",
        ),
    ],
)
def test_bad_goal_files_are_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, data: dict, message: str
) -> None:  # type: ignore[type-arg]
    assert main(["ik", "--model", "hand-right", str(goals_file(tmp_path, data))]) == 1
    err = capsys.readouterr().err
    assert err.startswith("authoring ik: ") and re.search(message, err), err


def test_bad_options_are_refused(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = goals_file(tmp_path, {"goals": {"r_index_distal_tip": [0, 0.1, 0]}})
    assert main(["ik", "--model", "hand-right", str(path), "--lock", "r_elbow"]) == 1
    assert "--lock 'r_elbow': not a dof" in capsys.readouterr().err
    assert main(["ik", "--model", "hand-right", str(path), "--alpha-rad", "0.5"]) == 1
    assert "expected 0 < alpha < delta" in capsys.readouterr().err
