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


def test_projection_jacobians_match_finite_differences_with_distortion() -> None:
    rng = np.random.default_rng(0)
    xc = np.column_stack([rng.uniform(-0.2, 0.2, (5, 2)), rng.uniform(0.5, 1.0, 5)])
    f, pp, k1, k2 = 800.0, np.array([380.0, 290.0]), -0.2, 0.05
    uv, j_xyz, j_int = pj.projection_jacobians(xc, f, pp, k1, k2)
    np.testing.assert_allclose(uv, pj.project_camera_points(xc, f, pp, k1, k2))
    for k in range(3):
        step = np.zeros(3)
        step[k] = 1e-7
        numeric = (
            pj.project_camera_points(xc + step, f, pp, k1, k2) - pj.project_camera_points(xc - step, f, pp, k1, k2)
        ) / 2e-7
        np.testing.assert_allclose(j_xyz[:, :, k], numeric, rtol=1e-5, atol=1e-4)
    params = np.array([f, *pp, k1, k2])
    for k in range(5):
        step = np.zeros(5)
        step[k] = 1e-6 * max(1.0, abs(params[k]))
        hi, lo = params + step, params - step
        numeric = (
            pj.project_camera_points(xc, hi[0], hi[1:3], hi[3], hi[4])
            - pj.project_camera_points(xc, lo[0], lo[1:3], lo[3], lo[4])
        ) / (2 * step[k])
        np.testing.assert_allclose(j_int[:, :, k], numeric, rtol=1e-5, atol=1e-5)


def test_undistort_inverts_distortion() -> None:
    rng = np.random.default_rng(1)
    xn = rng.uniform(-0.4, 0.4, (50, 2))
    r2 = np.sum(xn**2, axis=1, keepdims=True)
    xd = xn * (1 - 0.25 * r2 + 0.08 * r2**2)
    np.testing.assert_allclose(pj.undistort_normalised(xd, -0.25, 0.08), xn, atol=1e-10)


def test_focal_and_fov_are_inverse() -> None:
    f = pj.focal_from_fov(np.radians(45.0), 768)
    assert f == pytest.approx(384.0 / np.tan(np.radians(22.5)))
    assert np.degrees(pj.fov_from_focal(f, 768)) == pytest.approx(45.0)
