"""Joint stereo refinement (stereo matches + priors): against truth, the separate fits, and refusals."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.errors import CalibrationError
from authoring.geometry import calibrate, triangulate
from authoring.geometry.bundle import Bundle
from authoring.geometry.parameter_vector import N_PARAMS, Problem, blank_params, params_from_camera
from authoring.geometry.priors import CalibrationPriors
from authoring.geometry.stereo_refine import calibrate_stereo, refine_calibration, refine_stereo
from tests.authoring.geometry.synthetic import IMAGE_SIZE, box_object, clicks, rig


def _trial(seed: int, n_matches: int = 40) -> dict[str, object]:
    left, right = rig(seed)
    obj = box_object(12, seed)
    rng = np.random.default_rng(seed + 500)
    scene = rng.uniform(-0.1, 0.1, (n_matches, 3))
    held = rng.uniform(-0.1, 0.1, (60, 3))
    return {
        "cams": (left, right),
        "obj": obj,
        "scene": scene,
        "held": held,
        "uv": [clicks(left, obj, 0.5, seed), clicks(right, obj, 0.5, seed + 1)],
        "scene_uv": [c.project(scene) + rng.normal(0, 0.5, (n_matches, 2)) for c in (left, right)],
        "held_uv": [c.project(held) + rng.normal(0, 0.5, (60, 2)) for c in (left, right)],
    }


def _refine(t: dict, priors: CalibrationPriors | None = None, matches: bool = True):  # type: ignore[no-untyped-def]
    fits = [calibrate(t["obj"], t["uv"][k], IMAGE_SIZE) for k in range(2)]
    ref = refine_stereo(
        fits[0],
        fits[1],
        t["obj"],
        t["uv"][0],
        t["obj"],
        t["uv"][1],
        scene_uv_left=t["scene_uv"][0] if matches else None,
        scene_uv_right=t["scene_uv"][1] if matches else None,
        priors=priors,
    )
    return fits, ref


def _held_error(t: dict, left, right) -> np.ndarray:  # type: ignore[no-untyped-def]
    xyz = triangulate(left, right, t["held_uv"][0], t["held_uv"][1]).xyz
    return np.linalg.norm(xyz - t["held"], axis=1)


def test_without_matches_or_priors_it_is_the_separate_calibration() -> None:
    t = _trial(0)
    fits, ref = _refine(t, matches=False)
    for fit, cal in ((fits[0], ref.left), (fits[1], ref.right)):
        assert np.allclose(cal.camera.position, fit.camera.position, atol=1e-6)
        assert abs(cal.camera.fov_deg - fit.camera.fov_deg) < 1e-4  # both stop at LM tolerances
        # The same matrix up to the residual variance, which the joint fit pools over both cameras.
        pooled = float(np.sum(ref.left.residuals_uv_px**2) + np.sum(ref.right.residuals_uv_px**2)) / (48 - 18)
        own = float(np.sum(fit.residuals_uv_px**2)) / (24 - 9)
        assert np.allclose(cal.covariance * own / pooled, fit.covariance, rtol=1e-3, atol=1e-12)
    assert ref.scene_xyz.shape == (0, 3) and ref.scene_rms_px == 0.0


def test_matches_bring_the_pair_closer_to_truth_and_estimate_the_scene() -> None:
    separate, joint = [], []
    for seed in range(3):
        t = _trial(seed)
        fits, ref = _refine(t)
        separate.append(_held_error(t, fits[0].camera, fits[1].camera))
        joint.append(_held_error(t, ref.left.camera, ref.right.camera))
        assert np.median(np.linalg.norm(ref.scene_xyz - t["scene"], axis=1)) < 0.01
        assert 0.2 < ref.scene_rms_px < 0.8  # the click noise, 0.5 px
        assert ref.left.parameter_names == fits[0].parameter_names
        assert ref.left.uncertainty["fov_deg"] < fits[0].uncertainty["fov_deg"]
    assert np.median(np.concatenate(joint)) < 0.95 * np.median(np.concatenate(separate))


def test_priors_pull_towards_their_values() -> None:
    t = _trial(1)
    centre = np.array([(IMAGE_SIZE[0] - 1) / 2, (IMAGE_SIZE[1] - 1) / 2])
    _, tight = _refine(
        t,
        CalibrationPriors(
            principal_point_sigma_px=1e-3, baseline_m=0.125, baseline_sigma_m=1e-7, equal_focal_sigma_px=1e-4
        ),
        matches=False,
    )
    assert np.allclose(tight.left.camera.principal_point, centre, atol=0.01)
    assert np.allclose(tight.right.camera.principal_point, centre, atol=0.01)
    assert abs(tight.baseline_m - 0.125) < 1e-5
    assert abs(tight.left.camera.focal_px - tight.right.camera.focal_px) < 0.01
    fits, loose = _refine(t, CalibrationPriors(principal_point_sigma_px=1e6), matches=False)
    assert np.allclose(loose.left.camera.principal_point, fits[0].camera.principal_point, atol=1e-3)
    _, mid = _refine(t, CalibrationPriors(principal_point_sigma_px=10.0), matches=False)
    assert mid.left.uncertainty["cx_px"] < 10.0 < fits[0].uncertainty["cx_px"]


def test_single_camera_principal_point_prior() -> None:
    t = _trial(2)
    fit = calibrate(t["obj"], t["uv"][0], IMAGE_SIZE)
    centre = np.array([(IMAGE_SIZE[0] - 1) / 2, (IMAGE_SIZE[1] - 1) / 2])
    cal = refine_calibration(fit, t["obj"], t["uv"][0], CalibrationPriors(principal_point_sigma_px=5.0))
    truth = np.asarray(t["cams"][0].principal_point)
    assert np.linalg.norm(np.subtract(cal.camera.principal_point, centre)) < np.linalg.norm(
        np.subtract(fit.camera.principal_point, centre)
    )
    assert np.linalg.norm(np.subtract(cal.camera.principal_point, truth)) < 15.0
    assert cal.rms_px >= fit.rms_px - 1e-9  # the prior costs some fit to the clicks
    other = CalibrationPriors(principal_point_sigma_px=1e-3, principal_point=(380.0, 290.0))
    assert np.allclose(
        refine_calibration(fit, t["obj"], t["uv"][0], other).camera.principal_point, (380, 290), atol=0.01
    )


def test_bundle_jacobian_matches_finite_differences() -> None:
    t = _trial(3, n_matches=5)
    cams = t["cams"]
    free = np.ones(N_PARAMS, dtype=bool)
    free[9:] = False
    problems = [
        Problem(xyz=t["obj"], uv=t["uv"][k], image_size=IMAGE_SIZE, free=free, fixed=blank_params()) for k in range(2)
    ]
    priors = CalibrationPriors(
        principal_point_sigma_px=3.0, baseline_m=0.1, baseline_sigma_m=0.002, equal_focal_sigma_px=2.0
    )
    bundle = Bundle(problems=problems, scene_uv=t["scene_uv"], priors=priors)
    fulls = [params_from_camera(c) + np.r_[0.01, 1, -1, 0.01, 0.02, -0.01, 0.003, 0.001, -0.002, 0, 0, 0] for c in cams]
    euler = bundle.euler_problems(fulls)
    theta = bundle.pack(euler, t["scene"] + 0.002)
    r, jac = bundle.evaluate(theta, euler)
    numeric = np.empty_like(jac)
    for i in range(len(theta)):
        h = 1e-6 * max(1.0, abs(theta[i]))
        up, down = theta.copy(), theta.copy()
        up[i] += h
        down[i] -= h
        numeric[:, i] = (bundle.evaluate(up, euler)[0] - bundle.evaluate(down, euler)[0]) / (2 * h)
    assert np.allclose(jac, numeric, rtol=1e-4, atol=1e-3 * np.abs(jac).max())


def test_deterministic_and_calibrate_stereo_matches_refine() -> None:
    t = _trial(4, n_matches=20)
    priors = CalibrationPriors(principal_point_sigma_px=10.0, baseline_m=0.12, baseline_sigma_m=0.001)
    a = calibrate_stereo(
        t["obj"],
        t["uv"][0],
        IMAGE_SIZE,
        t["obj"],
        t["uv"][1],
        IMAGE_SIZE,
        scene_uv_left=t["scene_uv"][0],
        scene_uv_right=t["scene_uv"][1],
        priors=priors,
    )
    b = calibrate_stereo(
        t["obj"],
        t["uv"][0],
        IMAGE_SIZE,
        t["obj"],
        t["uv"][1],
        IMAGE_SIZE,
        scene_uv_left=t["scene_uv"][0],
        scene_uv_right=t["scene_uv"][1],
        priors=priors,
    )
    assert a.left.camera == b.left.camera and a.right.camera == b.right.camera
    assert np.array_equal(a.scene_xyz, b.scene_xyz) and np.array_equal(a.left.covariance, b.left.covariance)
    assert a.report_json()["n_matches"] == 20 and a.report_json()["priors"]["baseline_m"] == 0.12


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"baseline_m": 0.12}, "expected both (the measured baseline and its standard deviation) or neither"),
        ({"principal_point_sigma_px": -1.0}, "principal_point_sigma_px = -1.0: expected a positive finite number"),
        ({"click_noise_px": float("nan")}, "click_noise_px = nan: expected a positive finite number"),
        ({"principal_point": (1.0, 2.0)}, "without principal_point_sigma_px"),
        ({"principal_point": (1.0, float("inf")), "principal_point_sigma_px": 1.0}, "expected two finite pixel"),
    ],
)
def test_prior_refusals(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(CalibrationError, match=message.replace("(", r"\(").replace(")", r"\)")):
        CalibrationPriors(**kwargs)  # type: ignore[arg-type]


def test_match_refusals() -> None:
    t = _trial(5, n_matches=10)
    fits = [calibrate(t["obj"], t["uv"][k], IMAGE_SIZE) for k in range(2)]
    args = (fits[0], fits[1], t["obj"], t["uv"][0], t["obj"], t["uv"][1])
    with pytest.raises(CalibrationError, match="need the clicks of both views"):
        refine_stereo(*args, scene_uv_left=t["scene_uv"][0])
    with pytest.raises(CalibrationError, match=r"shapes \(10, 2\) and \(9, 2\): expected two \(M, 2\) arrays"):
        refine_stereo(*args, scene_uv_left=t["scene_uv"][0], scene_uv_right=t["scene_uv"][1][:9])
    bad = t["scene_uv"][1].copy()
    bad[3, 1] = np.nan
    with pytest.raises(CalibrationError, match="scene match 3 is not finite"):
        refine_stereo(*args, scene_uv_left=t["scene_uv"][0], scene_uv_right=bad)
    wrong = t["scene_uv"][1].copy()
    wrong[7, 1] += 80.0  # a mismatch: far off the epipolar line
    with pytest.raises(CalibrationError, match=r"scene match 7 .* reprojects .* px .*allowed: 20 px.*remove it"):
        refine_stereo(*args, scene_uv_left=t["scene_uv"][0], scene_uv_right=wrong)
    with pytest.raises(CalibrationError, match="the baseline and equal-focal priors need both cameras"):
        refine_calibration(fits[0], t["obj"], t["uv"][0], CalibrationPriors(baseline_m=0.1, baseline_sigma_m=0.01))
