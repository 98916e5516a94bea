"""Skins: checked data, linear and dual-quaternion blending, FK/IK on a skinned model, glTF round trip."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from authoring.errors import ModelError
from authoring.ik.cost import CostParams, IKProblem
from authoring.ik.solve import solve
from authoring.model.fk import Kinematics
from authoring.model.gltf_io import read_gltf_document
from authoring.model.graph import MeshData, Node, NodeGraph
from authoring.model.library import load_model, save_model
from authoring.model.rotations import rigid_transform
from authoring.model.skin import Skin, dual_quaternions, skin_matrices, skin_vertices
from tests.authoring.model.tube import tube_model


def _posed(model, q, method="linear"):  # type: ignore[no-untyped-def]
    kin = Kinematics(model)
    mesh = model.graph.node("tube_skin").mesh
    world = kin.world(np.asarray(q, dtype=float))
    points, _ = skin_vertices(
        mesh.skin, mesh.vertices_m, skin_matrices(mesh.skin, world, kin.node_names), method=method
    )
    return mesh, points[0]


def _volume(mesh: MeshData, vertices: np.ndarray) -> float:
    return float(trimesh.Trimesh(vertices=vertices, faces=mesh.faces, process=False).volume)


@pytest.mark.parametrize("method", ["linear", "dual-quaternion"])
def test_the_bind_pose_and_rigid_motions_keep_the_mesh(method: str) -> None:
    model = tube_model()
    mesh, rest = _posed(model, [0.0, 0.0], method)
    np.testing.assert_allclose(rest, mesh.vertices_m, atol=1e-12)
    kin = Kinematics(model)
    root = rigid_transform([0.1, -0.2, 0.3], [0.8, 0.1, -0.5, 0.3])
    world = kin.world(np.zeros(2), root)
    moved, _ = skin_vertices(mesh.skin, mesh.vertices_m, skin_matrices(mesh.skin, world, kin.node_names), method=method)
    np.testing.assert_allclose(moved[0], mesh.vertices_m @ root[:3, :3].T + root[:3, 3], atol=1e-12)


@pytest.mark.parametrize("method", ["linear", "dual-quaternion"])
def test_a_bent_joint_carries_the_far_end_with_its_bone(method: str) -> None:
    model = tube_model()
    mesh, bent = _posed(model, [math.radians(60), 0.0], method)
    far = mesh.vertices_m[:, 1] > 0.055  # weighted to `bend` only
    tip = Kinematics(model).tips([math.radians(60), 0.0])[0, 0]
    cap = len(mesh.vertices_m) - 1  # the centre of the far cap sits on the tip node
    np.testing.assert_allclose(bent[cap], tip, atol=1e-12)
    near = mesh.vertices_m[:, 1] < 0.025
    np.testing.assert_allclose(bent[near], mesh.vertices_m[near], atol=1e-12)
    assert np.all(bent[far, 2] > mesh.vertices_m[far, 2] + 0.005)  # +X flexion swings +Y towards +Z


def test_dual_quaternions_keep_a_twisted_joint_that_linear_blending_collapses() -> None:
    model = tube_model()
    rest = _volume(*_posed(model, [0.0, 0.0]))
    lbs = _volume(*_posed(model, [0.0, math.radians(170)], "linear"))
    dqs = _volume(*_posed(model, [0.0, math.radians(170)], "dual-quaternion"))
    assert lbs < 0.9 * rest  # the candy wrapper
    assert dqs == pytest.approx(rest, rel=0.02)


def test_dual_quaternion_blending_of_one_joint_is_its_matrix_scale_included() -> None:
    m = rigid_transform([0.01, 0.02, -0.03], [0.6, -0.2, 0.7, 0.1])
    m[:3, :3] *= 2.0
    real, _, scale = dual_quaternions(m)
    assert scale == pytest.approx(2.0) and np.linalg.norm(real) == pytest.approx(1.0)
    points = np.random.default_rng(3).normal(size=(20, 3))
    skin = Skin(joints=("a",), inverse_binds=np.eye(4)[None], vertex_joints=np.zeros((20, 4), dtype=np.int64),
                vertex_weights=np.tile([1.0, 0.0, 0.0, 0.0], (20, 1)))  # fmt: skip
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    moved, turned = skin_vertices(skin, points, m[None, None], method="dual-quaternion", normals=normals)
    np.testing.assert_allclose(moved[0], points @ m[:3, :3].T + m[:3, 3], atol=1e-12)
    np.testing.assert_allclose(turned[0], normals @ (m[:3, :3] / 2.0).T, atol=1e-12)


def test_fk_and_ik_drive_the_joints_of_a_skinned_model() -> None:
    model = tube_model()
    goal = Kinematics(model).tips([0.7, 0.3])[0, 0]
    result = solve(IKProblem(model, {"tip": goal}, params=CostParams(prior_weight=0.0)), solver="fast")
    assert result.residual_m["tip"] < 1e-5
    _, bent = _posed(model, result.dofs_rad)
    assert np.linalg.norm(bent[-1] - goal) < 1e-5  # the far cap's centre


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"vertex_weights": -1.0}, "non-negative"),
        ({"vertex_joints": 5}, "expected indices from 0 to 1"),
        ({"vertex_weights": 0.0}, "vertex 0 has no weight"),
        ({"inverse_binds": np.zeros((2, 4, 4))}, "affine"),
    ],
)
def test_bad_skins_are_refused_with_what_is_allowed(change: dict, message: str) -> None:
    skin = tube_model().graph.node("tube_skin").mesh.skin
    values = {"joints": skin.joints, "inverse_binds": skin.inverse_binds, "vertex_joints": skin.vertex_joints.copy(),
              "vertex_weights": skin.vertex_weights.copy()}  # fmt: skip
    for key, value in change.items():
        if key == "inverse_binds":
            values[key] = value
        else:
            values[key][0] = value
    with pytest.raises(ModelError, match=message):
        Skin(**values)


def test_a_skin_joint_must_be_a_node_of_the_graph() -> None:
    mesh = tube_model().graph.node("tube_skin").mesh
    renamed = MeshData(vertices_m=mesh.vertices_m, faces=mesh.faces, skin=mesh.skin.renamed({"bend": "elbow"}))
    with pytest.raises(ModelError, match="skin: joint 'elbow' is not a node of the graph"):
        NodeGraph(nodes=(Node(name="base", parent=None), Node(name="skin", parent=None, mesh=renamed)))


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_skins_survive_a_gltf_round_trip(tmp_path: Path, suffix: str) -> None:
    model = tube_model(color=(0.9, 0.6, 0.5, 1.0))
    path, _ = save_model(model, tmp_path / f"tube{suffix}")
    doc, _ = read_gltf_document(path)
    assert len(doc["skins"]) == 1 and {"JOINTS_0", "WEIGHTS_0"} <= set(doc["meshes"][0]["primitives"][0]["attributes"])
    back = load_model(path)
    a, b = model.graph.node("tube_skin").mesh, back.graph.node("tube_skin").mesh
    assert b.skin is not None and b.skin.joints == ("base", "bend")
    np.testing.assert_allclose(b.vertices_m, a.vertices_m, atol=1e-7)
    np.testing.assert_array_equal(b.faces, a.faces)
    np.testing.assert_array_equal(b.skin.vertex_joints, a.skin.vertex_joints)
    np.testing.assert_allclose(b.skin.vertex_weights, a.skin.vertex_weights, atol=1e-7)
    np.testing.assert_allclose(b.skin.inverse_binds, a.skin.inverse_binds, atol=1e-7)
    np.testing.assert_allclose(_posed(back, [0.5, 0.2])[1], _posed(model, [0.5, 0.2])[1], atol=1e-6)
    # The colour is linear light in the file, as glTF says (IEC 61966-2-1 decoding), and the same read back.
    srgb = np.array(a.color_rgba[:3])
    linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    (material,) = doc["materials"]
    np.testing.assert_allclose(material["pbrMetallicRoughness"]["baseColorFactor"], [*linear, 1.0], rtol=1e-12)
    np.testing.assert_allclose(b.color_rgba, a.color_rgba, rtol=1e-12)


def test_more_than_four_influences_keep_the_four_heaviest(tmp_path: Path) -> None:
    path, _ = save_model(tube_model(), tmp_path / "tube.gltf")
    doc = json.loads(path.read_text())
    attributes = doc["meshes"][0]["primitives"][0]["attributes"]
    attributes["JOINTS_1"], attributes["WEIGHTS_1"] = attributes["JOINTS_0"], attributes["WEIGHTS_0"]
    path.write_text(json.dumps(doc))
    skin = load_model(path).graph.node("tube_skin").mesh.skin
    assert skin is not None
    mixed = np.flatnonzero(np.abs(skin.vertex_weights[:, 0] - 0.5) < 0.2)[0]
    np.testing.assert_allclose(np.sort(skin.vertex_weights[mixed])[::-1].sum(), 1.0)


def test_a_skin_naming_an_unnamed_node_is_an_error_naming_the_file(tmp_path: Path) -> None:
    path, _ = save_model(tube_model(), tmp_path / "tube.gltf")
    doc = json.loads(path.read_text())
    del doc["nodes"][doc["skins"][0]["joints"][1]]["name"]
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match=r"tube\.gltf.*skin joint \d+: expected a named node"):
        load_model(path)
