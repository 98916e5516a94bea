"""Benchmark: the whole authoring chain against ground truth (a "replica" of a known grasp).

The take is rendered, so every truth is known (`replica_take.py`): the default right hand closes on
the ball (`known_grasp`: joint and root tracks keyed at irregular times, not at the animator's
keyframes), seen through the render example's two cameras (768x288, 120 mm apart, principal points
off centre), 50 fps, drawn over a recorded movie (the render benchmark's test-pattern stimulus,
frame k behind frame k), with its plate (the same scene rendered without the hand); and a
calibration object of 10 small spheres at known points. Then the animator's work is simulated with
noise, the same for both methods:

1. calibrate each camera from clicks on the object: each sphere's centroid in the rendered image
   plus N(0, 0.5 px) per coordinate (`authoring.geometry.calibrate`, fast path, free principal point);
2. click the five fingertips (the model's tip sites, projected through the true cameras, plus
   N(0, 0.5 px)) in K evenly spaced keyframes per eye (clicks = 20 + 10 K);
3. propagate the marks between keyframes with Lucas-Kanade on the decoded take, forward from one
   and backward from the next, blended by nearness (forward-backward and epipolar checks);
4. pose the root at the keyframes as the paper's animator does with the 6-DOF device: the true root
   plus N(0, 1.5 mm) per axis and N(0, 1 deg) about each axis.

Method "splines": triangulate the marks, join each fingertip by its spline, interpolate the root
keys, solve IK at the keyframes and every 10th frame. Method "fit" (`replica_fit.py`): the whole
hand fitted to both eyes of every frame (`authoring.tracking.handfit`, the code `authoring track`
runs), reduced to keys. Then the replica is rendered over the same background and compared.

Per method and K: clicks, fingertip error of the replica against the truth (RMS and max over every
frame and tip, mm), joint-angle error (RMS over every DOF and frame, deg), root error (RMS, mm and
deg), the image difference between take and replica (mean absolute RGB difference, 0..255, the
share of pixels differing by more than 32, the worst frame), seconds per frame of fitting; for the
splines the share of frames LK tracked and the splines' own error. Seeded (`--seed`): the same
figures on every run.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from authoring.animation.ik_keyframes import solve_keys  # noqa: E402
from authoring.animation.tracks import Animation  # noqa: E402
from authoring.geometry import CalibrationOptions, calibrate  # noqa: E402
from authoring.geometry.camera import Camera  # noqa: E402
from authoring.media import open_movie  # noqa: E402
from authoring.model.library import load_model  # noqa: E402
from authoring.render.example import example_cameras  # noqa: E402
from authoring.render.job import RenderJob  # noqa: E402
from authoring.tracking import Mark, MarkSet, feature_points, sample_trajectory  # noqa: E402
from authoring.tracking.propagate import propagate_mark  # noqa: E402
from benchmarks.replica_fit import fit_replica  # noqa: E402
from benchmarks.replica_take import (  # noqa: E402
    FPS,
    OBJECT_M,
    animator_root,
    calibration_clicks,
    known_grasp,
    poses,
    render_take,
    rendered_pairs,
    tip_clicks,
)
from protocol.util.atomic_files import write_atomic  # noqa: E402
from protocol.util.command_line import add_json_option, non_negative_int, positive_int, script_parser  # noqa: E402

KEY_EVERY = 10
TARGET_CLICKS, TARGET_TIP_MM, TARGET_JOINT_DEG = 40, 2.0, 2.5
KEYFRAMES = (2, 3, 4, 10)  # 40, 50, 60 and 120 clicks
METHODS = ("splines", "fit")


def _propagated(name: str, start: int, uv: dict[str, tuple[float, float]], stop: int, movie: Any,
                cams: tuple[Camera, Camera]) -> dict[tuple[int, str], np.ndarray]:  # fmt: skip
    """Trusted LK marks from `start` towards `stop` (either direction): (frame, eye) -> uv."""
    marks = propagate_mark(name, start, uv, stop, movie, cameras=cams)  # type: ignore[arg-type]
    return {(m.frame, m.eye): np.array(m.uv) for m in marks if m.trusted}


def track_tips(movie: Any, tips_true: np.ndarray, cams: tuple[Camera, Camera], clicks: dict[int, list[Any]]
               ) -> tuple[dict[str, np.ndarray], float, float, MarkSet]:  # fmt: skip
    """Marks at the keyframes, LK between them, triangulated and splined: (F, 3) per tip, share tracked,
    spline error RMS (mm), and the marks (clicked and propagated; feature tip<t> is the model's tip t).

    Between two keyframes each mark is propagated forward from the first and backward from the
    second, and where both are trusted they are blended, each weighted by its nearness to its own
    keyframe (the usual rotoscoping practice: drift grows with the distance from the click).
    """
    frames = tips_true.shape[0]
    keyframes = sorted(clicks)
    names = [f"tip{t}" for t in range(tips_true.shape[1])]
    marks: list[Mark] = []
    tracked = 0
    for t, name in enumerate(names):
        clicked = {
            key: dict(zip(("left", "right"), (tuple(uv) for uv in clicks[key][t]), strict=True)) for key in keyframes
        }
        for key in keyframes:
            marks += [Mark(feature=name, frame=key, eye=eye, uv=clicked[key][eye]) for eye in ("left", "right")]  # type: ignore[arg-type]
        for a, b in itertools.pairwise(keyframes):
            if b - a < 2:
                continue
            forward = _propagated(name, a, clicked[a], b - 1, movie, cams)
            backward = _propagated(name, b, clicked[b], a + 1, movie, cams)
            for frame in range(a + 1, b):
                both = {}
                for eye in ("left", "right"):
                    f, g = forward.get((frame, eye)), backward.get((frame, eye))
                    w = (b - frame) / (b - a)
                    both[eye] = f if g is None else g if f is None else w * f + (1 - w) * g
                if both["left"] is not None and both["right"] is not None:
                    marks += [Mark(feature=name, frame=frame, eye=eye, uv=tuple(both[eye]), source="lk")  # type: ignore[arg-type]
                              for eye in ("left", "right")]  # fmt: skip
                    tracked += 1
    mark_set = MarkSet(marks=tuple(marks))
    trajectories, errors = {}, []
    for t, name in enumerate(names):
        traj = sample_trajectory(feature_points(mark_set, name, *cams), np.arange(frames), *cams)
        trajectories[name] = traj.xyz
        errors.append(np.linalg.norm(traj.xyz - tips_true[:, t], axis=1))
    untracked = len(names) * (frames - len(keyframes))
    return trajectories, tracked / max(untracked, 1), float(np.sqrt(np.mean(np.square(errors)))) * 1e3, mark_set


def _image_difference(folder: Path, job: RenderJob, replica: Animation) -> tuple[float, float, int]:
    """Mean absolute RGB difference of replica and take (0..255), share of pixels over 32, worst frame."""
    recorded = open_movie("recording", catalog=folder / "stimuli").pairs()
    total, over, count, worst = 0.0, 0, 0, (-1.0, 0)
    try:
        for frame, ((rec_l, rec_r), (rep_l, rep_r)) in enumerate(
            zip(recorded, rendered_pairs(job, replica), strict=True)
        ):
            frame_diff = 0.0
            for a, b in ((rec_l, rep_l), (rec_r, rep_r)):
                diff = np.abs(a.astype(np.int16) - b.astype(np.int16))
                frame_diff += float(diff.mean())
                over += int(np.count_nonzero(diff.max(axis=2) > 32))
                count += 1
            total += frame_diff
            worst = max(worst, (frame_diff, frame))
    finally:
        recorded.close()
    return total / count, over / (count * job.eye_size[0] * job.eye_size[1]), worst[1]


def _errors(replica: Animation, model: Any, truth: tuple[np.ndarray, np.ndarray, np.ndarray]) -> dict[str, float]:
    dofs_true, roots_true, tips_true = truth
    dofs, roots, tips = poses(replica, model)
    tip_err = np.linalg.norm(tips - tips_true, axis=2) * 1e3
    relative = np.einsum("fji,fjk->fik", roots[:, :3, :3], roots_true[:, :3, :3])  # replica^T truth
    angle = np.degrees(np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)))
    return {
        "fingertip_rms_mm": round(float(np.sqrt(np.mean(tip_err**2))), 3), "fingertip_max_mm": round(float(tip_err.max()), 3),
        "root_rms_mm": round(float(np.sqrt(np.mean(np.sum((roots[:, :3, 3] - roots_true[:, :3, 3]) ** 2, axis=1)))) * 1e3, 3),
        "root_rms_deg": round(float(np.sqrt(np.mean(angle**2))), 3),
        "joint_rms_deg": round(math.degrees(float(np.sqrt(np.mean((dofs - dofs_true) ** 2)))), 3),
    }  # fmt: skip


def run(
    frames: int, ks: list[int], seed: int, methods: tuple[str, ...] = METHODS, picture: Path | None = None
) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    model = load_model("hand-right")
    truth = known_grasp(frames)
    dofs_true, roots_true, tips_true = poses(truth, model)
    with tempfile.TemporaryDirectory(prefix="replica-") as tmp:
        folder = Path(tmp)
        started = time.perf_counter()
        job = render_take(folder, truth, frames)
        render_s = time.perf_counter() - started
        cams_true = example_cameras()
        clicks = calibration_clicks(folder, cams_true, rng)
        cams = tuple(calibrate(OBJECT_M, uv, cam.image_size, CalibrationOptions()).camera
                     for uv, cam in zip(clicks, cams_true, strict=True))  # fmt: skip
        rows = []
        for k in ks:
            keyframes = sorted({int(round(x)) for x in np.linspace(0, frames - 1, k)})
            marks = tip_clicks(tips_true, cams_true, keyframes, rng)
            root = animator_root(truth, keyframes, rng)
            base = {"keyframes": k, "clicks": 2 * len(OBJECT_M) + 2 * 5 * len(keyframes)}
            movie = open_movie("recording", catalog=folder / "stimuli")
            try:
                trajectories, share, spline_mm, mark_set = track_tips(movie, tips_true, cams, marks)  # type: ignore[arg-type]
            finally:
                movie.close()
            if "splines" in methods:
                features = dict(zip(trajectories, model.tips, strict=True))
                chosen = sorted(set(keyframes) | set(range(0, frames, KEY_EVERY)))
                started = time.perf_counter()
                replica, _ = solve_keys(model, trajectories, features, fps=FPS, frames=chosen, root=root)
                extra = {"lk_tracked": round(share, 3), "spline_rms_mm": round(spline_mm, 3),
                         "fit_s_per_frame": round((time.perf_counter() - started) / frames, 3)}  # fmt: skip
                rows.append(
                    _row("splines", base, extra, replica, model, (dofs_true, roots_true, tips_true), folder, job)
                )
            if "fit" in methods:
                replica, extra = fit_replica(folder, model, cams, mark_set, root, FPS)  # type: ignore[arg-type]
                rows.append(_row("fit", base, extra, replica, model, (dofs_true, roots_true, tips_true), folder, job,
                                 picture if k == ks[-1] else None))  # fmt: skip
    calib_rms = [
        float(np.sqrt(np.mean(np.sum((c.project(OBJECT_M) - uv) ** 2, axis=1))))
        for c, uv in zip(cams, clicks, strict=True)
    ]
    return {
        "frames": frames, "fps": FPS, "duration_s": (frames - 1) / FPS, "eye_size": list(cams_true[0].image_size),
        "seed": seed, "recording_render_s": round(render_s, 2), "calibration_rms_px": [round(r, 3) for r in calib_rms],
        "background": "recorded movie (test pattern), plate available", "rows": rows,
    }  # fmt: skip


def side_by_side(folder: Path, job: RenderJob, replica: Animation, frame: int, path: Path) -> None:
    """A PNG of the take (top) and the replica (bottom) at `frame`, left and right eyes side by side."""
    recorded = open_movie("recording", catalog=folder / "stimuli")
    try:
        take = next(recorded.pairs(frame, frame + 1))
    finally:
        recorded.close()
    drawn = next(itertools.islice(rendered_pairs(job, replica), frame, None))
    rows = [np.hstack([np.asarray(a), np.asarray(b)]) for a, b in (take, drawn)]
    picture = np.vstack(rows)
    for k, label in enumerate((f"take, frame {frame} (left | right)", "replica (the fit)")):
        cv2.putText(picture, label, (8, 20 + k * rows[0].shape[0]), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2)
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))
    if ok:
        write_atomic(path, encoded.tobytes())


def _row(method: str, base: dict[str, Any], extra: dict[str, Any], replica: Animation, model: Any,
         truth: tuple[np.ndarray, np.ndarray, np.ndarray], folder: Path, job: RenderJob,
         picture: Path | None = None) -> dict[str, Any]:  # fmt: skip
    mean_diff, share_over, worst = _image_difference(folder, job, replica)
    if picture is not None:
        side_by_side(folder, job, replica, worst, picture)
    return {"method": method, **base, **_errors(replica, model, truth), "image_mean_abs_diff": round(mean_diff, 3),
            "image_pixels_over_32": round(share_over, 4), "worst_image_frame": worst, **extra}  # fmt: skip


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/replica.py                      # a 4 s grasp (201 frames), K = 2 3 4 10",
            ".venv/bin/python benchmarks/replica.py --quick              # a 2 s grasp",
            ".venv/bin/python benchmarks/replica.py --frames 26 --keyframes 2 4 --seed 8 --json",
            ".venv/bin/python benchmarks/replica.py --method fit --keyframes 4 --picture worst.png",
        ],
    )
    parser.add_argument("--quick", action="store_true", help="a 2 s grasp instead of 4 s")
    parser.add_argument("--frames", type=positive_int, help="frames of the grasp (default 201, --quick 101)")
    add_json_option(parser, "print one JSON object")
    parser.add_argument(
        "--seed", type=non_negative_int, default=7, help="picks the clicks' and root keys' noise (default 7)"
    )
    parser.add_argument("--keyframes", type=positive_int, nargs="+", default=list(KEYFRAMES), metavar="K",
                        help="keyframes per run (clicks = 20 + 10 K; default 2 3 4 10)")  # fmt: skip
    parser.add_argument("--method", choices=METHODS, action="append", help="only this method (repeatable)")
    parser.add_argument("--picture", type=Path, metavar="PNG",
                        help="write the take and the fit's replica side by side at its worst frame (last K)")  # fmt: skip
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    result = run(
        args.frames or (101 if args.quick else 201),
        args.keyframes,
        args.seed,
        tuple(args.method or METHODS),
        args.picture,
    )
    result["load_average"] = (
        f"1 min load {load_before:.2f} before, {os.getloadavg()[0]:.2f} after ({os.cpu_count()} CPUs)"
    )
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"replica of a {result['duration_s']:g} s grasp, {result['frames']} frames at {FPS:g} fps, "
          f"{result['eye_size'][0]}x{result['eye_size'][1]} per eye, over a recorded movie with its plate; calibration rms "
          f"{result['calibration_rms_px'][0]:.3f} / {result['calibration_rms_px'][1]:.3f} px; seed {result['seed']}; {result['load_average']}")  # fmt: skip
    print(
        "| method | K | clicks | fingertip RMS / max mm | joint RMS deg | root RMS mm / deg | image mean abs diff | pixels > 32 | s per frame |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in result["rows"]:
        print(f"| {r['method']} | {r['keyframes']} | {r['clicks']} | {r['fingertip_rms_mm']:.2f} / {r['fingertip_max_mm']:.2f} | "
              f"{r['joint_rms_deg']:.2f} | {r['root_rms_mm']:.2f} / {r['root_rms_deg']:.2f} | {r['image_mean_abs_diff']:.2f} | "
              f"{100 * r['image_pixels_over_32']:.2f}% | {r['fit_s_per_frame']:.3f} |")  # fmt: skip
    met = [r for r in result["rows"] if r["clicks"] <= TARGET_CLICKS and r["fingertip_rms_mm"] <= TARGET_TIP_MM
           and r["joint_rms_deg"] <= TARGET_JOINT_DEG]  # fmt: skip
    print(f"target (<= {TARGET_CLICKS} clicks, fingertip RMS <= {TARGET_TIP_MM:g} mm, joint RMS <= {TARGET_JOINT_DEG:g} deg): "
          + (("met by " + ", ".join(f"{r['method']} K = {r['keyframes']}" for r in met)) if met else "NOT met"))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
