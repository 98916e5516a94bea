"""Triangulation: 3D points from matched pixels in two calibrated views, vectorised over N points.

The paper (section 4.2) writes the point as the solution of ``A x = 0``, ``A`` (4, 4) having, for each
view, the rows ``t1 - u t3`` and ``t2 - v t3`` (``t_i`` the rows of the view's 3x4 matrix ``T = P V``),
solved "using an iterative linear least-squares method" [5] (Hartley & Sturm, *Triangulation*, 1997).
That is Hartley and Sturm's Iterative-LS: set ``x = (X, Y, Z, 1)``, solve the 4 equations in 3
unknowns by linear least squares, then re-weight each view's two rows by ``1 / (t3 . x)`` from the
previous estimate, which turns the algebraic residuals into pixel residuals, and repeat until the
weights settle. ``method="linear"`` is the single unweighted homogeneous solve (the smallest singular
vector of ``A``, Hartley-Sturm's Linear-Eigen, what ``cv2.triangulatePoints`` computes).

`triangulate` then refines each point by Gauss-Newton on the reprojection error of both views (the
maximum-likelihood point under isotropic click noise; pixel aspect and every distortion coefficient
included: the linear solve works on undistorted pixels, `Camera.undistort_pixels`). Inputs are pixels (N, 2)
per view; output is metres (N, 3) plus the reprojection error per view.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import CalibrationError
from authoring.geometry import projection as pj
from authoring.geometry.camera import Camera
from authoring.geometry.checks import first_non_finite

__all__ = [
    "Triangulation",
    "TriangulationMethod",
    "pixel_jacobian",
    "refine_points",
    "triangulate",
    "triangulate_homogeneous",
    "triangulate_iterative",
]

Array = NDArray[np.float64]
TriangulationMethod = Literal["iterative", "linear"]

_MAX_REWEIGHT = 10
MIN_BASELINE_M = 1e-4  # cameras closer than this (0.1 mm) are one camera: no depth from the pair
_WEIGHT_RTOL = 1e-9
_REFINE_ITERATIONS = 8
_REFINE_STEP_M = 1e-10  # a Gauss-Newton step this small has converged


@dataclass(frozen=True, slots=True, kw_only=True)
class Triangulation:
    """Triangulated points ``xyz`` (N, 3) metres; ``reprojection_px`` (N, 2): pixel distance in the
    (left, right) view; ``in_front`` (N,): the point has positive depth in both cameras."""

    xyz: Array
    reprojection_px: Array
    in_front: NDArray[np.bool_]


def _check_pixels(uv_left: ArrayLike, uv_right: ArrayLike) -> tuple[Array, Array]:
    left = np.asarray(uv_left, dtype=float)
    right = np.asarray(uv_right, dtype=float)
    if left.ndim == 1:
        left, right = left.reshape(1, -1), right.reshape(1, -1)
    if left.ndim != 2 or left.shape[1] != 2 or left.shape != right.shape:
        raise CalibrationError(
            f"triangulation: uv_left shape {left.shape}, uv_right shape {right.shape}: expected two (N, 2) arrays"
        )
    bad = first_non_finite(left, right)
    if bad is not None:
        raise CalibrationError(
            f"triangulation: match {bad} has a non-finite pixel (left {left[bad].tolist()}, "
            f"right {right[bad].tolist()}): every match needs finite u, v in both views"
        )
    return left, right


def _rows(proj_left: Array, proj_right: Array, uv_left: Array, uv_right: Array) -> Array:
    """The paper's A for every point: (N, 4, 4)."""
    rows = np.empty((len(uv_left), 4, 4))
    for k, (proj, uv) in enumerate(((proj_left, uv_left), (proj_right, uv_right))):
        rows[:, 2 * k] = proj[0] - uv[:, 0:1] * proj[2]
        rows[:, 2 * k + 1] = proj[1] - uv[:, 1:2] * proj[2]
    return rows


def triangulate_homogeneous(proj_left: Array, proj_right: Array, uv_left: Array, uv_right: Array) -> Array:
    """Linear-Eigen: the unit null vector (N, 4) of the paper's A, for undistorted pixels (N, 2)."""
    return np.asarray(np.linalg.svd(_rows(proj_left, proj_right, uv_left, uv_right))[2][:, -1, :], dtype=float)


def triangulate_iterative(proj_left: Array, proj_right: Array, uv_left: Array, uv_right: Array) -> Array:
    """Iterative-LS: the paper's A x = 0 with x = (X, 1), re-weighted by 1 / depth; points (N, 3)."""
    rows = _rows(proj_left, proj_right, uv_left, uv_right)
    depth_rows = np.stack([proj_left[2], proj_left[2], proj_right[2], proj_right[2]])  # (4, 4)
    weights = np.ones((len(rows), 4))
    xyz = np.zeros((len(rows), 3))
    for _ in range(_MAX_REWEIGHT):
        a = rows * weights[:, :, None]
        at = a[:, :, :3].transpose(0, 2, 1)
        xyz = np.asarray(np.linalg.solve(at @ a[:, :, :3], -(at @ a[:, :, 3:4]))[:, :, 0], dtype=float)
        depth = xyz @ depth_rows[:, :3].T + depth_rows[:, 3]
        with np.errstate(divide="ignore"):
            new = 1.0 / np.abs(depth)
        new = np.where(np.isfinite(new), new, 1.0)
        new /= new.max(axis=1, keepdims=True)
        settled = np.all(np.abs(new - weights) <= _WEIGHT_RTOL * weights)
        weights = new
        if settled:
            break
    return xyz


def pixel_jacobian(camera: Camera, xyz: Array) -> tuple[Array, Array]:
    """Pixels (N, 2) of world points (N, 3) and their derivative by the point (N, 2, 3)."""
    xc = camera.to_camera_frame(xyz)
    uv, j_xc, _ = pj.projection_jacobians(
        xc, camera.focal_px, np.asarray(camera.principal_point), camera.distortion, camera.pixel_aspect
    )
    return uv, j_xc @ camera.R


def refine_points(
    left: Camera, right: Camera, xyz: Array, uv_left: Array, uv_right: Array, iterations: int = _REFINE_ITERATIONS
) -> Array:
    """Gauss-Newton on the two-view reprojection error, per point, from ``xyz`` (N, 3).

    A step is kept only where it lowers the point's cost; a point stops once its step is below
    `_REFINE_STEP_M` or a step fails, so later iterations work on the few points still moving.
    """
    x = np.array(xyz, dtype=float)
    obs = np.concatenate([uv_left, uv_right], axis=1)

    def evaluate(points: Array, idx: NDArray[np.intp]) -> tuple[Array, Array, Array]:
        uv_l, j_l = pixel_jacobian(left, points)
        uv_r, j_r = pixel_jacobian(right, points)
        r = np.concatenate([uv_l, uv_r], axis=1) - obs[idx]
        return r, np.concatenate([j_l, j_r], axis=1), np.sum(r * r, axis=1)

    active = np.arange(len(x))
    r, jac, cost = evaluate(x, active)
    for _ in range(iterations):
        if active.size == 0:
            break
        jt = jac.transpose(0, 2, 1)
        step = np.linalg.solve(jt @ jac + 1e-12 * np.eye(3), -(jt @ r[:, :, None]))[:, :, 0]
        trial = x[active] + step
        r_t, jac_t, cost_t = evaluate(trial, active)
        better = np.isfinite(cost_t) & (cost_t < cost)
        x[active[better]] = trial[better]
        moving = better & (np.max(np.abs(step), axis=1) >= _REFINE_STEP_M)
        active, r, jac, cost = active[moving], r_t[moving], jac_t[moving], cost_t[moving]
    return x


def triangulate(
    left: Camera,
    right: Camera,
    uv_left: ArrayLike,
    uv_right: ArrayLike,
    *,
    method: TriangulationMethod = "iterative",
    refine: bool = True,
) -> Triangulation:
    """Triangulate N matches: pixels (N, 2) in each view -> metres (N, 3).

    ``method``: ``"iterative"`` (the paper's iterative linear least squares) or ``"linear"`` (one
    unweighted homogeneous solve); ``refine`` adds the nonlinear reprojection-error refinement.
    """
    if method not in ("iterative", "linear"):
        raise CalibrationError(f"triangulation method = {method!r}: expected one of iterative, linear")
    ul, ur = _check_pixels(uv_left, uv_right)
    centre_left, centre_right = -left.R.T @ left.t, -right.R.T @ right.t
    baseline = float(np.linalg.norm(centre_left - centre_right))
    if not baseline > MIN_BASELINE_M:
        raise CalibrationError(
            f"triangulation: the two cameras are {baseline:.3g} m apart: expected two cameras at different "
            f"places (at least {MIN_BASELINE_M * 1e3:g} mm apart; the same camera twice cannot triangulate)"
        )
    ideal_l, ideal_r = left.undistort_pixels(ul), right.undistort_pixels(ur)
    if method == "iterative":
        xyz = triangulate_iterative(left.P, right.P, ideal_l, ideal_r)
    else:
        hom = triangulate_homogeneous(left.P, right.P, ideal_l, ideal_r)
        with np.errstate(divide="ignore", invalid="ignore"):
            xyz = hom[:, :3] / hom[:, 3:4]
    finite = np.all(np.isfinite(xyz), axis=1)
    if refine and np.any(finite):
        xyz[finite] = refine_points(left, right, xyz[finite], ul[finite], ur[finite])
    in_front = finite & (left.depth(np.nan_to_num(xyz)) > 0) & (right.depth(np.nan_to_num(xyz)) > 0)
    err = np.full((len(xyz), 2), np.inf)
    err[finite, 0] = np.linalg.norm(left.project(xyz[finite]) - ul[finite], axis=1)
    err[finite, 1] = np.linalg.norm(right.project(xyz[finite]) - ur[finite], axis=1)
    return Triangulation(xyz=xyz, reprojection_px=err, in_front=in_front)
