"""`authoring model show|export` and `authoring fk`."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from authoring.cli import main
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.rotations import rigid_transform


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:  # type: ignore[type-arg]
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)  # type: ignore[no-any-return]


@pytest.mark.parametrize("name", ["hand-right", "hand-left", "gripper"])
def test_model_show_json_lists_dofs_and_tips(capsys: pytest.CaptureFixture[str], name: str) -> None:
    out = run_json(capsys, "model", "show", name, "--json")
    model = load_model(name)
    assert [s["node"] for s in out["skins"]] == ([] if name == "gripper" else [name[5] + "_hand_skin"])
    assert [d["name"] for d in out["dofs"]] == list(model.dofs.names)
    assert out["tips"] == list(model.tips)
    first = out["dofs"][0]
    assert set(first) == {"name", "node", "axis", "min_rad", "max_rad", "rest_rad", "sigma_rad"}
    assert first["min_rad"] == pytest.approx(model.dofs.dofs[0].min_rad)


def test_model_show_table_is_in_degrees(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["model", "show", "hand-right"]) == 0
    text = capsys.readouterr().out
    assert "r_index_flexion2" in text and "100.0" in text and "source:" in text


def test_model_export_writes_a_loadable_model(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = run_json(capsys, "model", "export", "gripper", str(tmp_path / "grip.glb"))
    assert Path(out["dofs"]).name == "grip.dofs.toml"
    assert load_model(tmp_path / "grip.glb").dofs.names == load_model("gripper").dofs.names
    for spec in (out["graph"], out["dofs"]):  # a file works wherever a built-in name does
        shown = run_json(capsys, "model", "show", spec, "--json")
        assert shown["name"] == "gripper" and shown["tips"] == list(load_model("gripper").tips)


def test_fk_prints_tip_positions_of_the_pose(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    position, quaternion = [0.1, 0.0, 0.5], [math.cos(0.3), 0.0, math.sin(0.3), 0.0]
    pose = {"root": {"position": position, "quaternion": quaternion}, "dofs": {"r_index_flexion1": 0.8}}
    path = tmp_path / "pose.json"
    path.write_text(json.dumps(pose), encoding="utf-8")
    out = run_json(capsys, "fk", "--model", "hand-right", str(path), "--nodes")
    model = load_model("hand-right")
    q = model.dofs.rest()
    q[model.dofs.index("r_index_flexion1")] = 0.8
    expected = Kinematics(model).tips(q, rigid_transform(position, quaternion))[0]
    np.testing.assert_allclose([out["tips"][t] for t in model.tips], expected, atol=1e-12)
    assert set(out["nodes"]) == set(model.graph.names)


@pytest.mark.parametrize(
    ("pose", "message"),
    [
        ({"dofs": {"r_index_flexion9": 0.1}}, "unknown dof 'r_index_flexion9'"),
        (
            {"dofs": {"r_index_flexion2": 3.0}},
            r"dof 'r_index_flexion2' = 3 rad is outside its limits \[0, 1.74533\] rad",
        ),
        ({"root": {"position": [0, 0]}}, r"root.position \(metres\): expected a list of 3 numbers"),
        ({"root": {"quaternion": [0, 0, 0, 0]}}, "expected a non-zero quaternion"),
        ({"pose": {}}, "unknown key 'pose'; allowed keys are root, dofs"),
    ],
)
def test_fk_refuses_bad_poses_in_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, pose: dict, message: str
) -> None:  # type: ignore[type-arg]
    path = tmp_path / "pose.json"
    path.write_text(json.dumps(pose), encoding="utf-8")
    assert main(["fk", "--model", "hand-right", str(path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("authoring fk: ") and err.count("\n") == 1
    assert re.search(message, err), err


def test_subcommand_groups_without_an_action_print_help(capsys: pytest.CaptureFixture[str]) -> None:
    for group in ("model", "animate", "warp"):
        assert main([group]) == 2
        assert f"usage: authoring {group}" in capsys.readouterr().err
