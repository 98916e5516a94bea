"""The default right and left hands: H-Anim / MPEG-4 joint structure, adult proportions, a generated skin.

Frame of the right hand (the model frame, placed in the world by the root pose): origin at the wrist
joint centre, +Y distal (towards the middle fingertip), +Z palmar (out of the palm), +X radial (towards
the thumb). Every finger node's +Y runs along its segment and its +Z stays palmar, so flexion is a
rotation about the node's +X and abduction ("pivot", positive towards the thumb) about its -Z.

Joint nodes use H-Anim 1.1 names (`r_wrist`, `r_thumb1..3`, `r_index0..3`, ..., `r_pinky0..3`), tip
sites `r_<finger>_distal_tip`, and DOFs MPEG-4 body animation parameter names
(`r_index_flexion1`, `r_index_pivot1`, ...). The DOF tables with their limits and citations are
`data/hand-right.dofs.toml` and `data/hand-left.dofs.toml`; the left hand is the right one mirrored
through the hand's sagittal (Y-Z) plane, its names `l_...`.

Segment lengths are joint-centre distances as fractions of hand length after Buchholz, Armstrong &
Goldstein (1992, Ergonomics 35(3):261-273), for a hand length of 187 mm and breadth of about 85 mm
(between the adult male and female means of the 1988 US Army anthropometric survey, Gordon et al. 1989);
the base positions are approximations chosen to give a plausible adult hand.

The skeleton at rest (all DOFs 0) is the bind pose of one smooth, closed skin (node `r_hand_skin`,
`authoring.model.hand_skin`: an implicit surface around the bones, meshed and weighted to the joints),
with a nail on each distal node. Each tip site `r_<finger>_distal_tip` lies on the skin of its
fingertip's pulp, where the distal joint carries all the weight, so it stays on the drawn surface in
every pose. The model is built once per process (about 0.2 s) and shared.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from authoring.model.dofs import Dof, DofTable, builtin_dof_table
from authoring.model.graph import Node, NodeGraph, make_transform, mirror_matrix, mirrored_mesh
from authoring.model.hand_skin import build_skin
from authoring.model.model import Model

__all__ = ["HAND_LENGTH_M", "SKIN_NODE", "left_hand", "mirror_model", "right_hand"]

Array = NDArray[np.float64]
HAND_LENGTH_M = 0.187
SKIN_NODE = "r_hand_skin"

# Segment lengths / hand length (Buchholz et al. 1992): metacarpal, proximal, [middle,] distal.
RATIOS = {
    "thumb": (0.251, 0.196, 0.158),
    "index": (0.374, 0.265, 0.143, 0.097),
    "middle": (0.373, 0.277, 0.170, 0.108),
    "ring": (0.336, 0.259, 0.165, 0.107),
    "pinky": (0.295, 0.206, 0.117, 0.093),
}
# Carpometacarpal base and metacarpal head (MCP) centres in the hand frame, metres (approximate).
CMC_M = {
    "index": (0.012, 0.018, 0.000),
    "middle": (0.002, 0.015, 0.000),
    "ring": (-0.009, 0.018, 0.001),
    "pinky": (-0.019, 0.020, 0.002),
}
MCP_X_M = {"index": 0.025, "middle": 0.006, "ring": -0.012, "pinky": -0.029}
MCP_Z_M = {"index": 0.002, "middle": 0.0, "ring": 0.002, "pinky": 0.005}
THUMB_CMC_M = (0.021, 0.022, 0.011)
THUMB_SPREAD_DEG = 45.0  # the thumb metacarpal's angle from +Y towards +X in the palm plane
THUMB_ELEVATION_DEG = 30.0  # and out of the palm plane, towards +Z


def _rot_z(angle_rad: float) -> Array:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _thumb_rotation() -> Array:
    """Thumb frame: +Y along the metacarpal, +Z the flexion direction (across the palm, ulnar-palmar)."""
    spread, elev = math.radians(THUMB_SPREAD_DEG), math.radians(THUMB_ELEVATION_DEG)
    y = np.array([math.sin(spread) * math.cos(elev), math.cos(spread) * math.cos(elev), math.sin(elev)])
    z = np.array([-0.8, 0.0, 0.6])
    z = z - (z @ y) * y
    z /= np.linalg.norm(z)
    return np.column_stack([np.cross(y, z), y, z])


def _finger_chain(finger: str, lengths: list[float], parent: str, base: Array) -> list[Node]:
    """Joint nodes `r_<finger>N` from `base` along +Y, and the tip site at the end of the distal segment."""
    # H-Anim numbering: thumb1 is the thumb's CMC, index1 the index MCP (index0 is its CMC).
    nodes = [Node(name=f"r_{finger}1", parent=parent, parent_from_node=base)]
    segs = lengths[-3:]
    for k, length in enumerate(segs):
        name = f"r_{finger}{1 + k}"
        child = f"r_{finger}{2 + k}" if k < len(segs) - 1 else f"r_{finger}_distal_tip"
        nodes.append(Node(name=child, parent=name, parent_from_node=make_transform(translation=(0.0, length, 0.0))))
    return nodes


def _skeleton() -> NodeGraph:
    """The right hand's joints and tip sites (tips at the fingertips' ends) without geometry: the bind pose."""
    hl = HAND_LENGTH_M
    nodes: list[Node] = [Node(name="r_wrist", parent=None, parent_from_node=np.eye(4))]
    nodes += _finger_chain(
        "thumb", [r * hl for r in RATIOS["thumb"]], "r_wrist", make_transform(_thumb_rotation(), THUMB_CMC_M)
    )
    for finger in ("index", "middle", "ring", "pinky"):
        lengths = [r * hl for r in RATIOS[finger]]
        cmc = np.array(CMC_M[finger])
        dy = math.sqrt(lengths[0] ** 2 - (MCP_X_M[finger] - cmc[0]) ** 2 - (MCP_Z_M[finger] - cmc[2]) ** 2)
        mcp = np.array([MCP_X_M[finger], cmc[1] + dy, MCP_Z_M[finger]])
        rot = _rot_z(-math.atan2(mcp[0] - cmc[0], mcp[1] - cmc[1]))
        meta_len = float(np.linalg.norm(mcp - cmc))
        nodes.append(Node(name=f"r_{finger}0", parent="r_wrist", parent_from_node=make_transform(rot, tuple(cmc))))
        nodes += _finger_chain(
            finger, [meta_len] + lengths[1:], f"r_{finger}0", make_transform(translation=(0.0, meta_len, 0.0))
        )
    return NodeGraph.from_unordered(nodes)


@lru_cache(maxsize=1)
def _right_hand_graph() -> NodeGraph:
    """The skeleton with its skin (node `r_hand_skin`), nails on the distal nodes and tips on the pulps."""
    skeleton = _skeleton()
    skin = build_skin(skeleton)
    nodes = []
    for node in skeleton.nodes:
        if node.name.endswith("_distal_tip") and node.parent is not None and node.parent in skin.tips:
            node = Node(
                name=node.name, parent=node.parent, parent_from_node=make_transform(translation=skin.tips[node.parent])
            )
        elif node.name in skin.nails:
            node = Node(
                name=node.name, parent=node.parent, parent_from_node=node.parent_from_node, mesh=skin.nails[node.name]
            )
        nodes.append(node)
    nodes.append(Node(name=SKIN_NODE, parent=None, mesh=skin.mesh))
    return NodeGraph(nodes=tuple(nodes))


def _rename(name: str, prefix_from: str, prefix_to: str) -> str:
    return prefix_to + name[len(prefix_from) :] if name.startswith(prefix_from) else name


def mirror_model(model: Model, *, name: str, prefix_from: str = "r_", prefix_to: str = "l_") -> Model:
    """`model` reflected through its frame's Y-Z plane, node/DOF/tip names re-prefixed.

    Frames are conjugated by the reflection M (`M @ T @ M` stays a rotation), meshes reflected and
    re-wound, DOF axes mapped to `-M @ axis` so the same angle gives the mirror-image motion.
    """
    m = mirror_matrix(0)
    renames = {n.name: _rename(n.name, prefix_from, prefix_to) for n in model.graph.nodes}
    nodes = [
        Node(
            name=_rename(n.name, prefix_from, prefix_to),
            parent=None if n.parent is None else _rename(n.parent, prefix_from, prefix_to),
            parent_from_node=m @ n.parent_from_node @ m,
            mesh=None if n.mesh is None else mirrored_mesh(n.mesh, rename=renames),
        )
        for n in model.graph.nodes
    ]
    dofs = tuple(
        Dof(
            name=_rename(d.name, prefix_from, prefix_to), node=_rename(d.node, prefix_from, prefix_to),
            axis=tuple(float(x) for x in -(m[:3, :3] @ np.array(d.axis))),  # type: ignore[arg-type]
            min_rad=d.min_rad, max_rad=d.max_rad, rest_rad=d.rest_rad, sigma_rad=d.sigma_rad, source=d.source,
        )
        for d in model.dofs.dofs
    )  # fmt: skip
    table = DofTable(
        name=name, dofs=dofs, tips=tuple(_rename(t, prefix_from, prefix_to) for t in model.dofs.tips),
        sources=model.dofs.sources,
    )  # fmt: skip
    return Model(name=name, graph=NodeGraph(nodes=tuple(nodes)), dofs=table)


def right_hand() -> Model:
    """The default right hand (25 DOFs, 5 tips)."""
    return Model(name="hand-right", graph=_right_hand_graph(), dofs=builtin_dof_table("hand-right.dofs.toml"))


def left_hand() -> Model:
    """The default left hand: the right hand mirrored, with the table of `hand-left.dofs.toml`."""
    mirrored = mirror_model(right_hand(), name="hand-left")
    return Model(name="hand-left", graph=mirrored.graph, dofs=builtin_dof_table("hand-left.dofs.toml"))
