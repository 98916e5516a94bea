"""The predicted 3D error of a stereo pair against Monte Carlo."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.errors import CalibrationError
from authoring.geometry.calibration import calibrate
from authoring.geometry.stereo_error import predicted_stereo_error
from authoring.geometry.triangulation import triangulate
from tests.authoring.geometry.synthetic import IMAGE_SIZE, box_object, clicks, rig


def test_click_noise_part_matches_monte_carlo() -> None:
    left, right = rig(0)
    point = np.array([0.02, -0.01, 0.03])
    pred = predicted_stereo_error(left, right, point, click_noise_px=0.5)
    n = 4000
    rng = np.random.default_rng(0)
    ul = left.project(np.repeat(point[None], n, 0)) + rng.normal(0, 0.5, (n, 2))
    ur = right.project(np.repeat(point[None], n, 0)) + rng.normal(0, 0.5, (n, 2))
    err = triangulate(left, right, ul, ur).xyz - point
    assert pred.rms_m == pytest.approx(float(np.sqrt(np.mean(np.sum(err**2, axis=1)))), rel=0.05)
    direction = pred.depth_direction
    assert pred.depth_std_m == pytest.approx(float(np.std(err @ direction)), rel=0.05)
    assert pred.depth_std_m > 3 * pred.lateral_std_m  # a 120 mm baseline at 0.8 m: depth dominates
    assert pred.calibration_rms_m == 0.0


def test_calibration_part_matches_monte_carlo_over_recalibrations() -> None:
    left, right = rig(1)
    xyz = box_object(12, 1)
    centre = np.zeros(3)
    runs = []
    for i in range(60):
        cl = calibrate(xyz, clicks(left, xyz, 0.5, 10 + i), IMAGE_SIZE).camera
        cr = calibrate(xyz, clicks(right, xyz, 0.5, 500 + i), IMAGE_SIZE).camera
        runs.append(triangulate(cl, cr, left.project(centre[None]), right.project(centre[None])).xyz[0])
    mc = float(np.sqrt(np.mean(np.sum(np.array(runs) ** 2, axis=1))))
    cal_l = calibrate(xyz, clicks(left, xyz, 0.5, 1), IMAGE_SIZE)
    cal_r = calibrate(xyz, clicks(right, xyz, 0.5, 2), IMAGE_SIZE)
    pred = predicted_stereo_error(
        cal_l.camera,
        cal_r.camera,
        centre,
        click_noise_px=0.0,
        left_covariance=cal_l.parameter_covariance,
        right_covariance=cal_r.parameter_covariance,
    )
    assert pred.click_rms_m == 0.0
    # One calibration's own covariance estimates the spread over many: within a factor 1.6.
    assert mc / 1.6 < pred.calibration_rms_m < mc * 1.6


@pytest.mark.parametrize(
    ("point", "noise", "message"),
    [
        ((0.0, 0.0), 0.5, "expected 3 finite numbers"),
        ((0.0, 0.0, 0.0), -1.0, "click_noise_px = -1.0"),
        ((0.0, 0.0, 5.0), 0.5, "is behind a camera"),
    ],
)
def test_refusals(point: tuple[float, ...], noise: float, message: str) -> None:
    left, right = rig(0)
    with pytest.raises(CalibrationError, match=message):
        predicted_stereo_error(left, right, point, click_noise_px=noise)
