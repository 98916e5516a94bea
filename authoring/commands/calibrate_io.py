"""`authoring calibrate-import FILE --out CAMERA.json ...` and `authoring calibrate-export CAMERA.json ... --out FILE`:
OpenCV's and Anipose's calibration files in and out (`authoring.geometry.foreign_calibrations`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from authoring.errors import CalibrationError
from authoring.geometry.camera import Camera
from authoring.geometry.file_numbers import file_numbers_from_json, file_numbers_json
from authoring.geometry.files import camera_from_json
from authoring.geometry.foreign_calibrations import NamedCamera, format_of, read_foreign, write_foreign
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.json_files import read_json, write_json

__all__ = ["register", "run_export", "run_import"]

LENGTH_UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}

_FORMATS = """\
Formats, told by the extension:
  .yml .yaml .json  OpenCV FileStorage as cv2.FileStorage writes it: a stereo pair from
                    cv2.stereoCalibrate (K1, D1, K2, D2, R, T; the left camera is the world frame,
                    the right one X_right = R X_left + T), or one camera (camera_matrix,
                    distortion_coefficients, optional R (3x3 or Rodrigues) and T, world to camera).
                    Image size: image_width and image_height, or image_size [W, H], else --image-size.
  .toml             Anipose's calibration.toml: [cam_0], [cam_1], ... each with name, size [W, H],
                    matrix (3x3), distortions, rotation (Rodrigues, world to camera) and translation.

K may have fy != fx (the pixel aspect fy / fx: 1/2 for one field of a PAL frame) but no skew; the
distortion is OpenCV's vector of 4, 5 or 8 coefficients (k1 k2 p1 p2 [k3 [k4 k5 k6]]). Translations
are in --length-unit (default m; Anipose's are usually in mm, the unit its board was measured in).
"""

_IMPORT = f"""\
Read the cameras of an OpenCV or Anipose calibration file and write each as CAMERA.json (the file
`authoring calibrate` writes, read by triangulate, render, track and the workbench). One --out per
camera, in the file's order: left then right for an OpenCV pair, cam_0, cam_1, ... for Anipose.

{_FORMATS}
Example:
  authoring calibrate-import stereo.yml --out left.json right.json
  authoring calibrate-import calibration.toml --length-unit mm --out cam_a.json cam_b.json
"""

_EXPORT = f"""\
Write CAMERA.json cameras (one, or a left-right pair; any number for Anipose) as an OpenCV or Anipose
calibration file. A pair goes out as cv2.stereoCalibrate's K1, D1, K2, D2, R, T, with the left
camera's own pose kept in R_world_to_left and T_world_to_left where it is not the world frame; the
written numbers carry every digit, so `calibrate-import` of the file gives the same cameras back.
A camera that calibrate-import made, unchanged since, goes out with its file's own numbers, exactly
as they were, into a file of the same format and --length-unit (an OpenCV pair's R and T where both
cameras are the left and right of one stereo file); otherwise the numbers are computed from the
camera's parameters (equal to about 1e-12 relative).

{_FORMATS}
Example:
  authoring calibrate-export left.json right.json --out stereo.yml
  authoring calibrate-export left.json right.json --names left right --out calibration.toml
"""


def register(subparsers: Any) -> None:
    importer = add_command(
        subparsers,
        "calibrate-import",
        help="read an OpenCV or Anipose calibration into CAMERA.json files",
        description=_IMPORT,
        examples=[
            "authoring calibrate-import stereo.yml --out left.cam.json right.cam.json",
            "authoring calibrate-import calibration.toml --out left.cam.json right.cam.json --image-size 768 288 --length-unit mm",
        ],
    )
    importer.add_argument("file", metavar="FILE", help="OpenCV FileStorage (.yml/.yaml/.json) or Anipose (.toml)")
    importer.add_argument(
        "--out", nargs="+", required=True, metavar="CAMERA.json", help="one camera file per camera, in the file's order"
    )
    importer.add_argument(
        "--image-size", nargs=2, type=int, metavar=("W", "H"), help="the cameras' image size where the file has none"
    )
    _add_unit(importer)
    add_json_option(importer)
    importer.set_defaults(func=run_import)
    exporter = add_command(
        subparsers,
        "calibrate-export",
        help="write CAMERA.json files as an OpenCV or Anipose calibration",
        description=_EXPORT,
        examples=[
            "authoring calibrate-export left.cam.json right.cam.json --out stereo.yml",
            "authoring calibrate-export left.cam.json right.cam.json --out calibration.toml --length-unit mm",
        ],
    )
    exporter.add_argument("cameras", nargs="+", metavar="CAMERA.json", help="the cameras (a pair: left first)")
    exporter.add_argument("--out", required=True, metavar="FILE", help=".yml/.yaml/.json (OpenCV) or .toml (Anipose)")
    exporter.add_argument(
        "--names",
        nargs="+",
        metavar="NAME",
        help="the cameras' names in an Anipose file (default: left, right or the file stems)",
    )
    _add_unit(exporter)
    add_json_option(exporter)
    exporter.set_defaults(func=run_export)


def _add_unit(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--length-unit",
        choices=tuple(LENGTH_UNITS_M),
        default="m",
        help="the unit of the file's translations (default m)",
    )


def _summary(camera: Camera) -> str:
    w, h = camera.image_size
    fx, fy = camera.focal_xy_px
    dist = camera.to_opencv()["dist_coeffs"]
    shown = "none" if not camera.has_distortion else f"{len(dist)} coefficients"
    return (
        f"{w}x{h}, fx {fx:.3f} fy {fy:.3f} px (pixel aspect {camera.pixel_aspect:.4g}, shown at "
        f"{camera.display_aspect:.4g}:1), distortion {shown}, position {[round(p, 4) for p in camera.position]} m"
    )


def run_import(args: argparse.Namespace) -> int:
    size = None if args.image_size is None else (args.image_size[0], args.image_size[1])
    cameras = read_foreign(args.file, image_size=size, length_unit_m=LENGTH_UNITS_M[args.length_unit])
    if len(args.out) != len(cameras):
        names = ", ".join(c.name for c in cameras)
        raise CalibrationError(
            f"--out: {len(args.out)} file(s) for the {len(cameras)} camera(s) of {args.file!r} ({names}): "
            "expected one CAMERA.json per camera, in that order"
        )
    lines, written = [], []
    for named, out in zip(cameras, args.out, strict=True):
        record = named.camera.to_json()
        record["imported_from"] = {"file": Path(args.file).name, "camera": named.name, "length_unit": args.length_unit}
        if named.numbers is not None:  # the file's own numbers, which export gives back while the camera is unchanged
            record["imported_from"].update(file_numbers_json(named.numbers))
        write_json(out, record, "camera file", error=CalibrationError)
        lines.append(f"{named.name}: {_summary(named.camera)} -> {out}")
        written.append({"camera": named.name, "out": out})
    print_result(args, {"file": args.file, "cameras": written}, lines)
    return 0


def run_export(args: argparse.Namespace) -> int:
    kind = format_of(args.out, "--out")
    names = args.names
    if names is None:
        names = ["left", "right"] if len(args.cameras) == 2 else [Path(p).stem for p in args.cameras]
    if len(names) != len(args.cameras) or len(set(names)) != len(names):
        raise CalibrationError(
            f"--names {' '.join(names)}: expected {len(args.cameras)} different names, one per CAMERA.json"
        )
    cameras = []
    for name, path in zip(names, args.cameras, strict=True):
        obj = read_json(path, "camera file", error=CalibrationError)
        camera = camera_from_json(obj, f"camera file {str(path)!r}")
        cameras.append(NamedCamera(name=name, camera=camera, numbers=file_numbers_from_json(obj)))
    write_foreign(args.out, cameras, length_unit_m=LENGTH_UNITS_M[args.length_unit])
    form = "Anipose" if kind == "anipose" else "OpenCV FileStorage"
    result = {"out": args.out, "format": kind, "cameras": names}
    print_result(args, result, f"wrote {len(cameras)} camera(s) as {form} to {args.out}")
    return 0
