"""The built-in hands and gripper: names, structure, limits and citations, anatomy, geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from authoring.model.dofs import builtin_dof_table, dof_table_to_dict
from authoring.model.fk import Kinematics
from authoring.model.hand import HAND_LENGTH_M, mirror_model, right_hand
from authoring.model.library import load_model

FINGERS = ("index", "middle", "ring", "pinky")


def test_right_hand_has_the_h_anim_joints_and_mpeg4_dofs() -> None:
    hand = load_model("hand-right")
    nodes = set(hand.graph.names)
    expected = {"r_wrist", "r_thumb1", "r_thumb2", "r_thumb3"} | {f"r_{f}{k}" for f in FINGERS for k in range(4)}
    assert expected <= nodes
    assert hand.tips == tuple(f"r_{f}_distal_tip" for f in ("thumb", *FINGERS))
    names = set(hand.dofs.names)
    assert {"r_wrist_flexion", "r_wrist_pivot"} <= names
    assert {"r_thumb_flexion1", "r_thumb_pivot1", "r_thumb_twisting1", "r_thumb_flexion2", "r_thumb_flexion3"} <= names
    for f in FINGERS:
        assert {f"r_{f}_pivot1", f"r_{f}_flexion1", f"r_{f}_flexion2", f"r_{f}_flexion3"} <= names
    assert len(hand.dofs) >= 20


def test_limits_are_anatomical_and_cited() -> None:
    hand = load_model("hand-right")
    deg = {d.name: (math.degrees(d.min_rad), math.degrees(d.max_rad)) for d in hand.dofs.dofs}
    assert deg["r_index_flexion1"] == pytest.approx((-45, 90))
    assert deg["r_index_flexion2"] == pytest.approx((0, 100))
    assert deg["r_index_flexion3"] == pytest.approx((0, 80))
    assert deg["r_index_pivot1"] == pytest.approx((-20, 20))
    assert deg["r_thumb_flexion3"] == pytest.approx((-15, 80))
    text = " ".join(hand.dofs.sources)
    assert "Rijpkema" in text and "Buchholz" in text and "Cooney" in text
    assert all(d.source for d in hand.dofs.dofs)


def test_left_table_file_is_the_mirrored_right_table() -> None:
    mirrored = mirror_model(right_hand(), name="hand-left")
    shipped = builtin_dof_table("hand-left.dofs.toml")
    a, b = dof_table_to_dict(mirrored.dofs), dof_table_to_dict(shipped)
    assert a["tips"] == b["tips"]
    for da, db in zip(a["dof"], b["dof"], strict=True):
        assert da["name"] == db["name"] and da["node"] == db["node"]
        np.testing.assert_allclose(da["axis"], db["axis"], atol=1e-12)
        for key in ("min_deg", "max_deg", "rest_deg", "sigma_deg"):
            assert da[key] == pytest.approx(db[key])


def test_left_hand_is_the_mirror_image_of_the_right() -> None:
    right, left = load_model("hand-right"), load_model("hand-left")
    q = np.random.default_rng(11).uniform(*right.dofs.limits())
    tr = Kinematics(right).tips(q)[0]
    tl = Kinematics(left).tips(q)[0]
    np.testing.assert_allclose(tl, tr * [-1, 1, 1], atol=1e-14)


def test_flexion_bends_towards_the_palm_and_pivot_towards_the_thumb() -> None:
    hand = load_model("hand-right")
    kin = Kinematics(hand, nodes="tips")
    rest = np.zeros(len(hand.dofs))
    base = kin.tips(rest)[0]
    for k, f in enumerate(FINGERS, start=1):
        flexed = rest.copy()
        flexed[hand.dofs.index(f"r_{f}_flexion1")] = 0.5
        assert kin.tips(flexed)[0, k, 2] > base[k, 2] + 0.02  # +Z is palmar
        spread = rest.copy()
        spread[hand.dofs.index(f"r_{f}_pivot1")] = 0.3
        assert kin.tips(spread)[0, k, 0] > base[k, 0] + 0.01  # +X is radial (thumb side)


def test_proportions_are_an_adult_hand() -> None:
    hand = load_model("hand-right")
    tips = Kinematics(hand).tips(np.zeros(len(hand.dofs)))[0]
    middle_length = tips[hand.tips.index("r_middle_distal_tip"), 1]
    assert middle_length == pytest.approx(HAND_LENGTH_M, rel=0.05)
    index_x, pinky_x = tips[1, 0], tips[4, 0]
    assert 0.06 < index_x - pinky_x < 0.11  # finger spread of a relaxed adult hand


def test_the_gripper_is_solid_and_covers_every_segment() -> None:
    model = load_model("gripper")  # rigid parts; the hands' skin has its own tests (test_hand_skin.py)
    meshes = [n for n in model.graph.nodes if n.mesh is not None]
    assert len(meshes) >= 16
    for node in meshes:
        assert node.mesh is not None
        m = trimesh.Trimesh(vertices=node.mesh.vertices_m, faces=node.mesh.faces, process=False)
        assert m.is_watertight, node.name
        assert m.volume > 1e-7, node.name  # shaped solids, not sticks


def test_gripper_shares_the_hand_names_but_not_its_structure() -> None:
    hand, grip = load_model("hand-right"), load_model("gripper")
    assert grip.dofs.names == hand.dofs.names
    assert grip.tips == hand.tips
    assert set(grip.graph.names).isdisjoint({"r_wrist", "r_index1", "r_thumb1"})
    narrower = [
        d.name
        for d, h in zip(grip.dofs.dofs, hand.dofs.dofs, strict=True)
        if d.max_rad - d.min_rad < h.max_rad - h.min_rad
    ]
    assert "r_index_flexion1" in narrower
