"""Triangulation and epipolar geometry against ground truth and OpenCV."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from authoring.errors import CalibrationError
from authoring.geometry.epipolar import epipolar_distance, epipolar_lines, fundamental_matrix
from authoring.geometry.triangulation import triangulate, triangulate_homogeneous
from tests.authoring.geometry.synthetic import clicks, rig


def _points(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.1, 0.1, (n, 3))


@pytest.mark.parametrize("method", ["iterative", "linear"])
@pytest.mark.parametrize("refine", [True, False])
def test_exact_pixels_give_the_exact_points(method: str, refine: bool) -> None:
    left, right = rig(0)
    xyz = _points(200)
    result = triangulate(left, right, left.project(xyz), right.project(xyz), method=method, refine=refine)  # type: ignore[arg-type]
    np.testing.assert_allclose(result.xyz, xyz, atol=1e-10)
    assert result.reprojection_px.max() < 1e-8 and result.in_front.all()


def test_noisy_pixels_error_and_the_refinement() -> None:
    left, right = rig(1)
    xyz = _points(3000, 1)
    ul, ur = clicks(left, xyz, 0.5, 1), clicks(right, xyz, 0.5, 2)
    linear = triangulate(left, right, ul, ur, method="linear", refine=False)
    iterative = triangulate(left, right, ul, ur, refine=False)
    refined = triangulate(left, right, ul, ur)
    err = {
        name: np.median(np.linalg.norm(r.xyz - xyz, axis=1))
        for name, r in (("linear", linear), ("iterative", iterative), ("refined", refined))
    }
    # 0.5 px clicks, 120 mm baseline at 0.8 m: a few millimetres, mostly in depth.
    assert 0.001 < err["refined"] < 0.005
    assert err["refined"] <= err["iterative"] * 1.001 and err["iterative"] <= err["linear"] * 1.01
    # The refinement minimises the reprojection error: never worse than the linear start.
    cost = {name: np.sum(r.reprojection_px**2, axis=1) for name, r in (("iterative", iterative), ("refined", refined))}
    assert np.all(cost["refined"] <= cost["iterative"] + 1e-9)


def test_linear_solution_agrees_with_cv2_triangulate_points() -> None:
    left, right = rig(2)
    xyz = _points(500, 2)
    ul, ur = clicks(left, xyz, 0.5, 3), clicks(right, xyz, 0.5, 4)
    hom = cv2.triangulatePoints(left.P, right.P, ul.T, ur.T)
    ours = triangulate_homogeneous(left.P, right.P, ul, ur)
    np.testing.assert_allclose(ours[:, :3] / ours[:, 3:4], (hom[:3] / hom[3]).T, atol=2e-4)
    ours_iter = triangulate(left, right, ul, ur, refine=False).xyz
    cv = (hom[:3] / hom[3]).T
    assert np.median(np.linalg.norm(ours_iter - xyz, axis=1)) <= np.median(np.linalg.norm(cv - xyz, axis=1)) * 1.001


def test_distortion_is_undone_before_triangulating() -> None:
    left, right = (replace(c, k1=-0.2, k2=0.05) for c in rig(3))
    xyz = _points(100, 3)
    result = triangulate(left, right, left.project(xyz), right.project(xyz))
    np.testing.assert_allclose(result.xyz, xyz, atol=1e-8)


def test_point_behind_the_cameras_is_flagged() -> None:
    left, right = rig(0)
    behind = np.array([[0.0, 0.05, 2.0]])  # beyond the cameras, which sit at z ~ 0.8 looking at -z
    result = triangulate(left, right, left.project(behind), right.project(behind))
    assert not result.in_front[0]


@pytest.mark.parametrize(
    ("ul", "ur", "message"),
    [
        (np.zeros((3, 2)), np.zeros((2, 2)), r"expected two \(N, 2\) arrays"),
        (np.array([[1.0, np.nan]]), np.array([[1.0, 2.0]]), "match 0 has a non-finite pixel"),
    ],
)
def test_refusals(ul: np.ndarray, ur: np.ndarray, message: str) -> None:
    left, right = rig(0)
    with pytest.raises(CalibrationError, match=message):
        triangulate(left, right, ul, ur)


def test_unknown_method_is_refused() -> None:
    left, right = rig(0)
    with pytest.raises(CalibrationError, match="method = 'dlt': expected one of iterative, linear"):
        triangulate(left, right, np.zeros((1, 2)), np.zeros((1, 2)), method="dlt")  # type: ignore[arg-type]


def test_epipolar_lines_pass_through_the_true_matches() -> None:
    left, right = rig(4)
    xyz = _points(50, 4)
    ul, ur = left.project(xyz), right.project(xyz)
    lines = epipolar_lines(left, right, ul)
    np.testing.assert_allclose(np.linalg.norm(lines[:, :2], axis=1), 1.0)
    np.testing.assert_allclose(np.sum(lines[:, :2] * ur, axis=1) + lines[:, 2], 0.0, atol=1e-8)
    np.testing.assert_allclose(epipolar_distance(right, left, ur, ul), 0.0, atol=1e-8)
    f = fundamental_matrix(left, right)
    assert np.linalg.matrix_rank(f, tol=1e-9) == 2
    # A match moved 3 px perpendicular to its line is 3 px from it.
    moved = ur + 3.0 * lines[:, :2]
    np.testing.assert_allclose(epipolar_distance(left, right, ul, moved), 3.0, atol=1e-8)


def test_epipolar_geometry_needs_two_positions() -> None:
    left, _ = rig(0)
    with pytest.raises(CalibrationError, match="a stereo pair needs two distinct camera positions"):
        fundamental_matrix(left, replace(left, euler_deg=(0.0, 10.0, 0.0)))
