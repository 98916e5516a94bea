"""Starting points for calibration: the linear DLT estimate and the paper's sphere of viewpoints.

- `dlt_start`: Hartley's normalised direct linear transform gives a 3x4 projection from >= 6
  non-coplanar matches; its RQ decomposition, projected onto the model (no skew; the pixel aspect
  fy / fx the DLT's own, or the fixed one), is the fast path's start.
- `sphere_starts`: the paper's starting points (section 4.1): camera positions spread evenly (a
  Fibonacci lattice, deterministic) over a sphere centred on the object's bounding box, each looking at
  the box centre. The sphere's radius is the distance at which the box's bounding sphere fills the
  initial field of view (on the box's own bounding sphere the nearest points would sit at zero depth).
  The paper leaves roll and distance open; we take them from the 2D similarity (Procrustes) that best
  maps the start's projection of the object onto the clicks, and turn the camera so that the object's
  centre projects at the clicks' centroid.

Both return full Euler-mode parameter vectors (see `authoring.geometry.parameter_vector`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from authoring.geometry import projection as pj
from authoring.geometry.parameter_vector import blank_params

__all__ = ["dlt_projection", "dlt_start", "sphere_starts"]

Array = NDArray[np.float64]


def _normaliser(points: Array) -> Array:
    """Similarity (d+1, d+1) moving the centroid to 0 and the mean distance to sqrt(d)."""
    dim = points.shape[1]
    centre = points.mean(axis=0)
    scale = math.sqrt(dim) / max(float(np.mean(np.linalg.norm(points - centre, axis=1))), 1e-300)
    t = np.eye(dim + 1)
    t[:dim, :dim] *= scale
    t[:dim, dim] = -scale * centre
    return t


def dlt_projection(xyz: Array, uv: Array) -> Array:
    """The normalised DLT projection matrix (3, 4) from matches xyz (N, 3) and uv (N, 2), N >= 6."""
    t3, t2 = _normaliser(xyz), _normaliser(uv)
    x = np.hstack([xyz, np.ones((len(xyz), 1))]) @ t3.T
    u = np.hstack([uv, np.ones((len(uv), 1))]) @ t2.T
    n = len(x)
    a = np.zeros((2 * n, 12))
    a[0::2, 0:4] = x
    a[0::2, 8:12] = -u[:, 0:1] * x
    a[1::2, 4:8] = x
    a[1::2, 8:12] = -u[:, 1:2] * x
    p = np.linalg.svd(a)[2][-1].reshape(3, 4)
    return np.asarray(np.linalg.solve(t2, p @ t3), dtype=float)


def dlt_start(
    xyz: Array, uv: Array, image_size: tuple[int, int], principal_point: Array | None, aspect: float | None = 1.0
) -> Array | None:
    """Full parameter vector from the DLT, or None where the DLT gives no usable camera.

    ``principal_point`` replaces the DLT's estimate when the principal point is fixed, ``aspect`` the
    DLT's fy / fx when the pixel aspect is fixed (None: the DLT's own).
    """
    p = dlt_projection(xyz, uv)
    m = p[:, :3]
    if np.linalg.det(m) < 0:
        p, m = -p, -m
    if abs(np.linalg.det(m)) < 1e-12 * np.linalg.norm(m) ** 3:
        return None
    k, r = scipy.linalg.rq(m)
    signs = np.diag(np.sign(np.diag(k)))
    k, r = k @ signs, signs @ r
    if np.linalg.det(r) < 0:
        return None
    k = k / k[2, 2]
    centre = -np.linalg.solve(m, p[:, 3])
    if not (k[0, 0] > 0 and k[1, 1] > 0):
        return None
    ratio = float(k[1, 1] / k[0, 0]) if aspect is None else aspect
    focal = 0.5 * (k[0, 0] + k[1, 1] / ratio)  # the horizontal focal length both rows agree on
    pp = np.array([k[0, 2], k[1, 2]]) if principal_point is None else np.asarray(principal_point, dtype=float)
    full = blank_params(ratio)
    full[0] = pj.fov_from_focal(focal, image_size[0])
    full[1:3] = pp
    full[3:6] = pj.euler_from_rotation(r)
    full[6:9] = centre
    return full


def _fibonacci_sphere(n: int) -> Array:
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    rho = np.sqrt(1.0 - z * z)
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)


def _look_at(position: Array, target: Array) -> Array:
    """World-to-camera rotation of a camera at ``position`` looking at ``target`` (roll arbitrary)."""
    z = target - position
    z = z / np.linalg.norm(z)
    ref = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(ref, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


def _rotation_taking(a: Array, b: Array) -> Array:
    """The smallest rotation taking unit vector a to unit vector b."""
    v = np.cross(a, b)
    s = float(np.linalg.norm(v))
    c = float(np.dot(a, b))
    if s < 1e-12:
        return np.eye(3)
    return pj.rotation_from_rotvec(v / s * math.atan2(s, c))


def sphere_starts(
    xyz: Array,
    uv: Array,
    image_size: tuple[int, int],
    n_starts: int,
    fov_rad: float,
    principal_point: Array,
    aspect: float = 1.0,
) -> list[Array]:
    """The paper's starting points: ``n_starts`` full parameter vectors around the object (pixel aspect
    ``aspect``, fy / fx)."""
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    w, h = image_size
    focal = pj.focal_from_fov(fov_rad, w)
    scale_xy = np.array([focal, focal * aspect])
    half_view = math.atan(min(w / 2.0 / focal, h / 2.0 / (focal * aspect)))
    distance = radius / math.sin(half_view)
    q = (uv - uv.mean(axis=0)) / [1.0, aspect]  # as square pixels, where the similarity below is one
    q_centroid = uv.mean(axis=0)
    starts = []
    for direction in _fibonacci_sphere(n_starts):
        position = centre + distance * direction
        rot = _look_at(position, centre)
        xc = (xyz - position) @ rot.T
        p = focal * xc[:, :2] / xc[:, 2:3]
        p -= p.mean(axis=0)
        # Similarity q ~ s Rot(a) p: roll the camera by a, move it to distance / s.
        dot = float(np.sum(p * q))
        cross = float(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]))
        roll = math.atan2(cross, dot)
        scale = math.hypot(dot, cross) / max(float(np.sum(p * p)), 1e-300)
        rot = pj.rotation_from_rotvec(np.array([0.0, 0.0, roll])) @ rot
        position = centre + distance / max(scale, 1e-3) * direction
        ray = np.append((q_centroid - principal_point) / scale_xy, 1.0)
        rot = _rotation_taking(np.array([0.0, 0.0, 1.0]), ray / np.linalg.norm(ray)) @ rot
        full = blank_params(aspect)
        full[0] = fov_rad
        full[1:3] = principal_point
        full[3:6] = pj.euler_from_rotation(rot)
        full[6:9] = position
        starts.append(full)
    return starts
