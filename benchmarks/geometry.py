"""Benchmark of camera calibration and triangulation on synthetic stereo rigs, against the geometry targets.

Each trial: two 768 x 576 cameras 120 mm apart about 0.8 m from a 12-point calibration object (markers
in a 200 mm cube), random small changes of pose, field of view (40-50 deg) and principal point
(+-8 px), clicks with 0.5 px Gaussian noise. Both cameras are calibrated; 50 held-out points in the
object's volume are clicked (0.5 px) in both views and triangulated with the estimated and with the
true cameras, from the same clicks.

Reported: median 3D error with estimated and true cameras and their ratio (also with the principal
point fixed at the image centre, with 24 and 48 calibration points, and the first-order prediction at
the object's centre from the calibrations' own covariances); calibration time per camera of the
fast path, the paper's method and OpenCV's calibrateCamera (intrinsic guess) as the baseline;
run-to-run determinism; triangulation throughput against cv2.triangulatePoints; the ratio with more
calibration points (`--help` shows how to run it).

Opt-in joint refinements (`authoring.geometry.stereo_refine`, `authoring calibrate-stereo`), same trials,
same clicks, same held-out points and the same true-camera baseline; the extra information each uses is
drawn from its own random stream, so the trials above are unchanged: a principal-point prior (10 px
around the image centre; the rig's true offsets are up to 8 px), a baseline measured with a ruler
(true 120 mm plus N(0, 1 mm) measurement error, sigma 1 mm), and stereo matches of --matches other
scene points (uniform in the object's 200 mm cube, independent of the held-out points, 0.5 px clicks,
their 3D never used).
"""

from __future__ import annotations

import json
import logging
import math
import time
from typing import Any

import cv2
import numpy as np

from authoring.geometry import CalibrationOptions, Camera, calibrate, predicted_stereo_error, triangulate
from authoring.geometry import projection as pj
from authoring.geometry.priors import CalibrationPriors
from authoring.geometry.stereo_refine import refine_calibration, refine_stereo
from protocol.util.command_line import add_json_option, non_negative_int, positive_int, script_parser

SIZE = (768, 576)
NOISE_PX = 0.5
HELD_OUT = 50


def _look_at(
    position: np.ndarray, target: np.ndarray, fov_deg: float, pp: tuple[float, float], roll_deg: float
) -> Camera:
    z = target - position
    z /= np.linalg.norm(z)
    x = np.cross([0.0, -1.0, 0.0], z)
    x /= np.linalg.norm(x)
    rot = pj.rotation_from_rotvec(np.array([0.0, 0.0, math.radians(roll_deg)])) @ np.stack([x, np.cross(z, x), z])
    return Camera(
        image_size=SIZE,
        fov_deg=fov_deg,
        principal_point=pp,
        euler_deg=tuple(np.degrees(pj.euler_from_rotation(rot))),
        position=tuple(position),
    )


def trial_setup(seed: int, n_points: int = 12) -> dict[str, Any]:
    """True cameras, object, calibration clicks, held-out points and their clicks of one trial."""
    rng = np.random.default_rng(seed)
    centre = rng.normal(0.0, 0.01, 3)
    base = np.array([0.0, 0.05, 0.8]) + rng.normal(0.0, 0.02, 3)
    cams = [
        _look_at(
            base + [side * 0.06, 0.0, 0.0],
            centre,
            float(rng.uniform(40, 50)),
            (383.5 + rng.uniform(-8, 8), 287.5 + rng.uniform(-8, 8)),
            float(rng.normal(0, 1)),
        )
        for side in (-1.0, 1.0)
    ]
    obj = centre + rng.uniform(-0.1, 0.1, (n_points, 3))
    held = centre + rng.uniform(-0.1, 0.1, (HELD_OUT, 3))
    return {
        "cams": cams,
        "obj": obj,
        "uv_cal": [c.project(obj) + rng.normal(0, NOISE_PX, (n_points, 2)) for c in cams],
        "held": held,
        "uv_held": [c.project(held) + rng.normal(0, NOISE_PX, (HELD_OUT, 2)) for c in cams],
    }


def _timed(fn: Any, *args: Any) -> tuple[Any, float]:
    start = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - start


def _cv2_calibrate(obj: np.ndarray, uv: np.ndarray) -> None:
    guess = np.array([[700.0, 0.0, 383.5], [0.0, 700.0, 287.5], [0.0, 0.0, 1.0]])
    flags = (
        cv2.CALIB_USE_INTRINSIC_GUESS
        | cv2.CALIB_FIX_ASPECT_RATIO
        | cv2.CALIB_ZERO_TANGENT_DIST
        | cv2.CALIB_FIX_K1
        | cv2.CALIB_FIX_K2
        | cv2.CALIB_FIX_K3
    )
    cv2.calibrateCamera([obj.astype(np.float32)], [uv.astype(np.float32)], SIZE, guess, np.zeros(5), flags=flags)


def _errors(trial: dict[str, Any], cams: list[Camera]) -> np.ndarray:
    result = triangulate(cams[0], cams[1], trial["uv_held"][0], trial["uv_held"][1])
    return np.asarray(np.linalg.norm(result.xyz - trial["held"], axis=1), dtype=float)


BASELINE_SIGMA_M = 0.001
PP_SIGMA_PX = 10.0
# name -> (number of scene matches (0: none; None: --matches), principal-point prior, baseline prior)
REFINEMENTS: dict[str, tuple[int | None, bool, bool]] = {
    "pp_prior": (0, True, False),
    "pp_baseline_priors": (0, True, True),
    "matches": (None, False, False),
    "matches_pp_prior": (None, True, False),
    "matches_pp_baseline_priors": (None, True, True),
}


def _refined_cameras(
    t: dict[str, Any], seed: int, fits: list[Any], n_matches: int, pp: bool, base: bool
) -> list[Camera]:
    """The trial's pair refined with what a lab could add: matches of other scene points, priors."""
    rng = np.random.default_rng([seed, 77])  # its own stream: trial_setup's draws are untouched
    centre = 0.5 * (t["obj"].min(axis=0) + t["obj"].max(axis=0))
    scene = centre + rng.uniform(-0.1, 0.1, (n_matches, 3))
    scene_uv = [c.project(scene) + rng.normal(0, NOISE_PX, (n_matches, 2)) for c in t["cams"]]
    true_base = float(np.linalg.norm(np.subtract(t["cams"][0].position, t["cams"][1].position)))
    measured = true_base + float(np.random.default_rng([seed, 88]).normal(0.0, BASELINE_SIGMA_M))
    priors = CalibrationPriors(
        click_noise_px=NOISE_PX,
        principal_point_sigma_px=PP_SIGMA_PX if pp else None,
        baseline_m=measured if base else None,
        baseline_sigma_m=BASELINE_SIGMA_M if base else None,
    )
    if n_matches == 0 and not base:
        return [refine_calibration(fits[k], t["obj"], t["uv_cal"][k], priors).camera for k in range(2)]
    ref = refine_stereo(
        fits[0],
        fits[1],
        t["obj"],
        t["uv_cal"][0],
        t["obj"],
        t["uv_cal"][1],
        scene_uv_left=scene_uv[0] if n_matches else None,
        scene_uv_right=scene_uv[1] if n_matches else None,
        priors=priors,
    )
    return [ref.left.camera, ref.right.camera]


def run_refinements(trials: int, n_matches: int) -> dict[str, float]:
    """Ratio (median 3D error, refined / true cameras, same held-out clicks) of each opt-in refinement."""
    err_true: list[np.ndarray] = []
    err: dict[str, list[np.ndarray]] = {name: [] for name in REFINEMENTS}
    for seed in range(trials):
        t = trial_setup(seed)
        fits = [calibrate(t["obj"], t["uv_cal"][k], SIZE) for k in range(2)]
        err_true.append(_errors(t, t["cams"]))
        for name, (m, pp, base) in REFINEMENTS.items():
            err[name].append(_errors(t, _refined_cameras(t, seed, fits, n_matches if m is None else m, pp, base)))
    med_true = float(np.median(np.concatenate(err_true)))
    return {name: float(np.median(np.concatenate(e))) / med_true for name, e in err.items()}


def run(trials: int, paper_trials: int, sweep_trials: int) -> dict[str, Any]:
    opts = {
        "fast": CalibrationOptions(),
        "paper": CalibrationOptions(method="paper"),
        "fixed_pp": CalibrationOptions(fix_principal_point=True),
    }
    err_true, err_est, err_fixed, err_paper, err_true_paper, predicted_ratio = [], [], [], [], [], []
    paper_warned = 0
    times: dict[str, list[float]] = {"fast": [], "paper": [], "opencv": []}
    paper_vs_fast_m = 0.0
    for seed in range(trials):
        t = trial_setup(seed)
        fits = []
        for k in range(2):
            fit, dt = _timed(calibrate, t["obj"], t["uv_cal"][k], SIZE, opts["fast"])
            fits.append(fit)
            times["fast"].append(dt)
            times["opencv"].append(_timed(_cv2_calibrate, t["obj"], t["uv_cal"][k])[1])
        err_true.append(_errors(t, t["cams"]))
        err_est.append(_errors(t, [f.camera for f in fits]))
        err_fixed.append(
            _errors(t, [calibrate(t["obj"], t["uv_cal"][k], SIZE, opts["fixed_pp"]).camera for k in range(2)])
        )
        centre = 0.5 * (t["obj"].min(axis=0) + t["obj"].max(axis=0))
        with_cal = predicted_stereo_error(
            fits[0].camera,
            fits[1].camera,
            centre,
            click_noise_px=NOISE_PX,
            left_covariance=fits[0].parameter_covariance,
            right_covariance=fits[1].parameter_covariance,
        )
        predicted_ratio.append(with_cal.rms_m / with_cal.click_rms_m)
        if seed < paper_trials:
            paper = []
            for k in range(2):
                fit, dt = _timed(calibrate, t["obj"], t["uv_cal"][k], SIZE, opts["paper"])
                paper.append(fit)
                times["paper"].append(dt)
                paper_warned += bool(fit.warnings)
                gap = np.linalg.norm(np.subtract(fit.camera.position, fits[k].camera.position))
                paper_vs_fast_m = max(paper_vs_fast_m, float(gap))
            err_paper.append(_errors(t, [f.camera for f in paper]))
            err_true_paper.append(err_true[-1])
    # Determinism: the same input twice, bit for bit.
    deterministic = True
    for seed in range(min(trials, 10)):
        t = trial_setup(seed)
        methods = ("fast", "paper") if seed < min(paper_trials, 2) else ("fast",)
        for method in methods:
            a = calibrate(t["obj"], t["uv_cal"][0], SIZE, opts[method])
            b = calibrate(t["obj"], t["uv_cal"][0], SIZE, opts[method])
            deterministic &= a.camera == b.camera and bool(np.array_equal(a.covariance, b.covariance))
    # More calibration points: where the 3D error ratio goes.
    sweep = {}
    for n in (24, 48):
        e_t, e_e = [], []
        for seed in range(sweep_trials):
            t = trial_setup(10_000 + seed, n_points=n)
            cams = [calibrate(t["obj"], t["uv_cal"][k], SIZE).camera for k in range(2)]
            e_t.append(_errors(t, t["cams"]))
            e_e.append(_errors(t, cams))
        sweep[n] = float(np.median(np.concatenate(e_e)) / np.median(np.concatenate(e_t)))
    # Triangulation throughput.
    t = trial_setup(0)
    n_tri = 100_000
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.1, 0.1, (n_tri, 3))
    ul = t["cams"][0].project(pts) + rng.normal(0, NOISE_PX, (n_tri, 2))
    ur = t["cams"][1].project(pts) + rng.normal(0, NOISE_PX, (n_tri, 2))
    tri = {
        "paper_refined": _timed(lambda: triangulate(t["cams"][0], t["cams"][1], ul, ur))[1],
        "paper_iterative": _timed(lambda: triangulate(t["cams"][0], t["cams"][1], ul, ur, refine=False))[1],
        "linear": _timed(lambda: triangulate(t["cams"][0], t["cams"][1], ul, ur, method="linear", refine=False))[1],
        "cv2_triangulatePoints": _timed(lambda: cv2.triangulatePoints(t["cams"][0].P, t["cams"][1].P, ul.T, ur.T))[1],
    }
    med_true = float(np.median(np.concatenate(err_true)))
    med_est = float(np.median(np.concatenate(err_est)))
    out: dict[str, Any] = {
        "trials": trials,
        "paper_trials": paper_trials,
        "median_3d_error_true_cameras_mm": med_true * 1000,
        "median_3d_error_estimated_cameras_mm": med_est * 1000,
        "error_ratio_fast": med_est / med_true,
        "error_ratio_predicted_at_centre": float(np.median(predicted_ratio)),
        "error_ratio_by_points": {"12": med_est / med_true, **{str(k): v for k, v in sweep.items()}},
        "error_ratio_fixed_principal_point": float(np.median(np.concatenate(err_fixed))) / med_true,
        "paper_cameras_with_ambiguity_warning": paper_warned,
        "calibration_ms_per_camera": {k: 1000 * float(np.median(v)) for k, v in times.items() if v},
        "calibration_ms_per_camera_max": {k: 1000 * float(np.max(v)) for k, v in times.items() if v},
        "deterministic": deterministic,
        "paper_vs_fast_max_position_gap_m": paper_vs_fast_m,
        "triangulation_points_per_s": {k: n_tri / v for k, v in tri.items()},
    }
    if err_paper:
        out["error_ratio_paper"] = float(
            np.median(np.concatenate(err_paper)) / np.median(np.concatenate(err_true_paper))
        )
    out["targets"] = {
        "error_ratio_le_1.10": out["error_ratio_fast"] <= 1.10,
        "error_ratio_le_1.10_opt_in_matches_pp_baseline": None,
        "identical_across_runs": deterministic,
        "fast_under_50_ms_per_camera": out["calibration_ms_per_camera_max"]["fast"] < 50.0,
    }
    return out


def _refinement_rows(r: dict[str, Any]) -> list[tuple[str, str]]:
    ref = r.get("error_ratio_opt_in")
    if not ref:
        return []
    m = r["opt_in_matches"]
    labels = {
        "pp_prior": f"opt-in: principal-point prior {PP_SIGMA_PX:g} px",
        "pp_baseline_priors": f"opt-in: + baseline prior {BASELINE_SIGMA_M * 1000:g} mm",
        "matches": f"opt-in: {m} stereo matches (joint)",
        "matches_pp_prior": f"opt-in: {m} matches + pp prior",
        "matches_pp_baseline_priors": f"opt-in: {m} matches + pp + baseline",
    }
    return [
        (labels[k], f"{v:.3f}" + ("  (target <= 1.10)" if k == "matches_pp_baseline_priors" else ""))
        for k, v in ref.items()
    ]


def _table(r: dict[str, Any]) -> str:
    ms, mx = r["calibration_ms_per_camera"], r["calibration_ms_per_camera_max"]
    tri = r["triangulation_points_per_s"]
    rows = [
        ("trials (paper method on)", f"{r['trials']} ({r['paper_trials']})"),
        ("median 3D error, true cameras", f"{r['median_3d_error_true_cameras_mm']:.3f} mm"),
        ("median 3D error, estimated (fast)", f"{r['median_3d_error_estimated_cameras_mm']:.3f} mm"),
        ("ratio estimated / true, fast", f"{r['error_ratio_fast']:.3f}  (target <= 1.10)"),
        ("ratio, paper's method", f"{r.get('error_ratio_paper', float('nan')):.3f}"),
        ("ratio predicted at the centre (1st order)", f"{r['error_ratio_predicted_at_centre']:.3f}"),
        ("ratio, principal point fixed at centre", f"{r['error_ratio_fixed_principal_point']:.3f}"),
        (
            "ratio with 24 / 48 points",
            f"{r['error_ratio_by_points']['24']:.3f} / {r['error_ratio_by_points']['48']:.3f}",
        ),
        *_refinement_rows(r),
        ("calibration, fast (median / max)", f"{ms['fast']:.2f} / {mx['fast']:.2f} ms per camera  (target < 50)"),
        (
            "calibration, paper (median / max)",
            f"{ms.get('paper', float('nan')):.0f} / {mx.get('paper', float('nan')):.0f} ms per camera",
        ),
        (
            "calibration, cv2.calibrateCamera",
            f"{ms['opencv']:.2f} ms per camera (fast / cv2 = {ms['fast'] / ms['opencv']:.1f}x)",
        ),
        ("paper vs fast, max position gap", f"{r['paper_vs_fast_max_position_gap_m'] * 1000:.4f} mm"),
        (
            "paper: cameras with a minima warning",
            f"{r['paper_cameras_with_ambiguity_warning']} of {2 * r['paper_trials']}",
        ),
        ("identical across runs", str(r["deterministic"])),
        ("triangulation, paper + refinement", f"{tri['paper_refined']:,.0f} points/s"),
        ("triangulation, paper iterative", f"{tri['paper_iterative']:,.0f} points/s"),
        ("triangulation, linear", f"{tri['linear']:,.0f} points/s"),
        ("triangulation, cv2.triangulatePoints", f"{tri['cv2_triangulatePoints']:,.0f} points/s"),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {v}" for k, v in rows]
    lines.append(
        "targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in r["targets"].items() if v is not None)
    )
    return "\n".join(lines)


def main() -> None:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/geometry.py --trials 200 --paper-trials 20    # the figures of docs/performance.md",
            ".venv/bin/python benchmarks/geometry.py --trials 20 --refine-trials 0     # quicker, no joint refinements",
            ".venv/bin/python benchmarks/geometry.py --json                            # one JSON object",
        ],
    )
    parser.add_argument("--trials", type=positive_int, default=200, help="calibration trials (default 200)")
    parser.add_argument("--paper-trials", type=non_negative_int, default=20,
                        help="trials also calibrated by the paper's method")  # fmt: skip
    parser.add_argument("--sweep-trials", type=positive_int, default=50, help="trials per point count of the sweep")
    parser.add_argument(
        "--refine-trials",
        type=non_negative_int,
        default=None,
        help="trials of the opt-in joint refinements (default: --trials; 0: skip)",
    )
    parser.add_argument("--matches", type=positive_int, default=100,
                        help="stereo matches per trial for the refinements")  # fmt: skip
    add_json_option(parser, "print one JSON object instead of the table")
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)  # calibration warnings are counted in the results instead
    result = run(args.trials, min(args.paper_trials, args.trials), args.sweep_trials)
    refine_trials = args.trials if args.refine_trials is None else args.refine_trials
    if refine_trials > 0:
        ratios = run_refinements(refine_trials, args.matches)
        result["refine_trials"], result["opt_in_matches"], result["error_ratio_opt_in"] = (
            refine_trials,
            args.matches,
            ratios,
        )
        result["targets"]["error_ratio_le_1.10_opt_in_matches_pp_baseline"] = (
            ratios["matches_pp_baseline_priors"] <= 1.10
        )
    else:
        del result["targets"]["error_ratio_le_1.10_opt_in_matches_pp_baseline"]
    print(json.dumps(result, indent=2) if args.json else _table(result))


if __name__ == "__main__":
    main()
