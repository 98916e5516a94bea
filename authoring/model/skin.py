"""Skins: meshes deformed by several joints (glTF skins), and the blending that poses them.

A skinned mesh keeps its vertices in its bind space (glTF's "mesh space"); each of its joints is a node
of the graph with an inverse bind matrix `joint_from_mesh` taken at the bind pose. At a pose where
node `j` has world matrix `world_from_joint_j`, its skin matrix is `S_j = world_from_joint_j @
inverse_bind_j`, and a vertex with up to four (joint, weight) pairs is drawn at

- linear blending (LBS): `p' = (sum_k w_k S_k) p`; normals by the blended matrix's cofactor;
- dual-quaternion blending (DQS, Kavan et al. 2008, "Geometric skinning with approximate dual
  quaternion blending", ACM TOG 27(4)): the rigid part of each `S_k` as a unit dual quaternion, blended
  linearly on the hemisphere of the vertex's first joint and normalised; it keeps the volume of
  twisting joints that LBS collapses ("candy wrapper"). A uniform scale of `S_k` is blended linearly.

The node that carries a skinned mesh does not place it (glTF: only the joints do). Everything here is
numpy on arrays; shapes are in each function's docstring. The renderer does the same in its vertex
shader (`authoring/render/shaders/actor.vert.glsl`); these are the reference and the tests' tool.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from authoring.errors import ModelError

__all__ = [
    "INFLUENCES",
    "SKINNING_METHODS",
    "Skin",
    "SkinningMethod",
    "dual_quaternions",
    "skin_matrices",
    "skin_vertices",
]

Array = NDArray[np.float64]
INFLUENCES = 4  # joints per vertex, as glTF's JOINTS_0 / WEIGHTS_0 and the vertex shader carry
SkinningMethod = Literal["linear", "dual-quaternion"]
SKINNING_METHODS: tuple[SkinningMethod, ...] = ("linear", "dual-quaternion")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Skin:
    """The joints of a skinned mesh and each vertex's influences.

    `joints`: J node names; `inverse_binds`: `(J, 4, 4)` joint_from_mesh at the bind pose;
    `vertex_joints`: `(V, 4)` indices into `joints`; `vertex_weights`: `(V, 4)`, non-negative, each
    row summing to 1 (rows are normalised here; unused slots carry weight 0).
    """

    joints: tuple[str, ...]
    inverse_binds: Array
    vertex_joints: NDArray[np.int64]
    vertex_weights: Array

    def __post_init__(self) -> None:
        n = len(self.joints)
        if n == 0 or len(set(self.joints)) != n:
            raise ModelError(f"skin joints {list(self.joints)}: expected one or more distinct node names")
        ibm = np.asarray(self.inverse_binds, dtype=np.float64)
        if ibm.shape != (n, 4, 4) or not np.all(np.isfinite(ibm)) or not np.allclose(ibm[:, 3], [0, 0, 0, 1]):
            raise ModelError(f"skin inverse_binds: expected ({n}, 4, 4) finite affine matrices, got shape {ibm.shape}")
        if np.any(np.abs(np.linalg.det(ibm[:, :3, :3])) < 1e-12):
            raise ModelError("skin inverse_binds: a joint's inverse bind matrix is singular")
        joints = np.asarray(self.vertex_joints)
        weights = np.asarray(self.vertex_weights, dtype=np.float64)
        if joints.ndim != 2 or joints.shape[1] != INFLUENCES or weights.shape != joints.shape:
            raise ModelError(
                f"skin vertex_joints {joints.shape} / vertex_weights {weights.shape}: expected two (V, {INFLUENCES}) arrays"
            )
        joints = joints.astype(np.int64)
        if joints.size and (joints.min() < 0 or joints.max() >= n):
            raise ModelError(f"skin vertex_joints: expected indices from 0 to {n - 1} (the skin's joints)")
        if not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise ModelError("skin vertex_weights: expected finite, non-negative weights")
        total = weights.sum(axis=1, keepdims=True)
        if np.any(total <= 1e-9):
            first = int(np.flatnonzero(total[:, 0] <= 1e-9)[0])
            raise ModelError(f"skin vertex_weights: vertex {first} has no weight; every vertex needs a joint")
        object.__setattr__(self, "inverse_binds", ibm)
        object.__setattr__(self, "vertex_joints", joints)
        object.__setattr__(self, "vertex_weights", weights / total)

    def __len__(self) -> int:
        return len(self.vertex_joints)

    def renamed(self, rename: dict[str, str]) -> Skin:
        return Skin(joints=tuple(rename.get(j, j) for j in self.joints), inverse_binds=self.inverse_binds,
                    vertex_joints=self.vertex_joints, vertex_weights=self.vertex_weights)  # fmt: skip

    def conjugated(self, m: Array) -> Skin:
        """The skin of a mesh reflected by `m` (4x4, its own inverse), whose joints are conjugated by `m`."""
        return Skin(joints=self.joints, inverse_binds=m @ self.inverse_binds @ m, vertex_joints=self.vertex_joints,
                    vertex_weights=self.vertex_weights)  # fmt: skip


def _quaternions_xyzw(r: Array) -> Array:
    """`(..., 3, 3)` rotations -> `(..., 4)` unit quaternions `[x, y, z, w]` with `w >= 0`."""
    quats = Rotation.from_matrix(r.reshape(-1, 3, 3)).as_quat(canonical=True)
    return np.asarray(quats, dtype=np.float64).reshape(r.shape[:-2] + (4,))


def dual_quaternions(matrices: Array) -> tuple[Array, Array, Array]:
    """`(..., 4, 4)` similarity transforms -> real `(..., 4)`, dual `(..., 4)` parts `[x, y, z, w]` and
    the uniform scale `(...)` (the cube root of the determinant)."""
    m = np.asarray(matrices, dtype=np.float64)
    scale = np.cbrt(np.linalg.det(m[..., :3, :3]))
    real = _quaternions_xyzw(m[..., :3, :3] / scale[..., None, None])
    t = m[..., :3, 3]
    # dual = 0.5 * (t, 0) * real
    x, y, z, w = np.moveaxis(real, -1, 0)
    tx, ty, tz = np.moveaxis(t, -1, 0)
    dual = 0.5 * np.stack(
        [tx * w + ty * z - tz * y, -tx * z + ty * w + tz * x, tx * y - ty * x + tz * w, -tx * x - ty * y - tz * z], -1
    )
    return real, dual, scale


def skin_matrices(skin: Skin, world: Array, node_names: tuple[str, ...]) -> Array:
    """`(P, J, 4, 4)` skin matrices from `(P, N, 4, 4)` world_from_node of the nodes `node_names`."""
    index = {name: i for i, name in enumerate(node_names)}
    missing = [j for j in skin.joints if j not in index]
    if missing:
        raise ModelError(f"skin joint {missing[0]!r}: not among the posed nodes")
    return np.asarray(world, dtype=np.float64)[:, [index[j] for j in skin.joints]] @ skin.inverse_binds


def _rotate(q: Array, v: Array) -> Array:
    """Rotate `(..., 3)` vectors by unit quaternions `(..., 4)` `[x, y, z, w]`."""
    u, w = q[..., :3], q[..., 3:]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def skin_vertices(
    skin: Skin,
    vertices_m: Array,
    skin_matrices: Array,
    *,
    method: SkinningMethod = "linear",
    normals: Array | None = None,
) -> tuple[Array, Array | None]:
    """Posed vertices `(P, V, 3)` (and unit normals) from `(V, 3)` bind-space vertices and `(P, J, 4, 4)`
    skin matrices (`world_from_joint @ inverse_bind`, see `skin_matrices`)."""
    if method not in SKINNING_METHODS:
        raise ModelError(f"skinning method {method!r}: expected one of {', '.join(SKINNING_METHODS)}")
    s = np.asarray(skin_matrices, dtype=np.float64)
    s = s[None] if s.ndim == 3 else s
    j, w = skin.vertex_joints, skin.vertex_weights
    if method == "linear":
        blended = np.einsum("vk,pvkij->pvij", w, s[:, j])  # (P, V, 4, 4)
        out = np.einsum("pvij,vj->pvi", blended[..., :3, :3], vertices_m) + blended[..., :3, 3]
        if normals is None:
            return out, None
        a = blended[..., :3, :3]
        cof = np.stack([np.cross(a[..., :, 1], a[..., :, 2]), np.cross(a[..., :, 2], a[..., :, 0]),
                        np.cross(a[..., :, 0], a[..., :, 1])], axis=-1)  # fmt: skip
        n = np.einsum("pvij,vj->pvi", cof, normals)
        return out, n / np.linalg.norm(n, axis=-1, keepdims=True)
    real, dual, scale = dual_quaternions(s)  # (P, J, 4), (P, J)
    r, d = real[:, j], dual[:, j]  # (P, V, 4, 4)
    sign = np.where(np.sum(r * r[:, :, :1], axis=-1) < 0, -1.0, 1.0)  # the first joint's hemisphere
    wk = w[None] * sign
    br, bd = np.einsum("pvk,pvkc->pvc", wk, r), np.einsum("pvk,pvkc->pvc", wk, d)
    norm = np.linalg.norm(br, axis=-1, keepdims=True)
    br, bd = br / norm, bd / norm
    bs = np.einsum("vk,pvk->pv", w, scale[:, j])
    p = _rotate(br, vertices_m[None] * bs[..., None])
    u, uw, du, dw = br[..., :3], br[..., 3:], bd[..., :3], bd[..., 3:]
    out = p + 2.0 * (uw * du - dw * u + np.cross(u, du))
    if normals is None:
        return out, None
    n = _rotate(br, np.broadcast_to(normals, out.shape))
    return out, n / np.linalg.norm(n, axis=-1, keepdims=True)
