"""glTF animation export, checked by re-composing the written node transforms frame by frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from authoring.animation.gltf_anim import export_gltf_animation
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.rotations import matrix_from_quaternion, rigid_transform
from tests.authoring.animation.gltf_readback import read_gltf_animation
from tests.authoring.animation.samples import grasp


def node_matrix(node: dict, frame: int, channels: dict[str, np.ndarray] | None) -> np.ndarray:  # type: ignore[type-arg]
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T  # glTF stores column-major
    t = np.array(node.get("translation", [0, 0, 0]), dtype=np.float64)
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    q = np.array([w, x, y, z])
    s = np.array(node.get("scale", [1, 1, 1]), dtype=np.float64)
    if channels is not None:
        t = channels.get("translation", t[None])[frame] if "translation" in channels else t
        q = channels["rotation"][frame] if "rotation" in channels else q
    m = np.eye(4)
    m[:3, :3] = matrix_from_quaternion(q) * s
    m[:3, 3] = t
    return m


def world_of(doc: dict, channels: dict, frame: int) -> dict[str, np.ndarray]:  # type: ignore[type-arg]
    nodes = doc["nodes"]
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    out: dict[int, np.ndarray] = {}

    def world(i: int) -> np.ndarray:
        if i not in out:
            local = node_matrix(nodes[i], frame, channels.get(nodes[i].get("name")))
            out[i] = local if i not in parent else world(parent[i]) @ local
        return out[i]

    return {n["name"]: world(i) for i, n in enumerate(nodes)}


@pytest.mark.parametrize(("name", "suffix"), [("hand-right", ".glb"), ("gripper", ".gltf")])
def test_exported_animation_reproduces_the_forward_kinematics(tmp_path: Path, name: str, suffix: str) -> None:
    model = load_model(name)
    anim = grasp()
    path = tmp_path / f"anim{suffix}"
    frames = export_gltf_animation(model, anim, path, fps=25.0)
    assert frames == 26
    doc, channels = read_gltf_animation(path)
    (animation,) = doc["animations"]
    assert {s["interpolation"] for s in animation["samplers"]} == {"LINEAR"}
    poses = anim.frames(model, 25.0)
    tips = Kinematics(model).tips(poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz))
    for f in (0, 10, 25):
        np.testing.assert_allclose(channels[model.graph.nodes[0].name]["times"][f], f / 25.0, atol=1e-6)
        world = world_of(doc, channels, f)
        got = np.array([world[t][:3, 3] for t in model.tips])
        np.testing.assert_allclose(got, tips[f], atol=2e-6)  # float32 in the file
    scene = trimesh.load_scene(path)
    assert set(model.graph.names) <= set(scene.graph.nodes)


def test_step_samplers(tmp_path: Path) -> None:
    export_gltf_animation(load_model("hand-right"), grasp(), tmp_path / "a.glb", interpolation="STEP")
    doc, _ = read_gltf_animation(tmp_path / "a.glb")
    assert {s["interpolation"] for s in doc["animations"][0]["samplers"]} == {"STEP"}
