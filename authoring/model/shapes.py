"""Mesh primitives for the generated models (the one place the model code calls trimesh to build shapes).

Every function returns a `MeshData` in metres in the frame of the node that will carry it. Segments
run along the node's +Y axis, the convention of the generated hand and gripper.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from numpy.typing import ArrayLike

from authoring.model.graph import MeshData

__all__ = ["blob_hull", "box", "cylinder", "tapered_capsule"]

Color = tuple[float, float, float, float]


def _mesh(m: trimesh.Trimesh, color: Color) -> MeshData:
    return MeshData(vertices_m=np.asarray(m.vertices), faces=np.asarray(m.faces), color_rgba=color)


def blob_hull(centers_m: ArrayLike, radii_m: Sequence[float], *, color: Color, squash_z: float = 1.0) -> MeshData:
    """The convex hull of spheres (`(K, 3)` centres, `K` radii), flattened along Z by `squash_z`.

    Spheres are squashed about their own centres, so `squash_z < 1` gives the elliptic cross-section of
    a finger or the flat slab of a palm while the centres stay where the skeleton needs them.
    """
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=1.0).vertices * np.array([1.0, 1.0, squash_z])
    centers = np.asarray(centers_m, dtype=np.float64).reshape(-1, 3)
    points = np.concatenate([c + r * sphere for c, r in zip(centers, radii_m, strict=True)])
    return _mesh(trimesh.convex.convex_hull(points), color)


def tapered_capsule(length_m: float, r0_m: float, r1_m: float, *, color: Color, squash_z: float = 0.85) -> MeshData:
    """A phalanx: a capsule from the origin to `(0, length_m, 0)`, radius `r0_m` tapering to `r1_m`."""
    return blob_hull([[0.0, 0.0, 0.0], [0.0, length_m, 0.0]], [r0_m, r1_m], color=color, squash_z=squash_z)


def box(extents_m: Sequence[float], center_m: Sequence[float], *, color: Color) -> MeshData:
    """An axis-aligned box with edge lengths `extents_m` centred at `center_m`."""
    t = np.eye(4)
    t[:3, 3] = center_m
    return _mesh(trimesh.creation.box(extents=list(extents_m), transform=t), color)


def cylinder(radius_m: float, height_m: float, *, axis: int, center_m: Sequence[float], color: Color) -> MeshData:
    """A cylinder along node axis `axis` (0 x, 1 y, 2 z), centred at `center_m` (a pin or a disc)."""
    t = np.eye(4)
    if axis == 0:
        t[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
    elif axis == 1:
        t[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    t[:3, 3] = center_m
    return _mesh(trimesh.creation.cylinder(radius=radius_m, height=height_m, sections=24, transform=t), color)


def merged(meshes: Sequence[MeshData]) -> MeshData:
    """Several meshes of one node as one (the first mesh's colour)."""
    offset, faces = 0, []
    for m in meshes:
        faces.append(m.faces + offset)
        offset += len(m.vertices_m)
    return MeshData(
        vertices_m=np.concatenate([m.vertices_m for m in meshes]),
        faces=np.concatenate(faces),
        color_rgba=meshes[0].color_rgba,
    )
