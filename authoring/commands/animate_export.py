"""`authoring animate export`: a glTF animation of the model, baked per frame, with the calibrated cameras.

The sub-action of `authoring animate` (`authoring.commands.animate`) that writes glTF: its help text
says what goes into the file and how the calibrated pinholes map onto glTF's cameras.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from authoring.animation.gltf_anim import export_gltf_animation
from authoring.animation.gltf_cameras import DEFAULT_ZFAR_M, DEFAULT_ZNEAR_M, CameraExport, camera_node_name
from authoring.animation.io import load_animation
from authoring.errors import AnimationError
from authoring.geometry.files import read_camera
from authoring.model.library import load_model
from protocol.util.command_line import add_command, add_json_option, print_result

__all__ = ["add_export"]


def _cameras(args: argparse.Namespace) -> CameraExport | None:
    """The calibrated cameras of --left / --right (both or neither), read before anything is written."""
    given = {eye: path for eye, path in (("left", args.left), ("right", args.right)) if path is not None}
    if not given:
        if args.znear_m is not None or args.zfar_m is not None:
            raise AnimationError("animate export --znear-m / --zfar-m: only with cameras (--left and --right)")
        return None
    if len(given) == 1:
        (eye,) = given
        other = "right" if eye == "left" else "left"
        raise AnimationError(
            f"animate export --{eye} {given[eye]!r} without --{other}: give both calibrated cameras or neither"
        )
    return CameraExport(
        cameras={eye: read_camera(path)[0] for eye, path in given.items()},
        znear_m=DEFAULT_ZNEAR_M if args.znear_m is None else args.znear_m,
        zfar_m=DEFAULT_ZFAR_M if args.zfar_m is None else args.zfar_m,
        sources={eye: Path(path).name for eye, path in given.items()},
    )


def _export(args: argparse.Namespace) -> int:
    anim = load_animation(args.animation)
    model = load_model(args.model or anim.model)
    cameras = _cameras(args)
    frames = export_gltf_animation(
        model, anim, args.out, fps=args.fps, interpolation="STEP" if args.step else "LINEAR", cameras=cameras
    )
    summary: dict[str, Any] = {"out": args.out, "frames": frames, "fps": args.fps or anim.fps}
    if cameras is not None:
        summary["cameras"] = [camera_node_name(eye) for eye in cameras.cameras]
    print_result(args, summary)
    return 0


EXPORT_HELP = f"""Write a glTF animation of the model, baked per frame (one key per frame).

With --left and --right (both or neither) the two calibrated cameras (CAMERA.json as `authoring
calibrate` writes it) go into the file too, as glTF perspective cameras on nodes camera_left and
camera_right, posed in the calibration's world (the frame of the animation's root pose; a glTF
camera looks down its -Z with +Y up, the calibration's camera frame is x right, y down, z forward):
yfov = 2 atan(H / 2 fy) from the vertical focal length fy and image height H in pixels,
aspectRatio = W * pixel_aspect / H, the shape the image is shown at (pixel_aspect = fy / fx: 4/3 for a
768x288 PAL field),
znear / zfar = --znear-m / --zfar-m (default {DEFAULT_ZNEAR_M:g} m and {DEFAULT_ZFAR_M:g} m).

glTF cameras are centred, undistorted pinholes: they cannot hold an off-centre principal point or
lens distortion. Each camera's `extras` therefore keep image_size, K, principal_point, fov_deg,
pixel_aspect, distortion {{k1, k2}} (all of OpenCV's eight where more are set) and ndc_offset [sx, sy]: the calibrated pinhole is the glTF projection with
x_ndc += sx, y_ndc += sy after the perspective divide (a lens shift), and distortion acts on the
normalised coordinates (x / z, y / z in the calibration's camera frame) before K. A renderer that
ignores the extras renders a centred, undistorted camera of the same pose and field of view.
"""


def add_export(sub: Any) -> None:
    """The `export` sub-action's parser, among `authoring animate`'s (`sub`)."""
    p = add_command(
        sub,
        "export",
        help="a glTF animation of the model (and the calibrated cameras)",
        description=EXPORT_HELP,
        examples=[
            "authoring animate export grasp.anim.json --out grasp.glb",
            "authoring animate export grasp.anim.json --left left.cam.json --right right.cam.json --out grasp.glb",
        ],
    )
    p.add_argument("animation", metavar="ANIM.json")
    p.add_argument("--model", metavar="MODEL", help="default: the animation's model")
    p.add_argument("--out", required=True, metavar="OUT.glb", help=".glb or .gltf")
    p.add_argument("--fps", type=float, help="bake rate (default: the animation's)")
    p.add_argument("--step", action="store_true", help="STEP samplers instead of LINEAR")
    p.add_argument("--left", metavar="CAMERA.json", help="left calibrated camera, written as node camera_left")
    p.add_argument("--right", metavar="CAMERA.json", help="right calibrated camera, written as node camera_right")
    p.add_argument("--znear-m", type=float, help=f"cameras' near clip in metres (default {DEFAULT_ZNEAR_M:g})")
    p.add_argument("--zfar-m", type=float, help=f"cameras' far clip in metres (default {DEFAULT_ZFAR_M:g})")
    add_json_option(p)
    p.set_defaults(action=_export)
