"""`authoring triangulate --left L.json --right R.json MATCHES.json`: 3D points from matched pixels."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from authoring.errors import CalibrationError
from authoring.geometry.files import read_camera, read_matches
from authoring.geometry.triangulation import triangulate
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.json_files import write_json

__all__ = ["register", "run"]

_DESCRIPTION = """\
Triangulate matched pixels of a calibrated stereo pair into 3D points (metres, the calibration
object's frame), with the paper's iteratively re-weighted linear method refined by minimising the
reprojection error in both views.

MATCHES.json:  {"matches": [{"left": [u, v], "right": [u, v]}, ...]}
output:        {"points": [{"xyz": [x, y, z], "reprojection_px": [el, er]}, ...]}
(to --out, or to standard output). Pixels: image origin top-left, v down.
"""


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "triangulate",
        help="3D points from matched pixels of a calibrated stereo pair",
        description=_DESCRIPTION,
        examples=[
            "authoring triangulate tip.matches.json --left left.cam.json --right right.cam.json --out tip.xyz.json",
            "authoring triangulate tip.matches.json --left left.cam.json --right right.cam.json --method linear --json",
        ],
    )
    parser.add_argument("matches", metavar="MATCHES.json", help="matched pixels, left and right")
    parser.add_argument("--left", required=True, metavar="L.json", help="the left camera (CAMERA.json)")
    parser.add_argument("--right", required=True, metavar="R.json", help="the right camera (CAMERA.json)")
    parser.add_argument("--out", metavar="XYZ.json", help="where to write the points (default: standard output)")
    parser.add_argument(
        "--method",
        choices=("iterative", "linear"),
        default="iterative",
        help="linear solver: iterative (the paper's, re-weighted; default) or linear",
    )
    parser.add_argument("--no-refine", action="store_true", help="skip the nonlinear reprojection refinement")
    add_json_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    left, _ = read_camera(args.left)
    right, _ = read_camera(args.right)
    uv_left, uv_right = read_matches(args.matches)
    result = triangulate(left, right, uv_left, uv_right, method=args.method, refine=not args.no_refine)
    points = []
    for xyz, err, front in zip(result.xyz, result.reprojection_px, result.in_front, strict=True):
        finite = bool(front and np.all(np.isfinite(xyz)))
        entry: dict[str, Any] = {
            "xyz": xyz.tolist() if finite else None,
            "reprojection_px": err.tolist() if finite else None,
        }
        if not finite:
            entry["warning"] = "behind a camera or at infinity: check the match"
        points.append(entry)
    out = {"points": points}
    if args.out:
        write_json(args.out, out, "points file", error=CalibrationError)
    else:
        print_result(args, out)
    return 0
