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

`--refit FRAME[:FRAME] ... --animation ANIM.json` re-fits those frames (inclusive spans) of an
earlier fit after the animator corrected the marks there: each span is fitted as a range is, from
ANIM.json's pose at its first frame, with the project's marks in it as anchors and no root keys
(the fit's old root there is what is being corrected); its keys replace ANIM.json's in the span
(keys outside it stay, and a track keeps its interpolation), and the result is written to --out
atomically, all spans or, where one fails, nothing.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from typing import Any

import numpy as np

from authoring import project as projects
from authoring.animation.io import load_animation, save_animation
from authoring.animation.tracks import Animation
from authoring.commands.model import MODEL_HELP
from authoring.errors import ModelError, ProjectError, TrackingError
from authoring.geometry.camera import Camera
from authoring.geometry.files import read_camera
from authoring.media import open_movie
from authoring.model.library import load_model
from authoring.model.model import Model, pose_from_json
from authoring.model.rotations import rigid_transform
from authoring.tracking.handfit import (
    FrameFit,
    HandSurface,
    RootPose,
    TakeViews,
    fits_to_animation,
    keyframes_from_marks,
    track_hand,
)
from authoring.tracking.marks import EYES
from authoring.workbench.fit_action import merge_keys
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
    "authoring track grasp.project.json --movie grasp-take --plate grasp-plate --catalog stimuli \\",
    "    --refit 12 40:44 --animation grasp.anim.json --out grasp.anim.json",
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


def _spans(texts: list[str], first: int, last: int) -> list[range]:
    """`FRAME` or `FIRST:LAST` (inclusive) each, within the take, in order and apart."""
    spans: list[range] = []
    for text in texts:
        parts = text.split(":")
        if not 1 <= len(parts) <= 2 or not all(p.strip().isdigit() for p in parts):
            raise ProjectError(f"--refit {text!r}: expected FRAME or FIRST:LAST (frames, inclusive)")
        a, b = int(parts[0]), int(parts[-1])
        if not first <= a <= b <= last:
            raise ProjectError(
                f"--refit {text!r}: expected frames {first} <= FIRST <= LAST <= {last} (the take's frames)"
            )
        spans.append(range(a, b + 1))
    spans.sort(key=lambda r: r.start)
    for before, after in itertools.pairwise(spans):
        if after.start < before.stop:
            raise ProjectError(f"--refit {before.start}:{before.stop - 1} and {after.start}:{after.stop - 1} overlap: "
                               "expected separate spans")  # fmt: skip
    return spans


def _start_from(args: argparse.Namespace, model: Model, fps: float, spans: list[range]) -> Animation:
    """--animation, checked: a fit of `model` at the take's rate, with keys over every span."""
    if args.animation is None:
        raise ProjectError("--refit: expected --animation ANIM.json, the fit to re-fit (an earlier --out)")
    for option in ("start_pose", "root_keys", "frame_range"):
        if getattr(args, option) is not None:
            flag = "--" + option.replace("_", "-")
            raise ProjectError(
                f"--refit: {flag} is not used (each span starts from --animation's pose at its first frame)"
            )
    old = load_animation(args.animation)
    where = f"--animation {str(args.animation)!r}"
    if old.root is None or not old.dofs:
        raise TrackingError(f"{where}: no fit to start from (no root or no DOF keys): fit the take first "
                            "(authoring track --start-pose)")  # fmt: skip
    if old.model != model.name:
        raise TrackingError(f"{where}: a fit of model {old.model!r}, not --model {model.name!r}")
    if abs(old.fps - fps) > 1e-6:
        raise TrackingError(f"{where}: {old.fps:g} fps, the take {fps:g}: expected the take's rate")
    outside = [s for s in spans if s.stop > old.frame_count]
    if outside:
        raise TrackingError(f"{where}: no fit to start from at frame {max(old.frame_count, outside[0].start)} "
                            f"(its frames are 0..{old.frame_count - 1})")  # fmt: skip
    return old


def _refit(args: argparse.Namespace, project: projects.Project, model: Model, cams: tuple[Camera, Camera]) -> int:
    probe = open_movie(args.movie, catalog=args.catalog)
    (first, last), fps = probe.frame_range, float(probe.info.fps)
    probe.close()
    spans = _spans(args.refit, first, last)
    animation = _start_from(args, model, fps, spans)
    surface, plate = HandSurface(model), _pairs(args, args.plate, None)
    fits: list[FrameFit] = []
    started = time.perf_counter()
    with Progress(sum(2 * len(s) - 1 for s in spans), label="refit", unit="fits") as bar:
        for span in spans:
            behind = plate if len(plate) == 1 else plate[span.start - first : span.stop - first]
            views = TakeViews(_pairs(args, args.movie, span), behind, first=span.start)
            start = animation.sample(model, [span.start / fps])
            root = RootPose.from_matrix(rigid_transform(start.positions_m[0], start.quaternions_wxyz[0]))
            keyframes = keyframes_from_marks(model, project.marks, {}, span)
            track = track_hand(surface, cams, views, span, start.dofs_rad[0], root, keyframes, tick=bar.update)
            if track.error is not None or len(track.fits) != len(span):
                raise TrackingError(f"--refit {span.start}:{span.stop - 1}: {track.error}: {args.out!r} not written")
            fitted = fits_to_animation(model, track.fits, fps=fps, tolerance_rad=math.radians(args.tolerance_deg),
                                       tolerance_m=args.tolerance_mm * 1e-3)  # fmt: skip
            animation = merge_keys(animation, fitted, span.start, span.stop - 1)
            fits.extend(track.fits)
    seconds = time.perf_counter() - started
    save_animation(animation, args.out)
    result: dict[str, Any] = {
        "out": str(args.out), "refitted": [[s.start, s.stop - 1] for s in spans],
        "residual_px": {str(f.frame): round(f.residual_px, 3) for f in fits},
        "unsure_frames": [f.frame for f in fits if f.unsure], "seconds_per_frame": round(seconds / len(fits), 3),
    }  # fmt: skip
    print_result(args, result, [
        f"re-fitted frames {', '.join(f'{s.start}..{s.stop - 1}' for s in spans)} in {seconds:.1f} s",
        f"silhouette residual: worst {max(f.residual_px for f in fits):.2f} px; unsure frames: "
        f"{', '.join(map(str, result['unsure_frames'])) or 'none'}",
        f"wrote {args.out}: the keys of those frames replaced, the others as in {args.animation}",
    ])  # fmt: skip
    return 0


def _run(args: argparse.Namespace) -> int:
    project = projects.load(args.project)
    model = load_model(args.model)
    cams = _cameras(args, project)
    if args.refit:
        return _refit(args, project, model, cams)
    if args.start_pose is None:
        raise ProjectError(
            "track: expected --start-pose POSE.json (or --refit FRAME[:FRAME] with --animation ANIM.json)"
        )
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
        "--start-pose", metavar="POSE.json", help="the hand's pose at the first frame (root and DOFs; not with --refit)"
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
    parser.add_argument("--refit", nargs="+", metavar="FRAME[:FRAME]",
                        help="re-fit these frames (inclusive spans) of --animation from the marks there")  # fmt: skip
    parser.add_argument("--animation", metavar="ANIM.json", help="with --refit: the fit to re-fit (an earlier --out)")
    add_json_option(parser)
    parser.set_defaults(func=_run)
