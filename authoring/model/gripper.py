"""A mechanical gripper with the default right hand's DOF and tip names, so one animation drives both.

Structure (not a hand): a flange and a wrist housing; four identical three-link jaws side by side on a
straight bar (no splay, equal link lengths), the two outer ones on tilting mounts that carry the
`r_ring0_flexion` / `r_pinky0_flexion` DOFs; an opposed thumb jaw on the closing (+Z) side. Links are
boxes with cylindrical pins at the joints, in brushed-metal grey. Frame as the hand: +Y distal, +Z the
closing side, origin at the wrist axis. The DOF table is `data/gripper.dofs.toml`.
"""

from __future__ import annotations

import math

import numpy as np

from authoring.model.dofs import builtin_dof_table
from authoring.model.graph import MeshData, Node, NodeGraph, make_transform
from authoring.model.model import Model
from authoring.model.shapes import box, cylinder, merged

__all__ = ["gripper"]

METAL = (0.62, 0.64, 0.68, 1.0)
DARK = (0.25, 0.26, 0.29, 1.0)
LINKS_M = (0.040, 0.030, 0.022)
JAW_X_M = {"index": 0.027, "middle": 0.009, "ring": -0.009, "pinky": -0.027}
LINK_W_M = 0.011


def _link(length_m: float) -> MeshData:
    """One jaw link along +Y with a pin across its proximal joint."""
    body = box((LINK_W_M, length_m, LINK_W_M), (0.0, 0.5 * length_m, 0.0), color=METAL)
    pin = cylinder(0.0045, LINK_W_M + 0.004, axis=0, center_m=(0.0, 0.0, 0.0), color=DARK)
    return merged([body, pin])


def _jaw(prefix: str, parent: str, base: np.ndarray, joints: tuple[str, str, str], tip: str) -> list[Node]:
    nodes = [Node(name=joints[0], parent=parent, parent_from_node=base, mesh=_link(LINKS_M[0]))]
    for k in (1, 2):
        rest = make_transform(translation=(0.0, LINKS_M[k - 1], 0.0))
        nodes.append(Node(name=joints[k], parent=joints[k - 1], parent_from_node=rest, mesh=_link(LINKS_M[k])))
    nodes.append(Node(name=tip, parent=joints[2], parent_from_node=make_transform(translation=(0.0, LINKS_M[2], 0.0))))
    return nodes


def _graph() -> NodeGraph:
    flange = cylinder(0.030, 0.010, axis=1, center_m=(0.0, -0.005, 0.0), color=DARK)
    housing = merged(
        [
            box((0.075, 0.045, 0.030), (0.0, 0.030, 0.0), color=METAL),
            cylinder(0.008, 0.034, axis=0, center_m=(0.0, 0.0, 0.0), color=DARK),
            box((0.080, 0.008, 0.016), (0.0, 0.054, 0.0), color=DARK),  # the bar carrying the jaws
        ]
    )
    nodes = [
        Node(name="mount", parent=None, mesh=flange),
        Node(name="wrist", parent="mount", mesh=housing),
    ]
    for finger, x in JAW_X_M.items():
        base = f"{finger}_base"
        nodes.append(Node(name=base, parent="wrist", parent_from_node=make_transform(translation=(x, 0.054, 0.0))))
        nodes += _jaw(
            finger, base, make_transform(translation=(0.0, 0.008, 0.0)),
            (f"{finger}_knuckle", f"{finger}_link2", f"{finger}_link3"), f"r_{finger}_distal_tip",
        )  # fmt: skip
    half_turn_y = np.diag([-1.0, 1.0, -1.0])  # the thumb jaw faces the fingers: its +Z is the world -Z
    tilt = math.radians(-20.0)  # leaning out over the closing side, towards +Z
    c, s = math.cos(tilt), math.sin(tilt)
    lean = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    thumb_mount = box((0.020, 0.020, 0.014), (0.0, 0.0, 0.0), color=METAL)
    mount_rest = make_transform(translation=(0.0, 0.035, 0.028))
    nodes.append(Node(name="thumb_mount", parent="wrist", parent_from_node=mount_rest, mesh=thumb_mount))
    nodes += _jaw(
        "thumb", "thumb_mount", make_transform(half_turn_y @ lean, (0.0, 0.010, 0.004)),
        ("thumb_cmc", "thumb_link2", "thumb_link3"), "r_thumb_distal_tip",
    )  # fmt: skip
    return NodeGraph.from_unordered(nodes)


def gripper() -> Model:
    """The built-in gripper (the hand's 25 DOF names and 5 tip names)."""
    return Model(name="gripper", graph=_graph(), dofs=builtin_dof_table("gripper.dofs.toml"))
