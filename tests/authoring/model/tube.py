"""A small skinned model for the skin tests (not a test module): a closed tube bent by two joints.

`tube_model()`: a capped tube of radius 8 mm along +Y from y = 0 to 80 mm, skinned to joints `base`
(at the origin) and `bend` (at y = 40 mm, DOFs `bend_flexion` about X and `bend_twist` about Y), the
weights crossing from one to the other between y = 30 and 50 mm; a tip node `tip` at its end.
"""

from __future__ import annotations

import math

import numpy as np

from authoring.model.dofs import Dof, DofTable
from authoring.model.graph import MeshData, Node, NodeGraph, make_transform
from authoring.model.model import Model
from authoring.model.skin import Skin

RADIUS_M, LENGTH_M, JOINT_M = 0.008, 0.08, 0.04


def tube_mesh(rings: int = 41, sides: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """`(V, 3)` vertices and `(F, 3)` outward faces of the capped tube."""
    y = np.linspace(0.0, LENGTH_M, rings)
    a = np.linspace(0.0, 2 * math.pi, sides, endpoint=False)
    ring = np.stack([RADIUS_M * np.cos(a), np.zeros(sides), RADIUS_M * np.sin(a)], axis=1)
    vertices = np.concatenate([ring + [0.0, yi, 0.0] for yi in y] + [np.array([[0.0, 0.0, 0.0], [0.0, LENGTH_M, 0.0]])])
    faces = []
    for r in range(rings - 1):
        for s in range(sides):
            a0, a1 = r * sides + s, r * sides + (s + 1) % sides
            b0, b1 = a0 + sides, a1 + sides
            faces += [[a0, b1, a1], [a0, b0, b1]]
    bottom, top = rings * sides, rings * sides + 1
    for s in range(sides):
        faces.append([bottom, s, (s + 1) % sides])
        last = (rings - 1) * sides
        faces.append([top, last + (s + 1) % sides, last + s])
    return vertices, np.array(faces, dtype=np.int64)


def tube_model(color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)) -> Model:
    vertices, faces = tube_mesh()
    t = np.clip((vertices[:, 1] - 0.03) / 0.02, 0.0, 1.0)
    w_bend = t * t * (3 - 2 * t)
    joints = np.zeros((len(vertices), 4), dtype=np.int64)
    joints[:, 1] = 1
    weights = np.zeros((len(vertices), 4))
    weights[:, 0], weights[:, 1] = 1.0 - w_bend, w_bend
    binds = np.stack([np.eye(4), make_transform(translation=(0.0, -JOINT_M, 0.0))])
    skin = Skin(joints=("base", "bend"), inverse_binds=binds, vertex_joints=joints, vertex_weights=weights)
    mesh = MeshData(vertices_m=vertices, faces=faces, color_rgba=color, skin=skin)
    graph = NodeGraph(nodes=(
        Node(name="base", parent=None),
        Node(name="bend", parent="base", parent_from_node=make_transform(translation=(0.0, JOINT_M, 0.0))),
        Node(name="tip", parent="bend", parent_from_node=make_transform(translation=(0.0, LENGTH_M - JOINT_M, 0.0))),
        Node(name="tube_skin", parent=None, mesh=mesh),
    ))  # fmt: skip
    dofs = (
        Dof(
            name="bend_flexion",
            node="bend",
            axis=(1.0, 0.0, 0.0),
            min_rad=-2.0,
            max_rad=2.0,
            rest_rad=0.0,
            sigma_rad=1.0,
        ),
        Dof(
            name="bend_twist", node="bend", axis=(0.0, 1.0, 0.0), min_rad=-3.2, max_rad=3.2, rest_rad=0.0, sigma_rad=1.0
        ),
    )
    return Model(name="tube", graph=graph, dofs=DofTable(name="tube", dofs=dofs, tips=("tip",)))
