"""Rotation helpers shared by the model, IK and animation code, vectorised over leading axes.

Conventions: quaternions are `[w, x, y, z]` (scalar first, as in the CLI JSON; glTF files store
`[x, y, z, w]` and `authoring.animation.gltf_anim` converts at that edge); rotation matrices act on
column vectors (`p_world = R @ p_local`); angles are radians; axes need not be unit length on input.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "axis_angle_matrix",
    "matrix_from_quaternion",
    "normalize_quaternion",
    "quaternion_from_axis_angle",
    "quaternion_from_matrix",
    "quaternion_multiply",
    "rigid_transform",
]

Array = NDArray[np.float64]


def axis_angle_matrix(axes: ArrayLike, angles_rad: ArrayLike) -> Array:
    """Rodrigues: `(..., 3)` unit axes and `(...)` angles -> `(..., 3, 3)` rotation matrices."""
    a = np.asarray(axes, dtype=np.float64)
    t = np.asarray(angles_rad, dtype=np.float64)
    c = np.cos(t)[..., None, None]
    s = np.sin(t)[..., None, None]
    x, y, z = a[..., 0], a[..., 1], a[..., 2]
    zero = np.zeros_like(x)
    k = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(a.shape[:-1] + (3, 3))
    outer = a[..., :, None] * a[..., None, :]
    eye = np.eye(3)
    return c * eye + s * k + (1.0 - c) * outer


def normalize_quaternion(q: ArrayLike) -> Array:
    """Unit quaternions `(..., 4)`; a zero quaternion is left as the identity."""
    arr = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(arr, axis=-1, keepdims=True)
    out = np.where(norm > 0, arr / np.where(norm > 0, norm, 1.0), np.array([1.0, 0.0, 0.0, 0.0]))
    return np.asarray(out, dtype=np.float64)


def matrix_from_quaternion(q: ArrayLike) -> Array:
    """`(..., 4)` quaternions `[w, x, y, z]` (normalised here) -> `(..., 3, 3)` rotation matrices."""
    w, x, y, z = np.moveaxis(normalize_quaternion(q), -1, 0)
    rows = [
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ]  # fmt: skip
    return np.stack(rows, axis=-1).reshape(np.shape(w) + (3, 3))


def quaternion_from_matrix(m: ArrayLike) -> Array:
    """`(..., 3, 3)` rotation matrices -> unit quaternions `[w, x, y, z]` with `w >= 0`."""
    r = np.asarray(m, dtype=np.float64)
    flat = r.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for i, rot in enumerate(flat):
        tr = np.trace(rot)
        if tr > 0:
            s = 2.0 * np.sqrt(tr + 1.0)
            out[i] = [0.25 * s, (rot[2, 1] - rot[1, 2]) / s, (rot[0, 2] - rot[2, 0]) / s, (rot[1, 0] - rot[0, 1]) / s]
        else:
            k = int(np.argmax(np.diag(rot)))
            j, n = (k + 1) % 3, (k + 2) % 3
            s = 2.0 * np.sqrt(max(1.0 + rot[k, k] - rot[j, j] - rot[n, n], 1e-300))
            q = np.empty(4)
            q[0] = (rot[n, j] - rot[j, n]) / s
            q[1 + k] = 0.25 * s
            q[1 + j] = (rot[j, k] + rot[k, j]) / s
            q[1 + n] = (rot[n, k] + rot[k, n]) / s
            out[i] = q
    out = np.where(out[:, :1] < 0, -out, out)
    return normalize_quaternion(out).reshape(r.shape[:-2] + (4,))


def quaternion_multiply(a: ArrayLike, b: ArrayLike) -> Array:
    """Hamilton product `a * b` of `(..., 4)` quaternions (apply `b` first, then `a`)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quaternion_from_axis_angle(axis: ArrayLike, angle_rad: ArrayLike) -> Array:
    """`(..., 3)` axes (normalised here) and `(...)` angles -> `(..., 4)` quaternions."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    half = 0.5 * np.asarray(angle_rad, dtype=np.float64)
    return np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * a], axis=-1)


def rigid_transform(position_m: ArrayLike, quaternion_wxyz: ArrayLike) -> Array:
    """`(..., 3)` positions and `(..., 4)` quaternions -> `(..., 4, 4)` homogeneous transforms."""
    p = np.asarray(position_m, dtype=np.float64)
    rot = matrix_from_quaternion(quaternion_wxyz)
    out = np.zeros(np.broadcast_shapes(p.shape[:-1], rot.shape[:-2]) + (4, 4))
    out[..., :3, :3] = rot
    out[..., :3, 3] = p
    out[..., 3, 3] = 1.0
    return out
