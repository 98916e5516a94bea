"""Forward kinematics against hand-computed transforms, batched poses, and the analytic derivatives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from authoring.errors import ModelError
from authoring.model.dofs import Dof, DofTable
from authoring.model.fk import Kinematics
from authoring.model.graph import Node, NodeGraph
from authoring.model.library import load_model
from authoring.model.model import Model
from authoring.model.rotations import rigid_transform

L1, L2 = 0.05, 0.03


def translation(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def planar_arm() -> Model:
    """Two links in the x-y plane rotating about +z: the textbook 2R arm."""
    graph = NodeGraph(
        nodes=(
            Node(name="base", parent=None),
            Node(name="elbow", parent="base", parent_from_node=translation(L1)),
            Node(name="tip", parent="elbow", parent_from_node=translation(L2)),
        )
    )
    dofs = DofTable(
        name="arm",
        dofs=(
            Dof(name="shoulder", node="base", axis=(0, 0, 1), min_rad=-3, max_rad=3, rest_rad=0, sigma_rad=1),
            Dof(name="elbow", node="elbow", axis=(0, 0, 2), min_rad=-3, max_rad=3, rest_rad=0, sigma_rad=1),
        ),
        tips=("tip", "elbow"),
    )
    return Model(name="arm", graph=graph, dofs=dofs)


def test_planar_arm_matches_the_closed_form() -> None:
    kin = Kinematics(planar_arm())
    q1, q2 = 0.4, -1.1
    tips = kin.tips([q1, q2])[0]
    expected_tip = [L1 * math.cos(q1) + L2 * math.cos(q1 + q2), L1 * math.sin(q1) + L2 * math.sin(q1 + q2), 0.0]
    np.testing.assert_allclose(tips[0], expected_tip, atol=1e-15)
    np.testing.assert_allclose(tips[1], [L1 * math.cos(q1), L1 * math.sin(q1), 0.0], atol=1e-15)


def test_root_pose_moves_and_turns_the_whole_model() -> None:
    kin = Kinematics(planar_arm())
    half = math.sqrt(0.5)
    root = rigid_transform([1.0, 2.0, 3.0], [half, half, 0.0, 0.0])  # 90 degrees about +x: y -> z
    tip = kin.tips([0.5 * math.pi, 0.0], root)[0, 0]
    np.testing.assert_allclose(tip, [1.0, 2.0, 3.0 + L1 + L2], atol=1e-12)


def test_two_dofs_on_one_node_apply_in_table_order() -> None:
    graph = NodeGraph(
        nodes=(Node(name="j", parent=None), Node(name="t", parent="j", parent_from_node=translation(0, 1, 0)))
    )
    dofs = DofTable(
        name="gimbal",
        dofs=(
            Dof(name="a", node="j", axis=(1, 0, 0), min_rad=-3, max_rad=3, rest_rad=0, sigma_rad=1),
            Dof(name="b", node="j", axis=(0, 0, 1), min_rad=-3, max_rad=3, rest_rad=0, sigma_rad=1),
        ),
        tips=("t",),
    )
    kin = Kinematics(Model(name="gimbal", graph=graph, dofs=dofs))
    a, b = 0.3, 0.7
    # R = Rx(a) @ Rz(b); Rz(b) (0,1,0) = (-sin b, cos b, 0); then Rx(a).
    expected = [-math.sin(b), math.cos(b) * math.cos(a), math.cos(b) * math.sin(a)]
    np.testing.assert_allclose(kin.tips([a, b])[0, 0], expected, atol=1e-15)


def test_batched_poses_equal_one_at_a_time() -> None:
    model = load_model("hand-right")
    kin = Kinematics(model)
    lo, hi = model.dofs.limits()
    poses = np.random.default_rng(3).uniform(lo, hi, size=(17, len(lo)))
    batch = kin.world(poses)
    for i, q in enumerate(poses):
        np.testing.assert_allclose(batch[i], kin.world(q)[0], atol=1e-15)


def naive_world(model: Model, q: np.ndarray) -> dict[str, np.ndarray]:
    from authoring.model.rotations import axis_angle_matrix

    world: dict[str, np.ndarray] = {}
    for node in model.graph.nodes:
        local = node.parent_from_node.copy()
        for j, d in enumerate(model.dofs.dofs):
            if d.node == node.name:
                r = np.eye(4)
                r[:3, :3] = axis_angle_matrix(np.array(d.axis), q[j])
                local = local @ r
        world[node.name] = local if node.parent is None else world[node.parent] @ local
    return world


@pytest.mark.parametrize("name", ["hand-right", "hand-left", "gripper"])
def test_builtin_models_match_a_node_by_node_reference(name: str) -> None:
    model = load_model(name)
    q = np.random.default_rng(5).uniform(*model.dofs.limits())
    ref = naive_world(model, q)
    kin = Kinematics(model)
    for i, node in enumerate(kin.node_names):
        np.testing.assert_allclose(kin.world(q)[0, i], ref[node], atol=1e-14)
    tips_only = Kinematics(model, nodes="tips")
    np.testing.assert_allclose(tips_only.tips(q)[0], [ref[t][:3, 3] for t in model.tips], atol=1e-14)


@pytest.mark.parametrize("name", ["hand-right", "gripper"])
def test_jacobian_and_second_derivatives_match_finite_differences(name: str) -> None:
    model = load_model(name)
    kin = Kinematics(model, nodes="tips")
    rng = np.random.default_rng(7)
    q = rng.uniform(*model.dofs.limits())
    root = rigid_transform([0.1, -0.2, 0.4], [0.9, 0.1, -0.3, 0.2])
    _, jac, axes = kin.derivatives(q, root)
    weights = rng.normal(size=(1, len(model.tips), 3))
    hess = kin.weighted_hessian(jac, axes, weights)[0]
    eps = 1e-6
    for j in range(len(q)):
        step = np.zeros_like(q)
        step[j] = eps
        numeric = (kin.tips(q + step, root)[0] - kin.tips(q - step, root)[0]) / (2 * eps)
        np.testing.assert_allclose(jac[0, :, :, j], numeric, atol=1e-9)
        dj = (kin.tips_and_jacobian(q + step, root)[1][0] - kin.tips_and_jacobian(q - step, root)[1][0]) / (2 * eps)
        np.testing.assert_allclose(hess[:, j], np.einsum("tc,tcd->d", weights[0], dj), atol=1e-8)


def test_bad_shapes_are_refused_with_the_expected_shape() -> None:
    kin = Kinematics(planar_arm())
    with pytest.raises(ModelError, match=r"expected \(2,\) or \(P, 2\)"):
        kin.tips([0.1, 0.2, 0.3])
    with pytest.raises(ModelError, match=r"world_from_model shape \(3, 3\)"):
        kin.tips([0.1, 0.2], np.eye(3))
    with pytest.raises(ModelError, match="expected 'all' or 'tips'"):
        Kinematics(planar_arm(), nodes="some")  # type: ignore[arg-type]
