"""The hand's surface as points the fit can pose fast: skin vertices, tips, and a pose vector.

A pose vector `x` is `(6 + D,)`: a rotation vector (radians) applied before the reference root's
rotation, a translation (metres) added to the reference root's position, then the fitted DOFs (radians,
`HandSurface.fitted` of the model's DOFs; the others hold the values of `held_rad`). The model's wrist
DOFs turn the whole hand about its root, exactly as the root's rotation does (the model has no forearm),
so they are held and the root carries that rotation.

Shapes: `points(xs)` takes `(P, 6 + D)` pose vectors and returns `(P, N, 3)` metres of the sampled
skin vertices; `tips(xs)` `(P, T, 3)`; `dense(x)` every skin vertex of one pose `(V, 3)` and their normals, `dense_points(x)` the vertices alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from authoring.errors import TrackingError
from authoring.model.fk import Kinematics
from authoring.model.model import Model
from authoring.model.skin import Skin, skin_matrices, skin_vertices

__all__ = ["HandSurface", "Posed", "RootPose"]

Array = NDArray[np.float64]
SILHOUETTE_POINTS = 300


@dataclass(frozen=True, slots=True, kw_only=True)
class RootPose:
    """world_from_model as a rotation matrix `(3, 3)` and a position `(3,)` metres."""

    rotation: Array
    position_m: Array

    def matrix(self) -> Array:
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.rotation, self.position_m
        return m

    @classmethod
    def from_matrix(cls, m: Array) -> RootPose:
        return cls(rotation=np.array(m[:3, :3], dtype=np.float64), position_m=np.array(m[:3, 3], dtype=np.float64))


def _skinned_mesh(model: Model) -> tuple[Skin, Array, NDArray[np.int64]]:
    for node in model.graph.nodes:
        if node.mesh is not None and node.mesh.skin is not None:
            return node.mesh.skin, node.mesh.vertices_m, node.mesh.faces
    raise TrackingError(f"hand fit: model {model.name!r} has no skinned mesh to fit to the silhouettes")


def _spread(vertices: Array, count: int) -> NDArray[np.int64]:
    """`count` vertex indices spread evenly over the surface (farthest-point sampling from vertex 0)."""
    chosen = np.zeros(min(count, len(vertices)), dtype=np.int64)
    distance = np.linalg.norm(vertices - vertices[0], axis=1)
    for k in range(1, len(chosen)):
        chosen[k] = int(np.argmax(distance))
        distance = np.minimum(distance, np.linalg.norm(vertices - vertices[chosen[k]], axis=1))
    return chosen


def _vertex_normals(vertices: Array, faces: NDArray[np.int64]) -> Array:
    """`(V, 3)` unit normals: the area-weighted normals of the faces around each vertex."""
    tri = vertices[faces]
    face_normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    return np.asarray(normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12), dtype=np.float64)


def _subset(skin: Skin, index: NDArray[np.int64]) -> Skin:
    return Skin(joints=skin.joints, inverse_binds=skin.inverse_binds, vertex_joints=skin.vertex_joints[index],
                vertex_weights=skin.vertex_weights[index])  # fmt: skip


def _coupled(fitted: tuple[str, ...]) -> NDArray[np.int64]:
    """`(K, 2)` positions among the fitted DOFs of each finger's middle and last flexion
    (`<finger>_flexion2`, `<finger>_flexion3`), the thumb's excepted (its joints move otherwise)."""
    pairs = [(fitted.index(n), fitted.index(n.replace("flexion2", "flexion3"))) for n in fitted
             if n.endswith("_flexion2") and "thumb" not in n and n.replace("flexion2", "flexion3") in fitted]  # fmt: skip
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


class HandSurface:
    """Posing of a skinned hand's sampled vertices and tips from pose vectors (see the module docstring)."""

    def __init__(self, model: Model, *, points: int = SILHOUETTE_POINTS, held: tuple[str, ...] | None = None) -> None:
        self.model = model
        self.kinematics = Kinematics(model)
        skin, vertices, faces = _skinned_mesh(model)
        self._skin, self._vertices, self._normals = skin, vertices, _vertex_normals(vertices, faces)
        self.sample_index = _spread(vertices, points)
        self._sample_skin, self._sample_vertices = _subset(skin, self.sample_index), vertices[self.sample_index]
        names = model.dofs.names
        held_names = tuple(n for n in names if "wrist" in n) if held is None else held
        self.fitted = np.array([j for j, n in enumerate(names) if n not in held_names], dtype=np.int64)
        lo, hi = model.dofs.limits()
        self.lower = np.concatenate([np.full(6, -np.inf), lo[self.fitted]])
        self.upper = np.concatenate([np.full(6, np.inf), hi[self.fitted]])
        self.size = 6 + len(self.fitted)
        fitted_names = tuple(names[j] for j in self.fitted)
        self.coupled = _coupled(fitted_names)
        self.tip_nodes = [self.kinematics.node_names.index(t) for t in self.kinematics.tip_names]

    def vector(self, dofs_rad: Array) -> Array:
        """The pose vector of `dofs_rad` at the reference root (rotation and translation 0)."""
        return np.concatenate([np.zeros(6), np.asarray(dofs_rad, dtype=np.float64)[self.fitted]])

    def unpack(self, xs: Array, reference: RootPose, held_rad: Array) -> tuple[Array, Array]:
        """`(P, D_model)` DOFs and `(P, 4, 4)` world_from_model of `(P, 6 + D)` pose vectors."""
        xs = np.atleast_2d(xs)
        dofs = np.repeat(np.asarray(held_rad, dtype=np.float64)[None], len(xs), axis=0)
        dofs[:, self.fitted] = xs[:, 6:]
        roots = np.repeat(np.eye(4)[None], len(xs), axis=0)
        roots[:, :3, :3] = Rotation.from_rotvec(xs[:, :3]).as_matrix() @ reference.rotation
        roots[:, :3, 3] = reference.position_m + xs[:, 3:6]
        return dofs, roots

    def pose(self, xs: Array, reference: RootPose, held_rad: Array) -> Posed:
        """Poses of `(P, 6 + D)` pose vectors, ready to place any skin vertex or tip."""
        dofs, roots = self.unpack(xs, reference, held_rad)
        world = self.kinematics.world(dofs, roots)
        return Posed(surface=self, world=world, skin=skin_matrices(self._skin, world, self.kinematics.node_names))

    def dense(self, x: Array, reference: RootPose, held_rad: Array) -> tuple[Array, Array]:
        """`(V, 3)` every skin vertex at one pose and `(V, 3)` their unit normals."""
        posed = self.pose(np.atleast_2d(x), reference, held_rad)
        points, normals = skin_vertices(self._skin, self._vertices, posed.skin, normals=self._normals)
        return points[0], (points[0] if normals is None else normals[0])

    def dense_points(self, x: Array, reference: RootPose, held_rad: Array) -> Array:
        """`(V, 3)` every skin vertex at one pose (`dense` without the normals)."""
        posed = self.pose(np.atleast_2d(x), reference, held_rad)
        return np.asarray(skin_vertices(self._skin, self._vertices, posed.skin)[0][0], dtype=np.float64)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Posed:
    """`P` poses of a `HandSurface`: world_from_node `(P, N, 4, 4)` and skin matrices `(P, J, 4, 4)`."""

    surface: HandSurface
    world: Array
    skin: Array

    def samples(self) -> Array:
        """`(P, N, 3)` the sampled skin vertices (`SILHOUETTE_POINTS` of them)."""
        s = self.surface
        return skin_vertices(s._sample_skin, s._sample_vertices, self.skin)[0]

    def vertices(self, index: NDArray[np.int64]) -> Array:
        """`(P, K, 3)` the skin vertices `index`."""
        s = self.surface
        return skin_vertices(_subset(s._skin, index), s._vertices[index], self.skin)[0]

    def tips(self) -> Array:
        """`(P, T, 3)` the model's tips."""
        return self.world[:, self.surface.tip_nodes][..., :3, 3]
