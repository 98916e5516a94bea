"""Rotations, projection and their analytic derivatives against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.geometry import projection as pj


@pytest.mark.parametrize("euler_deg", [(10.0, -20.0, 30.0), (179.0, 5.0, -170.0), (-45.0, 89.0, 12.0), (0.0, 0.0, 0.0)])
def test_euler_round_trip(euler_deg: tuple[float, float, float]) -> None:
    rot = pj.rotation_from_euler(np.radians(euler_deg))
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    back = pj.euler_from_rotation(rot)
    np.testing.assert_allclose(pj.rotation_from_euler(back), rot, atol=1e-9)


@pytest.mark.parametrize("ry_deg", [90.0, -90.0])
def test_euler_at_gimbal_lock_keeps_the_rotation_and_sets_rz_zero(ry_deg: float) -> None:
    rot = pj.rotation_from_euler(np.radians([30.0, ry_deg, 20.0]))
    back = pj.euler_from_rotation(rot)
    assert back[2] == 0.0
    np.testing.assert_allclose(pj.rotation_from_euler(back), rot, atol=1e-9)


def test_euler_convention_is_world_from_camera_rz_ry_rx() -> None:
    # rz = 90 deg alone turns the camera's x axis (image right) onto world +y.
    rot = pj.rotation_from_euler(np.radians([0.0, 0.0, 90.0]))
    np.testing.assert_allclose(rot.T @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)


def test_rotation_derivatives_match_finite_differences() -> None:
    angles = np.radians([25.0, -40.0, 100.0])
    rot, d_rot = pj.rotation_derivatives_euler(angles)
    np.testing.assert_allclose(rot, pj.rotation_from_euler(angles))
    for k in range(3):
        step = np.zeros(3)
        step[k] = 1e-6
        numeric = (pj.rotation_from_euler(angles + step) - pj.rotation_from_euler(angles - step)) / 2e-6
        np.testing.assert_allclose(d_rot[k], numeric, atol=1e-8)


def test_rotvec_and_its_left_jacobian() -> None:
    w = np.array([0.3, -0.5, 0.9])
    rot = pj.rotation_from_rotvec(w)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rot @ (w / np.linalg.norm(w)), w / np.linalg.norm(w), atol=1e-12)  # axis fixed
    p = np.array([0.2, 0.1, 1.0])
    jl = pj.rotvec_left_jacobian(w)
    for k in range(3):
        step = np.zeros(3)
        step[k] = 1e-6
        numeric = (pj.rotation_from_rotvec(w + step) @ p - pj.rotation_from_rotvec(w - step) @ p) / 2e-6
        np.testing.assert_allclose(-pj.skew(rot @ p) @ jl[:, k], numeric, atol=1e-8)


# OpenCV's eight coefficients (k1 k2 p1 p2 k3 k4 k5 k6), all of them set: a rational lens with tangential terms.
FULL_DISTORTION = np.array([-0.2, 0.05, 0.002, -0.001, 0.01, 0.03, -0.01, 0.004])


def _project(xc: np.ndarray, intrinsics: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """Pixels for intrinsics (f, cx, cy, k1, k2, aspect), the other coefficients `rest` (p1 p2 k3 k4 k5 k6)."""
    dist = np.concatenate([intrinsics[3:5], rest])
    return pj.project_camera_points(xc, intrinsics[0], intrinsics[1:3], dist, intrinsics[5])


def test_projection_jacobians_match_finite_differences_with_distortion_and_aspect() -> None:
    rng = np.random.default_rng(0)
    xc = np.column_stack([rng.uniform(-0.2, 0.2, (5, 2)), rng.uniform(0.5, 1.0, 5)])
    params = np.array([800.0, 380.0, 290.0, *FULL_DISTORTION[:2], 0.5])
    rest = FULL_DISTORTION[2:]
    uv, j_xyz, j_int = pj.projection_jacobians(xc, params[0], params[1:3], FULL_DISTORTION, params[5])
    np.testing.assert_allclose(uv, _project(xc, params, rest))
    for k in range(3):
        step = np.zeros(3)
        step[k] = 1e-7
        numeric = (_project(xc + step, params, rest) - _project(xc - step, params, rest)) / 2e-7
        np.testing.assert_allclose(j_xyz[:, :, k], numeric, rtol=1e-5, atol=1e-4)
    for k in range(6):
        step = np.zeros(6)
        step[k] = 1e-6 * max(1.0, abs(params[k]))
        numeric = (_project(xc, params + step, rest) - _project(xc, params - step, rest)) / (2 * step[k])
        np.testing.assert_allclose(j_int[:, :, k], numeric, rtol=1e-5, atol=1e-5)


def test_distortion_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(2)
    xn = rng.uniform(-0.4, 0.4, (20, 2))
    _, j_n, j_d = pj.distortion_jacobian(xn, FULL_DISTORTION)
    for k in range(2):
        step = np.zeros(2)
        step[k] = 1e-7
        numeric = pj.distort_normalised(xn + step, FULL_DISTORTION) - pj.distort_normalised(xn - step, FULL_DISTORTION)
        np.testing.assert_allclose(j_n[:, :, k], numeric / 2e-7, atol=1e-7)
    for k in range(8):
        step = np.zeros(8)
        step[k] = 1e-7
        numeric = pj.distort_normalised(xn, FULL_DISTORTION + step) - pj.distort_normalised(xn, FULL_DISTORTION - step)
        np.testing.assert_allclose(j_d[:, :, k], numeric / 2e-7, atol=1e-7)


def test_undistort_inverts_distortion() -> None:
    rng = np.random.default_rng(1)
    xn = rng.uniform(-0.4, 0.4, (50, 2))
    r2 = np.sum(xn**2, axis=1, keepdims=True)
    xd = xn * (1 - 0.25 * r2 + 0.08 * r2**2)
    np.testing.assert_allclose(pj.undistort_normalised(xd, pj.distortion_vector([-0.25, 0.08])), xn, atol=1e-10)
    full = pj.distort_normalised(xn, FULL_DISTORTION)
    np.testing.assert_allclose(pj.undistort_normalised(full, FULL_DISTORTION), xn, atol=1e-10)


def test_focal_and_fov_are_inverse() -> None:
    f = pj.focal_from_fov(np.radians(45.0), 768)
    assert f == pytest.approx(384.0 / np.tan(np.radians(22.5)))
    assert np.degrees(pj.fov_from_focal(f, 768)) == pytest.approx(45.0)
