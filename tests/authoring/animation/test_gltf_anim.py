"""glTF animation export, checked by re-composing the written node transforms frame by frame."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh

from authoring.animation.gltf_anim import export_gltf_animation
from authoring.animation.tracks import Animation
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.model import Model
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


def _check_tips(model: Model, anim: Animation, doc: dict, channels: dict, frames: tuple[int, ...]) -> None:  # type: ignore[type-arg]
    """The file's tips at `frames` (of 25 fps) are where the animation's sampled poses put them."""
    poses = anim.frames(model, 25.0)
    tips = Kinematics(model).tips(poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz))
    for f in frames:
        np.testing.assert_allclose(channels[model.graph.nodes[0].name]["times"][f], f / 25.0, atol=1e-6)
        world = world_of(doc, channels, f)
        got = np.array([world[t][:3, 3] for t in model.tips])
        np.testing.assert_allclose(got, tips[f], atol=2e-6)  # float32 in the file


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
    _check_tips(model, anim, doc, channels, (0, 10, 25))
    scene = trimesh.load_scene(path)
    assert set(model.graph.names) <= set(scene.graph.nodes)


def test_per_key_tension_continuity_and_bias_are_baked_into_the_frames(tmp_path: Path) -> None:
    model, anim = load_model("hand-right"), grasp()
    per_key = {"interpolation": "kochanek-bartels", "tension": [0.0, 0.8, -0.5], "continuity": [0.0, -0.6, 0.0],
               "bias": [0.3, 0.5, 0.0]}  # fmt: skip
    shaped = replace(anim, dofs={n: replace(t, **per_key) for n, t in anim.dofs.items()})  # type: ignore[arg-type]
    export_gltf_animation(model, shaped, tmp_path / "kb.glb", fps=25.0)
    doc, channels = read_gltf_animation(tmp_path / "kb.glb")
    _check_tips(model, shaped, doc, channels, (3, 7, 10, 16, 22))
    plain = anim.frames(model, 25.0).dofs_rad
    assert np.max(np.abs(shaped.frames(model, 25.0).dofs_rad - plain)) > 0.05  # the per-key values shape the curve


def test_step_samplers(tmp_path: Path) -> None:
    export_gltf_animation(load_model("hand-right"), grasp(), tmp_path / "a.glb", interpolation="STEP")
    doc, _ = read_gltf_animation(tmp_path / "a.glb")
    assert {s["interpolation"] for s in doc["animations"][0]["samplers"]} == {"STEP"}
