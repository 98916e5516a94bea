"""`authoring calibrate POINTS.json --out CAMERA.json`: calibrate one camera from a known object.

`authoring calibrate --project P.json --eye left` (no POINTS.json) calibrates from the matches the
project holds (clicked in the workbench, or added by `authoring project match`)."""

from __future__ import annotations

import argparse
import logging
from fractions import Fraction
from typing import Any

import numpy as np

from authoring import project as projects
from authoring.errors import CalibrationError, ProjectError
from authoring.geometry.calibration import METHODS, Calibration, CalibrationOptions, calibrate
from authoring.geometry.camera import MAX_PIXEL_ASPECT, MIN_PIXEL_ASPECT, Camera
from authoring.geometry.files import covariance_from_json, read_camera, read_points
from authoring.geometry.parameter_vector import ParameterCovariance
from authoring.geometry.priors import CalibrationPriors
from authoring.geometry.stereo_refine import refine_calibration
from authoring.tracking.marks import EYES, Eye
from authoring.workbench.actions import calibration_record, stereo_prediction
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.json_files import write_json

__all__ = ["add_pixel_aspect_arguments", "pixel_aspect_ratio", "register", "run"]

logger = logging.getLogger(__name__)

_DESCRIPTION = """\
Calibrate one camera from >= 7 clicked matches between known 3D points of a calibration object
(metres) and their pixels (image origin top-left, v down; (0, 0) = centre of the top-left pixel).

POINTS.json:  {"image_size": [W, H], "points": [{"xyz": [x, y, z], "uv": [u, v]}, ...]}
CAMERA.json:  K, R (world to camera), t, fov_deg (horizontal), principal_point, euler_deg, position,
              distortion, opencv {camera_matrix, dist_coeffs, rvec, tvec}, rms_px, residuals_px
              (per point), uncertainty (1 sigma per parameter), covariance, warnings.

Pixels: square (fy = fx) unless --pixel-aspect says fy / fx: 1/2 for one field of a PAL or NTSC
frame (a stereo multiplexer's eye, as `authoring demux` writes it: 768x288 of a 4:3 picture, pixels
twice as tall as wide). --fit-pixel-aspect estimates it from the clicks instead (starting from
--pixel-aspect); CAMERA.json then holds pixel_aspect and K's fy = fx * pixel_aspect.

Methods: fast (default; linear DLT start + Levenberg-Marquardt, a few ms) or paper (the paper's
conjugate gradient from starting points on a sphere around the object, keeping the best; seconds;
also warns when distinct camera poses fit almost equally well). Both are deterministic.

With --principal-point-sigma PX the fit adds a prior: the principal point lies within PX (1 sigma)
of the image centre (assumes a lens without shift; weighed against clicks of --click-noise-px). For
both cameras at once, with stereo matches and a measured baseline, see `authoring calibrate-stereo`.

With --stereo-with OTHER_CAMERA.json (or --project, once both eyes are calibrated) it also predicts
the 3D error of the stereo pair at the object's centre for clicks of --click-noise-px.

With --project and no POINTS.json the matches are the project's own for --eye (the workbench's
clicks, or `authoring project match`); --out is then optional (the camera goes into the project).
"""


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "calibrate",
        help="calibrate a camera from 2D-3D matches of a known object",
        description=_DESCRIPTION,
        examples=[
            "authoring calibrate left.points.json --out left.cam.json",
            "authoring calibrate right.points.json --out right.cam.json --stereo-with left.cam.json --method paper",
            "authoring calibrate --project grasp.project.json --eye left --pixel-aspect 1/2   # one field of a PAL frame",
        ],
    )
    parser.add_argument(
        "points",
        metavar="POINTS.json",
        nargs="?",
        help="the clicked 2D-3D matches (default with --project: the project's matches of --eye)",
    )
    parser.add_argument("--out", metavar="CAMERA.json", help="where to write the camera (required without --project)")
    parser.add_argument("--method", choices=METHODS, default="fast", help="minimiser (default: fast)")
    parser.add_argument(
        "--fix-principal-point",
        action="store_true",
        help="keep the principal point fixed (image centre unless --principal-point); needed for a planar object",
    )
    parser.add_argument(
        "--principal-point",
        nargs=2,
        type=float,
        metavar=("CX", "CY"),
        help="the fixed principal point in pixels (implies --fix-principal-point)",
    )
    parser.add_argument("--distortion", action="store_true", help="also estimate radial distortion k1, k2")
    add_pixel_aspect_arguments(parser)
    parser.add_argument(
        "--starts", type=int, default=24, metavar="N", help="starting points on the sphere (paper method; default 24)"
    )
    parser.add_argument(
        "--fov-guess-deg",
        type=float,
        default=50.0,
        metavar="DEG",
        help="starting horizontal field of view on the sphere (default 50)",
    )
    parser.add_argument(
        "--stereo-with",
        metavar="OTHER_CAMERA.json",
        help="the other eye's camera: predict the pair's 3D error at the object's centre",
    )
    parser.add_argument(
        "--click-noise-px",
        type=float,
        default=0.5,
        metavar="PX",
        help="click noise for the predicted 3D error (default 0.5)",
    )
    parser.add_argument(
        "--principal-point-sigma",
        type=float,
        metavar="PX",
        help="prior: the principal point is within PX (1 sigma) of the image centre",
    )
    parser.add_argument("--project", metavar="PROJECT.json", help="also store matches and camera in this project")
    parser.add_argument(
        "--eye", choices=EYES, help="which eye this camera is (needed with --project; with --stereo-with, default left)"
    )
    add_json_option(parser, "print one JSON object (the camera record, as --out writes it) instead of text")
    parser.set_defaults(func=run)


def pixel_aspect_ratio(text: str) -> float:
    """--pixel-aspect's value: fy / fx as a number or a fraction (0.5, 1/2), within the model's bounds."""
    try:
        value = float(Fraction(text.strip()))
    except (ValueError, ZeroDivisionError):
        value = float("nan")
    if not MIN_PIXEL_ASPECT <= value <= MAX_PIXEL_ASPECT:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected fy / fx as a number or fraction in [{MIN_PIXEL_ASPECT:g}, {MAX_PIXEL_ASPECT:g}] "
            "(1 = square pixels, 1/2 = one PAL field)"
        )
    return value


def add_pixel_aspect_arguments(parser: argparse.ArgumentParser) -> None:
    """--pixel-aspect and --fit-pixel-aspect, as `calibrate` and `calibrate-stereo` take them."""
    parser.add_argument(
        "--pixel-aspect",
        type=pixel_aspect_ratio,
        default=1.0,
        metavar="FY/FX",
        help="the pixel aspect fy / fx, e.g. 1/2 for one PAL field (default 1: square pixels)",
    )
    parser.add_argument(
        "--fit-pixel-aspect", action="store_true", help="estimate the pixel aspect (starting from --pixel-aspect)"
    )


def _aspect_text(aspect: float, sigma: float | None) -> str:
    if sigma is not None:
        return f"; pixel aspect {aspect:.5f} +- {sigma:.5f} (fitted)"
    return "" if aspect == 1.0 else f"; pixel aspect {aspect:g} (fixed)"


def _prediction(
    this: Calibration,
    other: Camera,
    other_cov: ParameterCovariance | None,
    eye: str,
    centre: np.ndarray,
    noise_px: float,
    lines: list[str],
) -> dict[str, Any]:
    pred = stereo_prediction(this, other, other_cov, "right" if eye == "right" else "left", centre, noise_px)
    lines.append(
        f"predicted 3D error at the object's centre {np.round(centre, 4).tolist()} m for {noise_px:g} px clicks: "
        f"rms {pred.rms_m * 1000:.2f} mm (depth {pred.depth_std_m * 1000:.2f} mm, lateral "
        f"{pred.lateral_std_m * 1000:.2f} mm; from clicks {pred.click_rms_m * 1000:.2f} mm, from calibration "
        f"{pred.calibration_rms_m * 1000:.2f} mm)"
    )
    return pred.to_json()


def run(args: argparse.Namespace) -> int:
    if args.project and not args.eye:
        raise ProjectError(f"--project {args.project}: needs --eye left or right (which camera this is)")
    if args.principal_point_sigma is not None and (args.fix_principal_point or args.principal_point):
        raise CalibrationError(
            f"--principal-point-sigma {args.principal_point_sigma:g} with a fixed principal point: choose one "
            "(a prior lets the principal point move within the sigma; fixing it does not)"
        )
    if args.points is None and not args.project:
        raise CalibrationError("expected POINTS.json, or --project P.json --eye EYE to use the project's matches")
    if args.out is None and not args.project:
        raise CalibrationError("expected --out CAMERA.json (where to write the camera)")
    if args.points is not None:
        size, xyz, uv = read_points(args.points)
    else:
        stored = projects.load(args.project).correspondences.get(args.eye)
        if stored is None or not len(stored.xyz):
            raise ProjectError(
                f"--project {args.project}: no {args.eye} matches to calibrate from "
                f"(add them: authoring project match {args.project} --eye {args.eye} ...)"
            )
        size, xyz, uv = stored.image_size, stored.xyz, stored.uv
    options = CalibrationOptions(
        method=args.method,
        fix_principal_point=bool(args.fix_principal_point or args.principal_point),
        principal_point=None if args.principal_point is None else tuple(args.principal_point),
        distortion=args.distortion,
        n_starts=args.starts,
        fov_guess_deg=args.fov_guess_deg,
        pixel_aspect=args.pixel_aspect,
        fit_pixel_aspect=args.fit_pixel_aspect,
    )
    result = calibrate(xyz, uv, size, options)
    if args.principal_point_sigma is not None:
        priors = CalibrationPriors(
            click_noise_px=args.click_noise_px, principal_point_sigma_px=args.principal_point_sigma
        )
        result = refine_calibration(result, xyz, uv, priors, options)
    out: dict[str, Any] = calibration_record(result)
    if args.principal_point_sigma is not None:
        out["priors"] = priors.to_json()
    cam, unc = result.camera, result.uncertainty
    lines: list[str] = []
    lines.append(
        f"calibrated ({result.method}) from {len(xyz)} points: rms {result.rms_px:.3f} px, max "
        f"{result.residuals_px.max():.3f} px; fov {cam.fov_deg:.3f} +- {unc['fov_deg']:.3f} deg; position "
        f"{np.round(cam.position, 4).tolist()} m +- {np.round([unc['x_m'], unc['y_m'], unc['z_m']], 4).tolist()}"
        + _aspect_text(cam.pixel_aspect, unc.get("pixel_aspect"))
    )
    centre = 0.5 * (xyz.min(axis=0) + xyz.max(axis=0))
    project = None
    if args.project:
        project, new = projects.load_or_new(args.project)
        if new:
            lines.append(f"created project {args.project}")
    other_eye: Eye = "left" if args.eye == "right" else "right"
    if args.stereo_with:
        other, other_cov = read_camera(args.stereo_with)
        out["stereo_prediction"] = _prediction(
            result, other, other_cov, args.eye or "left", centre, args.click_noise_px, lines
        )
    elif project is not None and other_eye in project.cameras:
        project_other = project.camera(other_eye)
        other_cov = covariance_from_json(project.cameras[other_eye], f"project camera {other_eye!r}")
        if project_other is not None:
            out["stereo_prediction"] = _prediction(
                result, project_other, other_cov, args.eye, centre, args.click_noise_px, lines
            )
    if args.out is not None:
        write_json(args.out, out, "camera file", error=CalibrationError)
    if project is not None:
        project = project.with_camera(args.eye, out).with_correspondences(
            args.eye, projects.Correspondences(image_size=size, xyz=xyz, uv=uv)
        )
        projects.save(project, args.project)
        lines.append(f"stored the {args.eye} camera and its matches in {args.project}")
    print_result(args, out, lines)
    return 0
