"""`authoring track PROJECT.json`: fit the whole hand to both eyes of a take, frame by frame, into keys.

Per frame the root and every DOF of the model are fitted (scipy's least_squares) to the hand's
silhouettes against a background plate in both eyes, image features tracked on the whole hand, the
project's marks of the model's tips as anchors (clicked marks strongly, trusted Lucas-Kanade ones
less), the joint limits, and the fit of the frame before; forward and backward between the marked
frames, blended (docs/animator.md, "Tracking the whole hand"). The fit is reduced to a few keys per
track, every frame within --tolerance-deg / --tolerance-mm of it, and written as ANIM.json.

A mark names its tip by the feature's name: the model's tip node (r_index_distal_tip) or the digit
with `_tip` (index_tip). Bad input stops with one line naming the frame: a plate of another size or
exposure, a camera that does not see the hand, a fit that diverges; the keys of the frames fitted
before it are written all the same.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

from authoring import project as projects
from authoring.animation.io import load_animation, save_animation
from authoring.commands.model import MODEL_HELP
from authoring.errors import ModelError, ProjectError, TrackingError
from authoring.geometry.camera import Camera
from authoring.geometry.files import read_camera
from authoring.media import open_movie
from authoring.model.library import load_model
from authoring.model.model import pose_from_json
from authoring.model.rotations import rigid_transform
from authoring.tracking.handfit import (
    HandSurface,
    RootPose,
    TakeViews,
    fits_to_animation,
    keyframes_from_marks,
    track_hand,
)
from authoring.tracking.marks import EYES
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.json_files import read_json
from protocol.util.progress import Progress

__all__ = ["register"]

EXAMPLES = (
    "authoring track grasp.project.json --movie grasp-take --plate grasp-plate --catalog stimuli \\",
    "    --start-pose first.pose.json --out grasp.anim.json",
    "authoring track grasp.project.json --movie grasp-take --plate grasp-plate --catalog stimuli \\",
    "    --start-pose first.pose.json --root-keys wrist.anim.json --frame-range 0:120 --tolerance-deg 1 \\",
    "    --out grasp.anim.json --json",
)


def _cameras(args: argparse.Namespace, project: projects.Project) -> tuple[Camera, Camera]:
    out = []
    for eye in EYES:
        path = getattr(args, eye)
        cam = read_camera(path)[0] if path else project.camera(eye)
        if cam is None:
            raise ProjectError(
                f"track: no {eye} camera: calibrate it into {args.project!r} or pass --{eye} CAMERA.json"
            )
        out.append(cam)
    return out[0], out[1]


def _range(spec: str | None, first: int, last: int) -> range:
    if spec is None:
        return range(first, last + 1)
    parts = spec.split(":")
    if (
        len(parts) != 2
        or not all(p.strip().isdigit() for p in parts)
        or not first <= int(parts[0]) < int(parts[1]) <= last
    ):
        raise ProjectError(
            f"--frame-range {spec!r}: expected START:STOP with {first} <= START < STOP <= {last} (the take's frames)"
        )
    return range(int(parts[0]), int(parts[1]) + 1)


def _pairs(args: argparse.Namespace, name: str, frames: range | None) -> list[tuple[np.ndarray, np.ndarray]]:
    movie = open_movie(name, catalog=args.catalog)
    try:
        start, stop = (0, None) if frames is None else (frames.start, frames.stop)
        return [(np.asarray(a), np.asarray(b)) for a, b in movie.pairs(start, stop)]
    finally:
        movie.close()


def _run(args: argparse.Namespace) -> int:
    project = projects.load(args.project)
    model = load_model(args.model)
    cams = _cameras(args, project)
    pose = pose_from_json(
        model, read_json(args.start_pose, "pose file", error=ModelError), what=f"pose {args.start_pose!r}"
    )
    probe = open_movie(args.movie, catalog=args.catalog)
    first, last = probe.frame_range
    probe.close()
    frames = _range(args.frame_range, first, last)
    take = _pairs(args, args.movie, frames)
    plate = _pairs(args, args.plate, None)
    plate = plate if len(plate) == 1 else plate[frames.start - first : frames.stop - first]
    roots: dict[int, RootPose] = {}
    if args.root_keys:
        keyed = load_animation(args.root_keys)
        if keyed.root is not None:
            for t, p, q in zip(keyed.root.times_s, keyed.root.positions_m, keyed.root.quaternions_wxyz, strict=True):
                roots[round(t * keyed.fps)] = RootPose.from_matrix(rigid_transform(p, q))
    roots.setdefault(frames.start, RootPose.from_matrix(pose.world_from_model()))
    keyframes = keyframes_from_marks(model, project.marks, roots, frames)
    started = time.perf_counter()
    with Progress(2 * len(frames) - 1, label="track", unit="fits") as bar:
        track = track_hand(HandSurface(model), cams, TakeViews(take, plate, first=frames.start), frames, pose.dofs_rad,
                           roots[frames.start], keyframes, tick=bar.update)  # fmt: skip
    seconds = time.perf_counter() - started
    if not track.fits:
        raise TrackingError(track.error or "track: no frame was fitted")
    animation = fits_to_animation(model, track.fits, fps=float(probe.info.fps), tolerance_rad=math.radians(args.tolerance_deg),
                                  tolerance_m=args.tolerance_mm * 1e-3)  # fmt: skip
    save_animation(animation, args.out)
    if track.error is not None:
        raise TrackingError(
            f"{track.error} (the keys of frames {track.fits[0].frame}..{track.fits[-1].frame} are in {args.out!r})"
        )
    keys = [len(t.times_s) for t in animation.dofs.values()]
    result: dict[str, Any] = {
        "out": str(args.out), "frames": [frames.start, frames.stop - 1], "keyframes": [k.frame for k in keyframes if k.root is not None],
        "marked_frames": len(keyframes), "unsure_frames": [f.frame for f in track.fits if f.unsure],
        "residual_px": [round(f.residual_px, 3) for f in track.fits], "dof_keys": int(sum(keys)),
        "root_keys": 0 if animation.root is None else len(animation.root.times_s), "seconds_per_frame": round(seconds / len(frames), 3),
    }  # fmt: skip
    worst = max(track.fits, key=lambda f: f.residual_px)
    print_result(args, result, [
        f"fitted frames {frames.start}..{frames.stop - 1} ({len(keyframes)} marked) in {seconds:.1f} s ({result['seconds_per_frame']:.2f} s per frame)",
        f"silhouette residual: median {np.median(result['residual_px']):.2f} px, worst {worst.residual_px:.2f} px at frame {worst.frame}",
        f"unsure frames: {', '.join(map(str, result['unsure_frames'])) or 'none'}",
        f"wrote {args.out}: {result['dof_keys']} DOF keys over {len(keys)} tracks, {result['root_keys']} root keys",
    ])  # fmt: skip
    return 0


def register(subparsers: Any) -> None:
    parser = add_command(subparsers, "track", help="fit the whole hand to both eyes of a take, into keys",
                         description=__doc__, examples=EXAMPLES)  # fmt: skip
    parser.add_argument("project", metavar="PROJECT.json", help="the project: cameras and marks")
    parser.add_argument(
        "--movie",
        required=True,
        metavar="STIMULUS",
        help="the take: a catalog id (with --catalog), a manifest or a movie",
    )
    parser.add_argument(
        "--plate",
        required=True,
        metavar="STIMULUS",
        help="the same view without the hand: a still or a take as long as --movie",
    )
    parser.add_argument("--catalog", metavar="DIR", help="--movie and --plate are ids in this catalog")
    parser.add_argument(
        "--start-pose", required=True, metavar="POSE.json", help="the hand's pose at the first frame (root and DOFs)"
    )
    parser.add_argument("--root-keys", metavar="ANIM.json", help="the animator's root keys: anchors at their frames")
    parser.add_argument("--model", default="hand-right", metavar="MODEL", help=MODEL_HELP + " (default hand-right)")
    parser.add_argument("--frame-range", metavar="START:STOP", help="frames to fit, inclusive (default: the take's)")
    parser.add_argument(
        "--tolerance-deg",
        type=float,
        default=0.5,
        help="keys: every DOF and the root's rotation within this of the fit (default 0.5)",
    )
    parser.add_argument(
        "--tolerance-mm", type=float, default=0.5, help="keys: the root's position within this of the fit (default 0.5)"
    )
    parser.add_argument("--left", metavar="L.json", help="left camera (default: the project's)")
    parser.add_argument("--right", metavar="R.json", help="right camera (default: the project's)")
    parser.add_argument("--out", required=True, metavar="ANIM.json", help="the keys (authoring.animation's format)")
    add_json_option(parser)
    parser.set_defaults(func=_run)
