"""Measurements of a skinned hand over poses: tip-to-skin distance, joint volumes, fingers through fingers.

The tests and `benchmarks/skin.py` use them on the built-in hands; they work on any model with one
skinned mesh and the hand's DOF and node names.

- `tip_distances_m(model, dofs)`: `(P, T)` distance from each tip node to the posed skin (the nearest
  point on its triangles).
- `joint_volumes_m3(model, dofs, joints)`: `(P, J)` volume of the skin around each joint: the cones
  from the joint's centre to the skin triangles within `REGION_RADII` joint radii of it at the bind
  pose that the joint and its parent carry (95% of their weight: not a neighbouring digit's). A rigid motion keeps it; linear blending's collapse of a bent or twisted joint shrinks it.
- `penetration_m(model, dofs, digit, other)`: `(P,)` how deep the skin of `digit`'s outer phalanges
  (weight >= 0.9 on them) reaches into the phalanges of `other` (the posed, flattened cones of the
  generating radii, `authoring.model.hand_shape.RADII_M`); 0 where it stays outside.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from authoring.errors import ModelError
from authoring.model.fk import Kinematics
from authoring.model.graph import MeshData
from authoring.model.hand_shape import CHAINS, FINGER_FLAT, RADII_M
from authoring.model.model import Model
from authoring.model.skin import SkinningMethod, skin_matrices, skin_vertices

__all__ = ["REGION_RADII", "joint_volumes_m3", "penetration_m", "posed_skin", "tip_distances_m"]

Array = NDArray[np.float64]
REGION_RADII = 1.5
NEAR_TIP_M = 0.02  # triangles farther from a tip than this cannot be its nearest


def _skinned(model: Model) -> MeshData:
    meshes = [n.mesh for n in model.graph.nodes if n.mesh is not None and n.mesh.skin is not None]
    if len(meshes) != 1:
        raise ModelError(f"model {model.name!r}: expected one skinned mesh, found {len(meshes)}")
    return meshes[0]


def posed_skin(model: Model, dofs_rad: Array, method: SkinningMethod = "linear") -> tuple[MeshData, Array, Array]:
    """The skinned mesh, its posed vertices `(P, V, 3)` and the posed node frames `(P, N, 4, 4)` (model frame)."""
    mesh = _skinned(model)
    assert mesh.skin is not None
    kin = Kinematics(model)
    world = kin.world(np.atleast_2d(dofs_rad))
    vertices, _ = skin_vertices(
        mesh.skin, mesh.vertices_m, skin_matrices(mesh.skin, world, kin.node_names), method=method
    )
    return mesh, vertices, world


def _point_triangles(p: Array, a: Array, b: Array, c: Array) -> Array:
    """Distances from point `p` (3,) to triangles `(F, 3)` each (Ericson's closest-point regions)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp, cp = p - b, p - c
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    denom = np.where(np.abs(va + vb + vc) > 0, va + vb + vc, 1.0)
    v, w = vb / denom, vc / denom
    q = a + ab * v[:, None] + ac * w[:, None]  # inside the face
    with np.errstate(divide="ignore", invalid="ignore"):
        t_ab = np.clip(np.nan_to_num(d1 / (d1 - d3)), 0, 1)
        t_ac = np.clip(np.nan_to_num(d2 / (d2 - d6)), 0, 1)
        t_bc = np.clip(np.nan_to_num((d4 - d3) / ((d4 - d3) + (d5 - d6))), 0, 1)
    edges = np.stack([a + ab * t_ab[:, None], a + ac * t_ac[:, None], b + (c - b) * t_bc[:, None]])
    outside = (va < 0) | (vb < 0) | (vc < 0)
    edge_d = np.min(np.linalg.norm(edges - p, axis=2), axis=0)
    corner_d = np.min(np.linalg.norm(np.stack([a, b, c]) - p, axis=2), axis=0)
    inside_d = np.linalg.norm(q - p, axis=1)
    nearest = np.where(outside, np.minimum(edge_d, corner_d), np.minimum(inside_d, np.minimum(edge_d, corner_d)))
    return np.asarray(nearest, dtype=np.float64)


def tip_distances_m(model: Model, dofs_rad: Array, method: SkinningMethod = "linear") -> Array:
    """`(P, T)` distance from every tip to the posed skin, metres."""
    mesh, vertices, world = posed_skin(model, dofs_rad, method)
    names = model.graph.names
    out = np.zeros((len(vertices), len(model.tips)))
    for k, tip in enumerate(model.tips):
        i = names.index(tip)
        for p in range(len(vertices)):
            point = world[p, i, :3, 3]
            near = np.linalg.norm(vertices[p] - point, axis=1) < NEAR_TIP_M
            faces = mesh.faces[near[mesh.faces].any(axis=1)]
            if not len(faces):
                out[p, k] = np.inf
                continue
            v = vertices[p]
            out[p, k] = float(_point_triangles(point, v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]).min())
    return out


def _joint_radius(name: str) -> float:
    """The generating radius of the skin at a digit's joint (`r_index2`: the index PIP)."""
    for digit, nodes in CHAINS.items():
        if name[2:] in nodes:
            return RADII_M[digit][nodes.index(name[2:])]
    raise ModelError(f"joint {name!r}: not a joint of a digit ({', '.join(CHAINS)})")


def joint_volumes_m3(model: Model, dofs_rad: Array, joints: Sequence[str], method: SkinningMethod = "linear") -> Array:
    """`(P, J)` volume of the skin around each joint (see the module docstring)."""
    mesh, vertices, world = posed_skin(model, dofs_rad, method)
    assert mesh.skin is not None
    names = model.graph.names
    rest_world = model.graph.rest_world()
    out = np.zeros((len(vertices), len(joints)))
    for k, joint in enumerate(joints):
        i = names.index(joint)
        centre = rest_world[i, :3, 3]
        pair = [
            mesh.skin.joints.index(n) for n in (joint, str(model.graph.node(joint).parent)) if n in mesh.skin.joints
        ]
        held = np.where(np.isin(mesh.skin.vertex_joints, pair), mesh.skin.vertex_weights, 0.0).sum(axis=1) >= 0.95
        near = held & (np.linalg.norm(mesh.vertices_m - centre, axis=1) < REGION_RADII * _joint_radius(joint))
        faces = mesh.faces[near[mesh.faces].all(axis=1)]
        apex = world[:, i, :3, 3][:, None, :]  # (P, 1, 3)
        a, b, c = (vertices[:, faces[:, m]] - apex for m in range(3))
        out[:, k] = np.einsum("pfi,pfi->p", a, np.cross(b, c)) / 6.0
    return out


def penetration_m(model: Model, dofs_rad: Array, digit: str, other: str, prefix: str = "r_") -> Array:
    """`(P,)` depth of `digit`'s outer phalanges' skin inside `other`'s phalanges (see the module docstring)."""
    mesh, vertices, world = posed_skin(model, dofs_rad)
    assert mesh.skin is not None
    names = model.graph.names
    own = [prefix + n for n in CHAINS[digit][-2:]]
    columns = [mesh.skin.joints.index(n) for n in own]
    weight = np.where(np.isin(mesh.skin.vertex_joints, columns), mesh.skin.vertex_weights, 0.0).sum(axis=1)
    points = vertices[:, weight >= 0.9]  # (P, M, 3)
    chain = [prefix + n for n in CHAINS[other][1:]]  # the phalanges, not the metacarpal
    radii = RADII_M[other][1:]  # at each phalanx's base, then the tip sphere
    tip = model.graph.node(f"{prefix}{other}_distal_tip").parent_from_node[1, 3]  # on the pulp, half a radius back
    depth = np.zeros(len(vertices))
    for k, node in enumerate(chain):
        i = names.index(node)
        frame = world[:, i]  # (P, 4, 4); the segment runs along the node's +Y
        if k + 1 < len(chain):
            length = float(np.linalg.norm(model.graph.node(chain[k + 1]).parent_from_node[:3, 3]))
        else:  # to the end sphere's centre
            length = tip - 0.5 * radii[-1]
        local = np.einsum("pmi,pij->pmj", points - frame[:, None, :3, 3], frame[:, :3, :3])
        local[..., 2] /= FINGER_FLAT  # the phalanges are flatter palm to back than across
        t = np.clip(local[..., 1] / length, 0.0, 1.0)
        off = local - np.stack([np.zeros_like(t), t * length, np.zeros_like(t)], axis=-1)
        reach = radii[k] + (radii[k + 1] - radii[k]) * t
        depth = np.maximum(depth, np.max(reach - np.linalg.norm(off, axis=2), axis=1, initial=0.0) * FINGER_FLAT)
    return depth
