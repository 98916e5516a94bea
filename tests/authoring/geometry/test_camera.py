"""The camera model: paper parameters <-> K, R, t, OpenGL matrices, OpenCV export, JSON."""

from __future__ import annotations

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest

from authoring.errors import CalibrationError
from authoring.geometry.camera import Camera
from authoring.geometry.files import camera_from_json
from tests.authoring.geometry.synthetic import box_object, rig


@pytest.fixture
def camera() -> Camera:
    return rig(0)[0]


def test_krt_and_projection_agree(camera: Camera) -> None:
    xyz = box_object()
    xc = xyz @ camera.R.T + camera.t
    uv = (xc @ camera.K.T)[:, :2] / xc[:, 2:3]
    np.testing.assert_allclose(camera.project(xyz), uv, atol=1e-9)
    hom = np.hstack([xyz, np.ones((len(xyz), 1))]) @ camera.P.T
    np.testing.assert_allclose(hom[:, :2] / hom[:, 2:3], uv, atol=1e-9)
    np.testing.assert_allclose(camera.depth(xyz), xc[:, 2])
    assert camera.K[0, 0] == pytest.approx(768 / 2 / np.tan(np.radians(camera.fov_deg) / 2))


def test_from_krt_round_trip(camera: Camera) -> None:
    back = Camera.from_krt(camera.K, camera.R, camera.t, image_size=camera.image_size)
    np.testing.assert_allclose(back.K, camera.K, atol=1e-9)
    np.testing.assert_allclose(back.R, camera.R, atol=1e-12)
    np.testing.assert_allclose(back.position, camera.position, atol=1e-12)


@pytest.mark.parametrize(
    ("k", "message"),
    [
        ([[800, 0, 380], [0, 50, 290], [0, 0, 1]], "pixel aspect"),
        ([[800, 5, 380], [0, 800, 290], [0, 0, 1]], "no skew"),
        ([[800, 0, 380], [0, 800, 290], [0, 0.1, 1]], "upper-triangular"),
    ],
)
def test_from_krt_refuses_what_the_model_cannot_represent(camera: Camera, k: list[list[float]], message: str) -> None:
    with pytest.raises(CalibrationError, match=message):
        Camera.from_krt(np.array(k, dtype=float), camera.R, camera.t, image_size=(768, 576))


def test_from_krt_refuses_a_reflection(camera: Camera) -> None:
    with pytest.raises(CalibrationError, match="rotation matrix"):
        Camera.from_krt(camera.K, -camera.R, camera.t, image_size=(768, 576))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("fov_deg", 180.0, r"fov_deg = 180.0: expected a number in \(0, 180\)"),
        ("fov_deg", float("nan"), "fov_deg"),
        ("image_size", (768, 1), "image_size"),
        ("principal_point", (1.0, float("inf")), "principal_point"),
        ("position", (0.0, 0.0), "position"),
        ("k1", float("nan"), "k1"),
    ],
)
def test_invalid_parameters_are_refused(camera: Camera, field: str, value: object, message: str) -> None:
    with pytest.raises(CalibrationError, match=message):
        replace(camera, **{field: value})


def test_the_opengl_view_looks_down_minus_z(camera: Camera) -> None:
    xyz = box_object(30)
    eye = np.hstack([xyz, np.ones((len(xyz), 1))]) @ camera.opengl_view().T
    assert np.all(eye[:, 2] < 0)  # OpenGL's camera looks down -z
    np.testing.assert_allclose(eye[:, :3] * [1, -1, -1], camera.to_camera_frame(xyz), atol=1e-12)


def test_opencv_export_projects_like_cv2(camera: Camera) -> None:
    cam = replace(camera, k1=-0.15, k2=0.04)
    cv = cam.to_opencv()
    xyz = box_object(20)
    uv_cv, _ = cv2.projectPoints(xyz, cv["rvec"], cv["tvec"], cv["camera_matrix"], cv["dist_coeffs"])
    np.testing.assert_allclose(uv_cv.reshape(-1, 2), cam.project(xyz), atol=1e-6)
    rot_cv, _ = cv2.Rodrigues(cv["rvec"])
    np.testing.assert_allclose(rot_cv, cam.R, atol=1e-12)


def test_undistort_pixels_inverts_projection_distortion(camera: Camera) -> None:
    cam = replace(camera, k1=-0.2, k2=0.05)
    xyz = box_object(20)
    np.testing.assert_allclose(
        cam.undistort_pixels(cam.project(xyz)), replace(cam, k1=0.0, k2=0.0).project(xyz), atol=1e-6
    )


def test_json_round_trip_and_krt_only_files(camera: Camera) -> None:
    cam = replace(camera, k1=-0.1)
    obj = json.loads(json.dumps(cam.to_json()))
    assert camera_from_json(obj, "test") == cam
    krt_only = {key: obj[key] for key in ("image_size", "K", "R", "t", "distortion")}
    back = camera_from_json(krt_only, "test")
    np.testing.assert_allclose(back.project(box_object()), cam.project(box_object()), atol=1e-6)


def test_json_with_disagreeing_krt_is_refused(camera: Camera) -> None:
    obj = camera.to_json()
    obj["t"] = [0.0, 0.0, 1.0]
    with pytest.raises(CalibrationError, match="t = .* disagrees with fov_deg"):
        camera_from_json(obj, "camera file 'x.json'")


def test_json_missing_fields_is_refused() -> None:
    with pytest.raises(
        CalibrationError, match="expected either fov_deg, principal_point, euler_deg, position or K, R, t"
    ):
        camera_from_json({"image_size": [768, 576], "fov_deg": 40}, "camera file 'x.json'")
    with pytest.raises(CalibrationError, match="missing 'image_size'"):
        camera_from_json({}, "camera file 'x.json'")
