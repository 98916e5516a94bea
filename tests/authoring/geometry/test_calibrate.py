"""Calibration against synthetic ground truth, OpenCV, Monte Carlo, and every refusal."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from authoring.errors import CalibrationError
from authoring.geometry import calibration as calibrate_module
from authoring.geometry.calibration import CalibrationOptions, LocalMinimum, _ambiguity_warnings, calibrate
from authoring.geometry.parameter_vector import params_from_camera
from tests.authoring.geometry.synthetic import IMAGE_SIZE, box_object, clicks, look_at, rig

PAPER_FEW = CalibrationOptions(method="paper", n_starts=6)


def _param_errors(estimated: object, truth: object) -> np.ndarray:
    return np.abs(params_from_camera(estimated)[:9] - params_from_camera(truth)[:9])  # type: ignore[arg-type]


@pytest.mark.parametrize("options", [CalibrationOptions(), PAPER_FEW], ids=["fast", "paper"])
def test_noise_free_clicks_recover_the_true_camera(options: CalibrationOptions) -> None:
    truth, _ = rig(1)
    xyz = box_object(12, 1)
    result = calibrate(xyz, truth.project(xyz), IMAGE_SIZE, options)
    assert result.rms_px < 1e-5
    assert result.camera.fov_deg == pytest.approx(truth.fov_deg, abs=1e-5)
    np.testing.assert_allclose(result.camera.principal_point, truth.principal_point, atol=1e-3)
    np.testing.assert_allclose(result.camera.position, truth.position, atol=1e-7)
    np.testing.assert_allclose(result.camera.R, truth.R, atol=1e-7)
    assert result.method == options.method


def test_noisy_clicks_give_parameters_within_their_reported_uncertainty() -> None:
    truth, _ = rig(2)
    xyz = box_object(12, 2)
    result = calibrate(xyz, clicks(truth, xyz, 0.5, 2), IMAGE_SIZE)
    std = np.sqrt(np.diag(result.covariance))
    assert result.parameter_names == ("fov_deg", "cx_px", "cy_px", "rx_deg", "ry_deg", "rz_deg", "x_m", "y_m", "z_m")
    display = params_from_camera(result.camera)[:9] * calibrate_module.TO_DISPLAY[:9]
    true_display = params_from_camera(truth)[:9] * calibrate_module.TO_DISPLAY[:9]
    assert np.all(np.abs(display - true_display) < 4 * std)
    # Held-out points reproject close to where the true camera puts them.
    held_out = np.random.default_rng(5).uniform(-0.1, 0.1, (50, 3))
    assert np.median(np.linalg.norm(result.camera.project(held_out) - truth.project(held_out), axis=1)) < 0.6
    # RMS about the click noise, reduced by the 9 fitted parameters of 24 equations.
    assert 0.25 < result.rms_px < 0.75
    np.testing.assert_allclose(
        result.residuals_uv_px, result.camera.project(xyz) - clicks(truth, xyz, 0.5, 2), atol=1e-12
    )
    np.testing.assert_allclose(result.residuals_px, np.linalg.norm(result.residuals_uv_px, axis=1))


def test_uncertainty_matches_monte_carlo() -> None:
    truth, _ = rig(3)
    xyz = box_object(12, 3)
    runs = [calibrate(xyz, clicks(truth, xyz, 0.5, 100 + i), IMAGE_SIZE) for i in range(120)]
    spread = np.std([[r.camera.fov_deg, r.camera.position[2], r.camera.principal_point[0]] for r in runs], axis=0)
    predicted = np.median([[r.uncertainty[k] for k in ("fov_deg", "z_m", "cx_px")] for r in runs], axis=0)
    np.testing.assert_allclose(predicted, spread, rtol=0.3)


def test_paper_and_fast_methods_find_the_same_minimum() -> None:
    truth, _ = rig(4)
    xyz = box_object(12, 4)
    uv = clicks(truth, xyz, 0.5, 4)
    fast = calibrate(xyz, uv, IMAGE_SIZE)
    paper = calibrate(xyz, uv, IMAGE_SIZE, PAPER_FEW)
    assert paper.rms_px == pytest.approx(fast.rms_px, rel=1e-6)
    np.testing.assert_allclose(paper.camera.position, fast.camera.position, atol=1e-5)
    assert paper.camera.fov_deg == pytest.approx(fast.camera.fov_deg, abs=1e-3)
    assert len(paper.minima) >= 1 and paper.minima[0].rms_px == pytest.approx(paper.rms_px, rel=1e-6)


def test_agrees_with_opencv_calibrate_camera_with_an_intrinsic_guess() -> None:
    truth, _ = rig(4)
    xyz = box_object(12, 4)
    uv = clicks(truth, xyz, 0.5, 4)
    ours = calibrate(xyz, uv, IMAGE_SIZE)
    guess = np.array([[700.0, 0.0, 383.5], [0.0, 700.0, 287.5], [0.0, 0.0, 1.0]])
    flags = (
        cv2.CALIB_USE_INTRINSIC_GUESS
        | cv2.CALIB_FIX_ASPECT_RATIO
        | cv2.CALIB_ZERO_TANGENT_DIST
        | cv2.CALIB_FIX_K1
        | cv2.CALIB_FIX_K2
        | cv2.CALIB_FIX_K3
    )
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-12)
    rms, k, _, rvecs, tvecs = cv2.calibrateCamera(
        [xyz.astype(np.float32)],
        [uv.astype(np.float32)],
        IMAGE_SIZE,
        guess,
        np.zeros(5),
        flags=flags,
        criteria=criteria,
    )
    assert ours.rms_px == pytest.approx(rms, rel=1e-4)
    np.testing.assert_allclose(ours.camera.K, k, rtol=1e-4, atol=0.01)
    rot, _ = cv2.Rodrigues(rvecs[0])
    np.testing.assert_allclose(ours.camera.position, -rot.T @ tvecs[0].ravel(), atol=1e-5)


@pytest.mark.parametrize("options", [CalibrationOptions(), PAPER_FEW], ids=["fast", "paper"])
def test_same_input_gives_bitwise_the_same_camera(options: CalibrationOptions) -> None:
    truth, _ = rig(5)
    xyz = box_object(12, 5)
    uv = clicks(truth, xyz, 0.5, 5)
    first, second = calibrate(xyz, uv, IMAGE_SIZE, options), calibrate(xyz, uv, IMAGE_SIZE, options)
    assert first.camera == second.camera
    assert np.array_equal(first.covariance, second.covariance)


def test_radial_distortion_is_estimated_when_asked() -> None:
    truth = replace(rig(6)[0], k1=-0.25, k2=0.1)
    xyz = box_object(24, 6)
    result = calibrate(xyz, truth.project(xyz), IMAGE_SIZE, CalibrationOptions(distortion=True))
    assert result.camera.k1 == pytest.approx(-0.25, abs=1e-4)
    assert result.camera.k2 == pytest.approx(0.1, abs=1e-3)
    assert "k1" in result.parameter_names and result.rms_px < 1e-5
    plain = calibrate(xyz, truth.project(xyz), IMAGE_SIZE)
    assert plain.camera.k1 == 0.0 and plain.rms_px > 1000 * result.rms_px  # off by default


def test_fixed_principal_point_is_kept_and_allows_a_planar_object() -> None:
    truth = replace(rig(7)[0], principal_point=(383.5, 287.5))
    xyz = box_object(12, 7)
    xyz[:, 2] = 0.0
    with pytest.raises(CalibrationError, match="one plane"):
        calibrate(xyz, truth.project(xyz), IMAGE_SIZE)
    result = calibrate(xyz, truth.project(xyz), IMAGE_SIZE, CalibrationOptions(fix_principal_point=True))
    assert result.camera.principal_point == (383.5, 287.5)
    assert "cx_px" not in result.parameter_names
    np.testing.assert_allclose(result.camera.position, truth.position, atol=1e-6)
    given = calibrate(
        xyz,
        truth.project(xyz),
        IMAGE_SIZE,
        CalibrationOptions(fix_principal_point=True, principal_point=(380.0, 290.0)),
    )
    assert given.camera.principal_point == (380.0, 290.0)


def _setup(n: int = 12) -> tuple[np.ndarray, np.ndarray]:
    truth, _ = rig(8)
    xyz = box_object(n, 8)
    return xyz, truth.project(xyz)


def _refusal(xyz: np.ndarray, uv: np.ndarray, message: str, size: object = IMAGE_SIZE) -> None:
    with pytest.raises(CalibrationError, match=message):
        calibrate(xyz, uv, size)  # type: ignore[arg-type]


def test_refuses_fewer_than_seven_points() -> None:
    xyz, uv = _setup(6)
    _refusal(xyz, uv, r"6 point\(s\) given: at least 7 2D-3D matches per camera are needed .* click 1 more")


def test_refuses_nan() -> None:
    xyz, uv = _setup()
    uv[3, 1] = np.nan
    _refusal(xyz, uv, "point 3 has a non-finite coordinate")


def test_refuses_duplicated_3d_points() -> None:
    xyz, uv = _setup()
    xyz[5] = xyz[2]
    _refusal(xyz, uv, "points 2 and 5 have the same xyz")


def test_refuses_duplicated_clicks() -> None:
    xyz, uv = _setup()
    uv[9] = uv[4]
    _refusal(xyz, uv, "points 4 and 9 were clicked at the same uv")


def test_refuses_points_on_a_line() -> None:
    xyz, _ = _setup()
    t = np.linspace(-0.1, 0.1, 12)
    line = np.column_stack([t, 0.5 * t, -t])
    cam = rig(8)[0]
    _refusal(line, cam.project(line) + np.linspace(0, 5, 12)[:, None], "all 12 3D points lie on one line")


def test_refuses_points_in_a_plane_without_a_fixed_principal_point() -> None:
    xyz, _ = _setup()
    xyz[:, 1] = 0.02
    _refusal(xyz, rig(8)[0].project(xyz), "all 12 3D points lie in one plane: .* or fix the principal point")


def test_refuses_an_edge_on_view() -> None:
    xyz, uv = _setup()
    uv[:, 1] = 200.0
    _refusal(xyz, uv, "image points lie on one line")


def test_refuses_clicks_outside_the_image() -> None:
    xyz, uv = _setup()
    uv[0] = [800.0, 10.0]
    _refusal(xyz, uv, r"point 0 uv = \[800.0, 10.0\] lies outside the 768x576 image")


@pytest.mark.parametrize("size", [(768,), (0, 576), (768.5, 576)])
def test_refuses_a_bad_image_size(size: object) -> None:
    xyz, uv = _setup()
    _refusal(xyz, uv, r"image_size = .*: expected \[W, H\], two integers >= 2", size)


def test_refuses_mismatched_shapes() -> None:
    xyz, uv = _setup()
    _refusal(xyz, uv[:-1], r"expected \(N, 3\) and \(N, 2\), same N")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"method": "newton"}, "method = 'newton': expected one of fast, paper"),
        ({"n_starts": 0}, "n_starts = 0"),
        ({"fov_guess_deg": 200.0}, "fov_guess_deg = 200.0"),
        ({"principal_point": (1.0, float("nan"))}, "principal_point = .*: expected two finite pixel coordinates"),
    ],
)
def test_refuses_bad_options(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(CalibrationError, match=message):
        CalibrationOptions(**kwargs)  # type: ignore[arg-type]


def test_refuses_a_set_that_cannot_constrain_the_distortion() -> None:
    # Points that all image at one radius from the principal point: focal length, k1 and k2 all scale
    # that radius alike, so the Jacobian is rank deficient.
    cam = rig(9)[0]
    angles = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    pix = np.column_stack(
        [cam.principal_point[0] + 150 * np.cos(angles), cam.principal_point[1] + 150 * np.sin(angles)]
    )
    depths = np.linspace(0.7, 0.9, 12)
    rays = np.column_stack([(pix - cam.principal_point) / cam.focal_px, np.ones(12)]) * depths[:, None]
    xyz = (rays - cam.t) @ cam.R
    with pytest.raises(CalibrationError, match="do not constrain .*k1"):
        calibrate(xyz, pix, IMAGE_SIZE, CalibrationOptions(distortion=True))


def test_refuses_when_no_start_reaches_a_valid_camera(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(calibrate_module, "levenberg_marquardt", lambda *args: None)
    xyz, uv = _setup()
    _refusal(xyz, uv, r"calibration \(fast\): no start converged to a camera with every point in front of it")


def _minimum(position: tuple[float, float, float], rms: float) -> LocalMinimum:
    cam = look_at(np.array(position), np.zeros(3))
    return LocalMinimum(camera=cam, cost_px2=rms**2 * 12, rms_px=rms, start=0)


def test_ambiguity_warning_needs_close_cost_and_distant_pose() -> None:
    centre = np.zeros(3)
    best = _minimum((0.0, 0.0, 0.8), 0.40)
    assert _ambiguity_warnings([best], centre) == []
    far_close = _minimum((0.3, 0.0, 0.7), 0.45)
    (message,) = _ambiguity_warnings([best, far_close], centre)
    assert "two distinct camera poses fit almost equally well: rms 0.400 px" in message
    assert _ambiguity_warnings([best, _minimum((0.3, 0.0, 0.7), 2.0)], centre) == []  # clearly worse


@pytest.mark.slow
def test_paper_method_warns_on_a_telephoto_view_with_two_poses() -> None:
    # A 3 deg lens 8 m away: distance and field of view trade off, and CG finds distinct poses.
    cam = look_at(np.array([0.3, 0.4, 8.0]), np.zeros(3), fov_deg=3.0)
    xyz = box_object(12, 5)
    result = calibrate(xyz, clicks(cam, xyz, 1.0, 5), IMAGE_SIZE, CalibrationOptions(method="paper", n_starts=12))
    assert len(result.minima) >= 2
    assert any("two distinct camera poses fit almost equally well" in w for w in result.warnings)
    fast = calibrate(xyz, clicks(cam, xyz, 1.0, 5), IMAGE_SIZE)
    assert fast.rms_px == pytest.approx(result.rms_px, rel=1e-3)
