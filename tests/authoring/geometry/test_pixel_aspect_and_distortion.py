"""Non-square pixels and OpenCV's whole distortion model, against OpenCV's own functions.

Projection against cv2.projectPoints, undistortion against cv2.undistortPoints, both on random points
of a PAL-field camera (768x288, fy = fx / 2) with all eight coefficients set; CAMERA.json's forms of
the distortion; calibration that fixes or estimates the pixel aspect; triangulation through it.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from authoring.errors import CalibrationError
from authoring.geometry.calibration import CalibrationOptions, calibrate
from authoring.geometry.camera import Camera
from authoring.geometry.files import camera_from_json
from authoring.geometry.triangulation import triangulate
from tests.authoring.geometry.synthetic import box_object

PAL_SIZE = (768, 288)
PAL_K = np.array([[900.0, 0.0, 371.5], [0.0, 450.0, 151.25], [0.0, 0.0, 1.0]])  # a PAL field camera (fy = fx / 2)
# OpenCV's k1 k2 p1 p2 k3 k4 k5 k6: a rational lens with tangential terms, mild enough to invert.
EIGHT = np.array([-0.21, 0.06, 0.0015, -0.0009, 0.012, 0.02, -0.008, 0.003])
AGREE_PX = 0.05  # the bound on agreement with OpenCV


def _pose(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    rvec = rng.normal(0.0, 0.2, 3)
    tvec = np.array([0.02, -0.01, 0.8]) + rng.normal(0.0, 0.02, 3)
    return rvec, tvec


def _pal_camera(seed: int, distortion: np.ndarray) -> Camera:
    rvec, tvec = _pose(seed)
    return Camera.from_krt(PAL_K, cv2.Rodrigues(rvec)[0], tvec, image_size=PAL_SIZE, distortion=distortion)


def _points_in_view(seed: int, n: int = 200) -> np.ndarray:
    """World points seen within the image by the seed's pose (camera-frame box at 0.6 to 1.0 m, back to world)."""
    rvec, tvec = _pose(seed)
    rng = np.random.default_rng(seed + 100)
    xc = np.column_stack([rng.uniform(-0.3, 0.3, (n, 2)) * [1.0, 0.6], np.ones(n)]) * rng.uniform(0.6, 1.0, (n, 1))
    rot = cv2.Rodrigues(rvec)[0]
    return np.asarray((xc - tvec) @ rot, dtype=float)


@pytest.mark.parametrize("n_coefficients", [5, 8])
def test_projection_matches_cv2_project_points(n_coefficients: int) -> None:
    dist = EIGHT[:n_coefficients]
    camera = _pal_camera(1, dist)
    xyz = _points_in_view(1)
    rvec, tvec = _pose(1)
    expected = cv2.projectPoints(xyz, rvec, tvec, PAL_K, dist)[0].reshape(-1, 2)
    assert np.abs(camera.project(xyz) - expected).max() <= AGREE_PX
    np.testing.assert_allclose(camera.K, PAL_K, atol=1e-9)
    assert camera.pixel_aspect == pytest.approx(0.5)


def test_undistortion_matches_cv2_undistort_points() -> None:
    camera = _pal_camera(2, EIGHT)
    rng = np.random.default_rng(3)
    uv = rng.uniform([0.0, 0.0], [767.0, 287.0], (200, 2))
    # OpenCV's iteration run to convergence (without criteria it stops after 5 steps).
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)
    expected = cv2.undistortPoints(uv.reshape(-1, 1, 2), PAL_K, EIGHT, R=None, P=PAL_K, criteria=criteria)
    assert np.abs(camera.undistort_pixels(uv) - expected.reshape(-1, 2)).max() <= AGREE_PX


def test_to_opencv_gives_what_opencv_projects_with() -> None:
    camera = _pal_camera(4, EIGHT)
    cv = camera.to_opencv()
    xyz = _points_in_view(4)
    expected = cv2.projectPoints(xyz, cv["rvec"], cv["tvec"], cv["camera_matrix"], cv["dist_coeffs"])[0]
    assert np.abs(camera.project(xyz) - expected.reshape(-1, 2)).max() <= AGREE_PX
    assert len(cv["dist_coeffs"]) == 8
    assert len(_pal_camera(4, EIGHT[:5]).to_opencv()["dist_coeffs"]) == 5


@pytest.mark.parametrize("form", ["list5", "list8", "named"])
def test_camera_json_takes_opencv_vectors_and_named_coefficients(form: str) -> None:
    rvec, tvec = _pose(5)
    dist = EIGHT if form != "list5" else EIGHT[:5]
    distortion: object = dist.tolist()
    if form == "named":
        distortion = dict(zip(("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"), EIGHT.tolist(), strict=True))
    obj = {"image_size": list(PAL_SIZE), "K": PAL_K.tolist(), "R": cv2.Rodrigues(rvec)[0].tolist(),
           "t": tvec.tolist(), "distortion": distortion}  # fmt: skip
    camera = camera_from_json(obj, "camera file 'c.json'")
    np.testing.assert_array_equal(camera.distortion[: len(dist)], dist)
    again = camera_from_json(camera.to_json(), "camera file 'again.json'")  # the paper's form, written back
    assert again == camera


def test_camera_json_written_before_pixel_aspect_still_reads_square() -> None:
    old = {"image_size": [768, 576], "fov_deg": 45.0, "principal_point": [383.5, 287.5],
           "euler_deg": [180.0, 0.0, 0.0], "position": [0.0, 0.0, 1.0], "distortion": {"k1": -0.1, "k2": 0.01}}  # fmt: skip
    camera = camera_from_json(old, "camera file 'old.json'")
    assert camera.pixel_aspect == 1.0 and camera.focal_y_px == camera.focal_px
    assert (camera.k1, camera.k2, camera.p1, camera.k6) == (-0.1, 0.01, 0.0, 0.0)


@pytest.mark.parametrize(
    ("distortion", "message"),
    [
        ([0.1, 0.2, 0.3], "distortion has 3 numbers: expected OpenCV's vector"),
        ({"k7": 0.1}, "distortion = .*k7.*: expected OpenCV's vector"),
        ([0.1, "x", 0.0, 0.0, 0.0], "distortion = .*: expected numbers"),
    ],
)
def test_camera_json_refuses_other_distortions_naming_the_field(distortion: object, message: str) -> None:
    obj = {"image_size": [768, 288], "K": PAL_K.tolist(), "R": np.eye(3).tolist(), "t": [0, 0, 1],
           "distortion": distortion}  # fmt: skip
    with pytest.raises(CalibrationError, match=f"camera file 'c.json': {message}"):
        camera_from_json(obj, "camera file 'c.json'")


def _pal_truth() -> Camera:
    return Camera.looking_at(
        (0.05, 0.08, 0.8), (0.0, 0.0, 0.0), image_size=PAL_SIZE, fov_deg=46.0, principal_point=(381.0, 146.0),
        pixel_aspect=0.5,
    )  # fmt: skip


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_calibration_with_the_aspect_fixed_recovers_a_pal_field_camera(method: str) -> None:
    truth = _pal_truth()
    xyz = box_object(12, 3)
    options = CalibrationOptions(method=method, pixel_aspect=0.5, n_starts=6)  # type: ignore[arg-type]
    result = calibrate(xyz, truth.project(xyz), PAL_SIZE, options)
    assert result.rms_px < 1e-5
    assert result.camera.pixel_aspect == 0.5
    np.testing.assert_allclose(result.camera.K, truth.K, atol=1e-3)
    np.testing.assert_allclose(result.camera.position, truth.position, atol=1e-7)
    square = calibrate(xyz, truth.project(xyz), PAL_SIZE, CalibrationOptions(method=method, n_starts=6))  # type: ignore[arg-type]
    assert square.rms_px > 1.0  # square pixels cannot fit a field's


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_calibration_estimates_the_pixel_aspect(method: str) -> None:
    truth = _pal_truth()
    xyz = box_object(12, 4)
    options = CalibrationOptions(method=method, fit_pixel_aspect=True, pixel_aspect=0.6, n_starts=6)  # type: ignore[arg-type]
    result = calibrate(xyz, truth.project(xyz), PAL_SIZE, options)
    assert result.camera.pixel_aspect == pytest.approx(0.5, abs=1e-7)
    assert "pixel_aspect" in result.uncertainty
    # OpenCV's own estimate from the same clicks (its K from a non-planar object needs a start).
    ok, k, _, _, _ = cv2.calibrateCamera(
        [xyz.astype(np.float32)], [truth.project(xyz).astype(np.float32)], PAL_SIZE, truth.K.copy(), np.zeros(5),
        flags=cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3
        | cv2.CALIB_ZERO_TANGENT_DIST,
    )  # fmt: skip
    assert k[1, 1] / k[0, 0] == pytest.approx(result.camera.pixel_aspect, abs=1e-3)


def test_triangulation_through_pal_fields_with_full_distortion() -> None:
    pinholes = (
        Camera.looking_at((side, 0.05, 0.8), (0.0, 0.0, 0.0), image_size=PAL_SIZE, fov_deg=46.0, pixel_aspect=0.5)
        for side in (-0.06, 0.06)
    )
    left, right = (Camera.from_krt(c.K, c.R, c.t, image_size=PAL_SIZE, distortion=EIGHT) for c in pinholes)
    xyz = box_object(30, 5)
    # The clicks are OpenCV's projections, not ours: the triangulation must undo OpenCV's model.
    uv = [cv2.projectPoints(xyz, cv2.Rodrigues(c.R)[0], c.t, c.K, EIGHT)[0].reshape(-1, 2) for c in (left, right)]
    result = triangulate(left, right, uv[0], uv[1])
    np.testing.assert_allclose(result.xyz, xyz, atol=1e-7)
    assert result.reprojection_px.max() < 1e-6
