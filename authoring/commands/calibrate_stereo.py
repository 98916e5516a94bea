"""`authoring calibrate-stereo LEFT_POINTS.json RIGHT_POINTS.json`: calibrate a pair jointly."""

from __future__ import annotations

import argparse
import logging
from typing import Any

import numpy as np

from authoring.commands.calibrate import add_pixel_aspect_arguments
from authoring.errors import CalibrationError
from authoring.geometry.calibration import METHODS, CalibrationOptions
from authoring.geometry.files import read_matches, read_points
from authoring.geometry.priors import CalibrationPriors
from authoring.geometry.stereo_refine import calibrate_stereo
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.json_files import write_json

__all__ = ["add_prior_arguments", "priors_from_args", "register", "run"]

logger = logging.getLogger(__name__)

_DESCRIPTION = """\
Calibrate both cameras of a stereo pair in one joint fit: each camera's object clicks (as
`authoring calibrate`), plus optional stereo matches of other scene points whose 3D is unknown
(MATCHES.json, e.g. tracked features or clicked texture; a bundle adjustment estimates them with the
cameras), plus optional priors a lab can measure. Each camera is first calibrated alone (--method),
then both are refined together. Without matches or priors the result equals two `authoring calibrate`
runs.

POINTS.json:   {"image_size": [W, H], "points": [{"xyz": [x, y, z], "uv": [u, v]}, ...]}, one per camera
MATCHES.json:  {"matches": [{"left": [u, v], "right": [u, v]}, ...]} of points NOT on the object;
               assumed correct (same point in both views, static) and clicked with --click-noise-px.

Priors (each assumes something; give a sigma you believe):
  --principal-point-sigma PX   principal point within PX (1 sigma) of the image centre (lens without shift)
  --baseline-mm MM --baseline-sigma-mm MM
                               distance between the two optical centres measured with a ruler
  --equal-focal-sigma PX       same camera model, lens, zoom and focus: focal lengths equal within PX

Measured on the synthetic rigs of benchmarks/geometry.py (12-point object, 0.5 px clicks): 3D error
of held-out points vs the true cameras, 1.29x with separate calibrations, 1.08x with 100 matches and
the principal-point and baseline priors (docs/performance.md, Geometry).
"""


def add_prior_arguments(parser: argparse.ArgumentParser, *, pair: bool) -> None:
    parser.add_argument(
        "--principal-point-sigma",
        type=float,
        metavar="PX",
        help="prior: the principal point is within PX (1 sigma) of the image centre",
    )
    if pair:
        parser.add_argument(
            "--baseline-mm",
            type=float,
            metavar="MM",
            help="prior: the measured distance between the two cameras' optical centres",
        )
        parser.add_argument(
            "--baseline-sigma-mm",
            type=float,
            metavar="MM",
            help="the baseline measurement's standard deviation (needed with --baseline-mm)",
        )
        parser.add_argument(
            "--equal-focal-sigma",
            type=float,
            metavar="PX",
            help="prior: both cameras have the same focal length within PX (same model and lens)",
        )


def priors_from_args(args: argparse.Namespace) -> CalibrationPriors:
    baseline = getattr(args, "baseline_mm", None)
    sigma = getattr(args, "baseline_sigma_mm", None)
    return CalibrationPriors(
        click_noise_px=args.click_noise_px,
        principal_point_sigma_px=args.principal_point_sigma,
        baseline_m=None if baseline is None else baseline / 1000.0,
        baseline_sigma_m=None if sigma is None else sigma / 1000.0,
        equal_focal_sigma_px=getattr(args, "equal_focal_sigma", None),
    )


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "calibrate-stereo",
        help="calibrate both cameras jointly (object clicks, stereo matches, priors)",
        description=_DESCRIPTION,
        examples=[
            "authoring calibrate-stereo left.points.json right.points.json --out-left left.cam.json --out-right right.cam.json",
            "authoring calibrate-stereo left.points.json right.points.json --out-left left.cam.json --out-right right.cam.json \\",
            "    --matches matches.json --baseline-mm 120 --baseline-sigma-mm 1",
        ],
    )
    parser.add_argument("left_points", metavar="LEFT_POINTS.json", help="the left camera's 2D-3D matches")
    parser.add_argument("right_points", metavar="RIGHT_POINTS.json", help="the right camera's 2D-3D matches")
    parser.add_argument("--out-left", required=True, metavar="LEFT.json", help="where to write the left camera")
    parser.add_argument("--out-right", required=True, metavar="RIGHT.json", help="where to write the right camera")
    parser.add_argument("--matches", metavar="MATCHES.json", help="stereo matches of other scene points")
    parser.add_argument("--out-points", metavar="XYZ.json", help="write the matches' refined 3D points here")
    parser.add_argument("--method", choices=METHODS, default="fast", help="the separate calibrations' minimiser")
    parser.add_argument("--distortion", action="store_true", help="also estimate radial distortion k1, k2")
    add_pixel_aspect_arguments(parser)
    parser.add_argument(
        "--click-noise-px",
        type=float,
        default=0.5,
        metavar="PX",
        help="click noise (1 sigma) that weighs the priors against the clicks (default 0.5)",
    )
    add_prior_arguments(parser, pair=True)
    add_json_option(parser, "print one JSON object (both camera records and the refinement) instead of text")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    priors = priors_from_args(args)
    size_l, xyz_l, uv_l = read_points(args.left_points)
    size_r, xyz_r, uv_r = read_points(args.right_points)
    scene_l, scene_r = read_matches(args.matches) if args.matches else (None, None)
    options = CalibrationOptions(
        method=args.method,
        distortion=args.distortion,
        pixel_aspect=args.pixel_aspect,
        fit_pixel_aspect=args.fit_pixel_aspect,
    )
    result = calibrate_stereo(
        xyz_l,
        uv_l,
        size_l,
        xyz_r,
        uv_r,
        size_r,
        scene_uv_left=scene_l,
        scene_uv_right=scene_r,
        priors=priors,
        options=options,
    )
    block = result.report_json()
    lines = []
    for eye, cal, path in (("left", result.left, args.out_left), ("right", result.right, args.out_right)):
        write_json(
            path,
            {**cal.camera.to_json(), **cal.report_json(), "stereo_refinement": block},
            "camera file",
            error=CalibrationError,
        )
        lines.append(
            f"{eye}: rms {cal.rms_px:.3f} px over {len(cal.residuals_px)} object points; fov {cal.camera.fov_deg:.3f} "
            f"+- {cal.uncertainty['fov_deg']:.3f} deg; position {np.round(cal.camera.position, 4).tolist()} m"
        )
    lines.append(
        f"joint refinement with {block['n_matches']} matches (rms {block['match_rms_px']:.3f} px): baseline "
        f"{result.baseline_m * 1000:.2f} mm"
    )
    if args.out_points:
        points = [
            {"xyz": x.tolist(), "reprojection_px": [float(np.hypot(*r[:2])), float(np.hypot(*r[2:]))]}
            for x, r in zip(result.scene_xyz, result.scene_residuals_uv_px, strict=True)
        ]
        write_json(args.out_points, {"points": points}, "points file", error=CalibrationError)
    cameras = {"left": result.left, "right": result.right}
    summary = {
        **{eye: {**cal.camera.to_json(), **cal.report_json()} for eye, cal in cameras.items()},
        "stereo_refinement": block, "baseline_m": result.baseline_m,
    }  # fmt: skip
    print_result(args, summary, lines)
    return 0
