"""The built-in hands' skin: one closed surface, sound weights, tips on the pulp, joints that keep their
volume, fingers that stay out of each other, and a left hand that mirrors the right."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from authoring.animation.pose_animations import fist_animation
from authoring.errors import ModelError
from authoring.model.fk import Kinematics
from authoring.model.hand import SKIN_NODE, right_hand
from authoring.model.library import load_model
from authoring.model.poses import pose_dofs
from authoring.model.skin_checks import joint_volumes_m3, penetration_m, posed_skin, tip_distances_m

FINGERS = ("index", "middle", "ring", "pinky")
# Share of a joint region's volume a blending may lose over random poses. Measured (60 poses, seed 9):
# with linear blending PIP, DIP and the thumb's MCP and IP keep 75-94%, with dual quaternions 95-99%;
# the finger MCPs and the thumb's CMC, whose regions take in the palm's skin folding under 45 degrees
# of hyperextension, keep 49-81% either way.
MAX_VOLUME_LOSS = {("linear", "base"): 0.55, ("linear", "other"): 0.30,
                   ("dual-quaternion", "base"): 0.55, ("dual-quaternion", "other"): 0.10}  # fmt: skip
MAX_PENETRATION_M = 0.0015  # fingers pressed together in the fist: the soft tissue's give, not passing through
MAX_TIP_OFF_SURFACE_M = 0.001


def _random_poses(model, count: int, seed: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    lo, hi = model.dofs.limits()
    return np.random.default_rng(seed).uniform(lo, hi, size=(count, len(lo)))


@pytest.mark.parametrize("name", ["hand-right", "hand-left"])
def test_the_skin_is_one_closed_surface_at_rest(name: str) -> None:
    model = load_model(name)
    skinned = [n for n in model.graph.nodes if n.mesh is not None and n.mesh.skin is not None]
    assert [n.name for n in skinned] == [name[5] + SKIN_NODE[1:]]
    mesh = skinned[0].mesh
    assert mesh is not None
    tm = trimesh.Trimesh(vertices=mesh.vertices_m, faces=mesh.faces, process=False)
    assert tm.is_watertight and tm.is_winding_consistent and tm.volume > 0
    assert tm.euler_number == 2  # one sphere-like surface: no handle, no hole
    assert len(tm.split(only_watertight=False)) == 1
    assert 2.0e-4 < tm.volume < 5.0e-4  # 200-500 ml: a hand with a stub of forearm
    nails = [n for n in model.graph.nodes if n.mesh is not None and n.mesh.skin is None]
    assert sorted(n.name[2:] for n in nails) == ["index3", "middle3", "pinky3", "ring3", "thumb3"]
    for node in nails:
        assert node.mesh is not None
        nail = trimesh.Trimesh(vertices=node.mesh.vertices_m, faces=node.mesh.faces, process=False)
        assert nail.is_watertight and nail.volume > 5e-9, node.name


def test_weights_are_non_negative_sum_to_one_and_reach_every_joint() -> None:
    model = right_hand()
    skin = model.graph.node(SKIN_NODE).mesh.skin  # type: ignore[union-attr]
    assert skin is not None
    assert np.all(skin.vertex_weights >= 0)
    np.testing.assert_allclose(skin.vertex_weights.sum(axis=1), 1.0, atol=1e-12)
    held = {skin.joints[j] for j in np.unique(skin.vertex_joints[skin.vertex_weights > 0.5])}
    assert {d.node for d in model.dofs.dofs} <= held  # every DOF moves skin of its own


def test_the_skin_spans_the_hand_it_is_built_on() -> None:
    model = right_hand()
    mesh = model.graph.node(SKIN_NODE).mesh
    assert mesh is not None
    tips = Kinematics(model).tips(np.zeros(len(model.dofs)))[0]
    middle_tip_y = float(mesh.vertices_m[:, 1].max())
    assert middle_tip_y == pytest.approx(0.187, abs=0.003)  # wrist joint to fingertip: the hand length
    across = mesh.vertices_m[np.abs(mesh.vertices_m[:, 1] - 0.075) < 0.003]  # across the metacarpal heads
    palm = across[across[:, 0] < 0.05]  # without the thumb
    assert 0.072 < np.ptp(palm[:, 0]) < 0.095  # hand breadth (76 mm; adult medians 75-85 mm)
    assert np.all(tips[:, 2] > 0.004)  # the tips are on the palmar side of the fingertips (the pulp)


def test_tips_lie_on_the_skin_in_every_pose() -> None:
    model = right_hand()
    poses = np.concatenate(
        [_random_poses(model, 60, seed=5), pose_dofs(model, "fist")[None], pose_dofs(model, "rest")[None]]
    )
    for method in ("linear", "dual-quaternion"):
        distance = tip_distances_m(model, poses, method)  # type: ignore[arg-type]
        assert distance.max() <= MAX_TIP_OFF_SURFACE_M, method


def test_no_joint_region_collapses_over_random_poses() -> None:
    model = right_hand()
    joints = [f"r_thumb{k}" for k in (1, 2, 3)] + [f"r_{f}{k}" for f in FINGERS for k in (1, 2, 3)]
    rest = joint_volumes_m3(model, np.zeros((1, len(model.dofs))), joints)[0]
    assert np.all(rest > 0)
    poses = _random_poses(model, 60, seed=9)
    for method in ("linear", "dual-quaternion"):
        ratio = joint_volumes_m3(model, poses, joints, method) / rest  # type: ignore[arg-type]
        for joint, worst in zip(joints, ratio.min(axis=0), strict=True):
            kind = "base" if joint.endswith("1") else "other"
            assert worst >= 1.0 - MAX_VOLUME_LOSS[method, kind], f"{method}: {joint} keeps {worst:.0%} of its volume"
    twisted = np.zeros((1, len(model.dofs)))
    twisted[0, model.dofs.index("r_thumb_twisting1")] = model.dofs.limits()[1][model.dofs.index("r_thumb_twisting1")]
    dq = joint_volumes_m3(model, twisted, joints, "dual-quaternion") / rest
    assert dq.min() > 0.95  # the twisting thumb keeps its volume with dual quaternions


@pytest.mark.parametrize(("digit", "other"), [("index", "middle"), ("middle", "index"), ("middle", "ring"), ("ring", "middle"),
                                              ("ring", "pinky"), ("pinky", "ring"), ("thumb", "index"), ("thumb", "middle"),
                                              ("index", "thumb")])  # fmt: skip
def test_fingers_do_not_pass_through_each_other_from_rest_to_fist(digit: str, other: str) -> None:
    model = right_hand()
    poses = fist_animation(model, frames=13).frames(model).dofs_rad
    assert penetration_m(model, poses, digit, other).max() <= MAX_PENETRATION_M
    _, vertices, _ = posed_skin(model, poses[-1:])
    assert np.ptp(vertices[0][:, 1]) < 0.16  # and the fist is closed: the fingers no longer stick out


def test_the_left_skin_mirrors_the_right() -> None:
    right, left = load_model("hand-right"), load_model("hand-left")
    q = _random_poses(right, 3, seed=2)
    _, vr, _ = posed_skin(right, q)
    _, vl, _ = posed_skin(left, q)
    np.testing.assert_allclose(vl, vr * [-1, 1, 1], atol=1e-12)
    assert tip_distances_m(left, q).max() <= MAX_TIP_OFF_SURFACE_M


def test_the_built_in_hand_is_built_once_and_shared() -> None:
    assert (
        right_hand().graph is right_hand().graph
    )  # the skin is generated once per process (benchmarks/skin.py times it)
    assert load_model("hand-left").graph is load_model("hand-left").graph


def test_named_poses_stay_within_each_models_limits() -> None:
    for name in ("hand-right", "hand-left", "gripper"):
        model = load_model(name)
        lo, hi = model.dofs.limits()
        fist = pose_dofs(model, "fist")
        assert np.all((lo <= fist) & (fist <= hi)) and not np.allclose(fist, pose_dofs(model, "rest"))
    with pytest.raises(ModelError, match="pose 'open': expected one of rest, fist"):
        pose_dofs(right_hand(), "open")
