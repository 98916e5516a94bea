"""`authoring animate ...` and `authoring warp ...` end to end through the CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring.animation.io import load_animation, save_animation
from authoring.cli import main
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.rotations import rigid_transform
from authoring.render.example import example_cameras
from tests.authoring.animation.samples import grasp


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> Any:
    assert main([*argv, "--json"]) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def test_new_key_show_sample(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    anim = str(tmp_path / "a.json")
    out = run(capsys, "animate", "new", "--model", "hand-right", "--fps", "50", "--duration-s", "1", "--out", anim)
    assert out["frame_count"] == 51
    pose = tmp_path / "pose.json"
    pose.write_text(
        json.dumps({"root": {"position": [0, 0, 0.4]}, "dofs": {"r_index_flexion1": 1.0}}), encoding="utf-8"
    )
    run(capsys, "animate", "key", anim, str(pose), "--time-s", "0.5")
    pose.write_text(json.dumps({"dofs": {"r_index_flexion1": 0.2}}), encoding="utf-8")
    out = run(capsys, "animate", "key", anim, str(pose), "--time-s", "1.2", "--interpolation", "linear")
    assert out["key_times_s"] == [0.5, 1.2] and out["frame_count"] == 61  # the timeline grew to 1.2 s
    shown = run(capsys, "animate", "show", anim, "--json")
    assert shown["dofs"]["r_index_flexion1"] == {"keys": 2, "interpolation": "catmull-rom"} and shown["root_keys"] == 1
    sampled = run(capsys, "animate", "sample", anim, "--fps", "10", "--tips")
    frames = sampled["frames"]
    assert len(frames) == 13 and frames[5]["t"] == 0.5
    assert frames[5]["dofs"]["r_index_flexion1"] == pytest.approx(1.0)
    assert frames[5]["root"]["position"] == [0, 0, 0.4]
    hand = load_model("hand-right")
    q = np.array([frames[5]["dofs"][n] for n in hand.dofs.names])
    tips = Kinematics(hand).tips(q, rigid_transform([0, 0, 0.4], [1, 0, 0, 0]))[0]
    np.testing.assert_allclose(frames[5]["tips"]["r_index_distal_tip"], tips[1], atol=1e-12)


def test_solve_from_features(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    hand = load_model("hand-right")
    anim = grasp(frames=11)
    poses = anim.frames(hand)
    tips = Kinematics(hand).tips(poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz))
    features = {"r_index_distal_tip": tips[:, 1].tolist(), "thumbnail": tips[:, 0].tolist()}
    features["thumbnail"][4] = None
    assert anim.root is not None
    root = [
        {"time_s": float(t), "position": p.tolist(), "quaternion": q.tolist()}
        for t, p, q in zip(anim.root.times_s, anim.root.positions_m, anim.root.quaternions_wxyz, strict=True)
    ]
    data = {
        "fps": 50,
        "features": features,
        "tips": {"r_index_distal_tip": "r_index_distal_tip", "thumbnail": "r_thumb_distal_tip"},
        "root": root,
    }
    path = tmp_path / "features.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    out = run(
        capsys,
        "animate",
        "solve",
        str(path),
        "--model",
        "hand-right",
        "--key-frames",
        "0,4,10",
        "--out",
        str(tmp_path / "s.json"),
    )
    assert [f["frame"] for f in out["frames"]] == [0, 4, 10]
    assert set(out["frames"][1]["residual_m"]) == {"r_index_distal_tip"}
    assert load_animation(tmp_path / "s.json").dofs["r_index_flexion1"].times_s.tolist() == [0.0, 0.08, 0.2]


def _sampled_project(tmp_path: Path, anim: Any) -> tuple[Path, np.ndarray]:
    """A project with two fingertips marked at every frame (exact projections) and the example's cameras;
    the true tips (F, 5, 3)."""
    hand = load_model("hand-right")
    poses = anim.frames(hand)
    tips = Kinematics(hand).tips(poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz))
    cams = example_cameras()
    for eye, cam in zip(("left", "right"), cams, strict=True):
        (tmp_path / f"{eye}.cam.json").write_text(json.dumps(cam.to_json()), encoding="utf-8")
    marks = [{"feature": hand.tips[t], "frame": f, "eye": eye, "uv": cam.project(tips[f, t][None])[0].tolist()}
             for f in range(tips.shape[0]) for t in (0, 1) for eye, cam in zip(("left", "right"), cams, strict=True)]  # fmt: skip
    (tmp_path / "marks.json").write_text(json.dumps({"marks": marks}), encoding="utf-8")
    project = tmp_path / "p.json"
    # `features mark` creates the project (import needs one); the import then replaces this mark
    assert (
        main(["features", "mark", str(project), hand.tips[0], "--frame", "0", "--eye", "left", "--uv", "0", "0"]) == 0
    )
    assert main(["features", "import", str(project), str(tmp_path / "marks.json")]) == 0
    return project, tips


def test_solve_reads_what_features_sample_writes_and_a_root_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    anim = grasp(frames=11)
    project, tips = _sampled_project(tmp_path, anim)
    cams = ["--left", str(tmp_path / "left.cam.json"), "--right", str(tmp_path / "right.cam.json")]
    traj = tmp_path / "traj.json"
    assert (
        main(["features", "sample", str(project), "--sample-frames", "2:10", "--fps", "50", "--out", str(traj), *cams])
        == 0
    )
    assert anim.root is not None
    keys = [{"time_s": float(t), "position": p.tolist(), "quaternion": q.tolist()}
            for t, p, q in zip(anim.root.times_s, anim.root.positions_m, anim.root.quaternions_wxyz, strict=True)]  # fmt: skip
    (tmp_path / "root.json").write_text(json.dumps(keys), encoding="utf-8")
    capsys.readouterr()
    out = run(capsys, "animate", "solve", str(traj), "--root", str(tmp_path / "root.json"), "--model", "hand-right",
              "--key-frames", "2,6,10", "--out", str(tmp_path / "s.json"))  # fmt: skip
    assert [f["frame"] for f in out["frames"]] == [2, 6, 10]
    assert set(out["frames"][1]["residual_m"]) == {"r_thumb_distal_tip", "r_index_distal_tip"}
    solved = load_animation(tmp_path / "s.json")
    assert solved.frame_count == 11 and solved.fps == 50  # samples sit at their frames: 0 and 1 have no goal
    assert solved.root is not None and solved.root.times_s.tolist() == anim.root.times_s.tolist()
    hand = load_model("hand-right")
    poses = solved.frames(hand)
    reached = Kinematics(hand).tips(poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz))
    assert np.abs(reached[[2, 6, 10]][:, :2] - tips[[2, 6, 10]][:, :2]).max() < 2e-3
    assert (
        main(
            [
                "animate",
                "solve",
                str(traj),
                "--model",
                "hand-right",
                "--key-frames",
                "0",
                "--out",
                str(tmp_path / "x.json"),
            ]
        )
        == 1
    )
    assert "frame 0 has no tracked feature" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("sample_args", "message"),
    [
        (["--sample-frames", "2:10:0.5", "--fps", "50"], "expected whole, non-negative frames"),
        (
            ["--sample-frames", "2:10"],
            "fps = None: expected a frame rate (a `features sample` file has one when sampled with --fps)",
        ),
    ],
)
def test_solve_refuses_a_sample_file_it_cannot_key(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, sample_args: list[str], message: str
) -> None:
    project, _ = _sampled_project(tmp_path, grasp(frames=11))
    cams = ["--left", str(tmp_path / "left.cam.json"), "--right", str(tmp_path / "right.cam.json")]
    traj = tmp_path / "traj.json"
    assert main(["features", "sample", str(project), *sample_args, "--out", str(traj), *cams]) == 0
    capsys.readouterr()
    assert main(["animate", "solve", str(traj), "--model", "hand-right", "--out", str(tmp_path / "x.json")]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_retarget_and_export(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    src = tmp_path / "grasp.json"
    save_animation(grasp(), src)
    report = run(capsys, "animate", "retarget", str(src), "--model", "gripper", "--out", str(tmp_path / "g.json"))
    assert report["missing"] == [] and report["extra"] == []
    assert {c["dof"] for c in report["clamped"]} >= {"r_index_flexion3"}
    left = run(
        capsys,
        "animate",
        "retarget",
        str(src),
        "--model",
        "hand-left",
        "--rename-prefix",
        "r_:l_",
        "--out",
        str(tmp_path / "l.json"),
    )
    assert left["missing"] == [] and left["mapped"][0] == "l_wrist_flexion"
    out = run(
        capsys, "animate", "export", str(tmp_path / "g.json"), "--model", "gripper", "--out", str(tmp_path / "g.glb")
    )
    assert out["frames"] == 51 and (tmp_path / "g.glb").stat().st_size > 0


def test_warp_commands(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    src = tmp_path / "grasp.json"
    save_animation(grasp(), src)
    out = run(capsys, "warp", "time", str(src), "--scale", "1.5", "--out", str(tmp_path / "slow.json"))
    assert out["new_frames"] == 76 and out["scale"] == 1.5
    out = run(capsys, "warp", "time", str(src), "--curve", "0:0,0.5:0.2,1.2:1", "--out", str(tmp_path / "w.json"))
    assert out["new_frames"] == 61 and out["min_speed"] >= 0
    out = run(
        capsys, "warp", "motion", str(src), "--dof", "r_index_flexion1", "--dof", "r_middle_flexion1",
        "--offset", "0.2:0,0.5:-0.4", "--offset", "0.9:0", "--model", "hand-right", "--out", str(tmp_path / "m.json"),
    )  # fmt: skip
    assert out["dofs"] == ["r_index_flexion1", "r_middle_flexion1"] and out["max_offset_rad"] == pytest.approx(0.4)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["warp", "time", "SRC", "--out", "x.json"], "give exactly one of --scale or --curve"),
        (["warp", "time", "SRC", "--curve", "0:0,1", "--out", "x.json"], "expected A:B pairs"),
        (["warp", "motion", "SRC", "--dof", "r_index_flexion1", "--out", "x.json"], "give at least one --offset"),
        (
            ["animate", "retarget", "SRC", "--model", "gripper", "--rename-prefix", "r_", "--out", "x.json"],
            "expected OLD:NEW",
        ),
        (
            ["animate", "new", "--model", "hand-right", "--fps", "50", "--out", "x.json"],
            "give --frame-count or --duration-s",
        ),
        (["animate", "show", "missing.json"], "reading animation 'missing.json'"),
    ],
)
def test_refusals_are_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], message: str
) -> None:
    src = tmp_path / "grasp.json"
    save_animation(grasp(), src)
    argv = [
        str(src) if a == "SRC" else str(tmp_path / a) if a.endswith(".json") and a != "missing.json" else a
        for a in argv
    ]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
