"""Benchmark: the whole authoring chain against ground truth (a "replica" of a known grasp).

The "recording" is rendered, so every truth is known: the default right hand closes on the ball
(`known_grasp`: joint and root tracks keyed at irregular times, not at the animator's keyframes),
seen through the render example's two cameras (768x288, 120 mm apart, principal points off
centre), 50 fps; and a calibration object of 10 small spheres at known points. Then the animator's
work is simulated with noise:

1. calibrate each camera from clicks on the object: each sphere's centroid in the rendered image
   plus N(0, 0.5 px) per coordinate (`authoring.geometry.calibrate`, fast path, free principal point);
2. mark the five fingertips (the model's tip sites, projected through the true cameras, plus
   N(0, 0.5 px)) in K evenly spaced keyframes per eye;
3. propagate the marks between keyframes with Lucas-Kanade on the decoded recording, forward from
   one and backward from the next, blended by nearness (forward-backward and epipolar checks:
   untrusted frames are left out);
4. triangulate with the calibrated cameras and join each fingertip by its spline;
5. pose the root at the keyframes as the paper's animator does with the 6-DOF device: the true root
   plus N(0, 1.5 mm) per axis and N(0, 1 deg) about each axis, interpolated between the keyframes;
6. solve IK (fast solver) at the keyframes and every 10th frame from the splines, key and interpolate;
7. render the replica and compare.

Per K (3, 4, 5, 10; 4 is the most that fits 60 clicks): clicks used (calibration + marks), the share of frames LK tracked, fingertip
trajectory error of the replica against the truth (RMS and max over every frame and tip, mm), the
same for the splines alone (tracking before IK), root position error (RMS, mm), joint-angle error
(RMS over every DOF and frame, deg), and the image difference between recording and replica (mean
absolute RGB difference, 0..255, and the share of pixels differing by more than 32). Seeded: the same
figures on every run.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from authoring.animation.ik_keyframes import solve_keys  # noqa: E402
from authoring.animation.tracks import Animation, RootTrack, Track  # noqa: E402
from authoring.errors import CalibrationError  # noqa: E402
from authoring.geometry import CalibrationOptions, calibrate  # noqa: E402
from authoring.geometry.camera import Camera  # noqa: E402
from authoring.media import open_movie  # noqa: E402
from authoring.model.dofs import DofTable  # noqa: E402
from authoring.model.fk import Kinematics  # noqa: E402
from authoring.model.graph import MeshData, Node, NodeGraph  # noqa: E402
from authoring.model.library import load_model, save_model  # noqa: E402
from authoring.model.model import Model  # noqa: E402
from authoring.model.rotations import quaternion_from_axis_angle, quaternion_multiply, rigid_transform  # noqa: E402
from authoring.render.example import example_cameras, synthetic_grasp, write_example_scene  # noqa: E402
from authoring.render.job import prepare  # noqa: E402
from authoring.render.pipeline import render_frames, render_stimulus  # noqa: E402
from authoring.render.scene import load_scene  # noqa: E402
from authoring.tracking import Mark, MarkSet, feature_points, sample_trajectory  # noqa: E402
from authoring.tracking.propagate import propagate_mark  # noqa: E402
from protocol.util.command_line import add_json_option, non_negative_int, script_parser  # noqa: E402
from protocol.util.json_files import write_json  # noqa: E402

FPS = 50.0
CLICK_SD_PX = 0.5
ROOT_SD_M, ROOT_SD_DEG = 0.0015, 1.0
KEY_EVERY = 10
TARGET_RMS_MM, TARGET_CLICKS = 3.0, 60
# the calibration object: 10 sphere centres (m) around the ball, not coplanar
OBJECT_M = np.array([
    [-0.1, -0.035, -0.05], [0.12, -0.035, -0.05], [-0.1, -0.035, 0.05], [0.12, -0.035, 0.05], [-0.1, 0.075, -0.05],
    [0.12, 0.075, -0.05], [-0.1, 0.075, 0.05], [0.12, 0.075, 0.05], [0.01, 0.08, 0.0], [0.17, 0.02, 0.0],
])  # fmt: skip


def known_grasp(frames: int) -> Animation:
    """The truth: the example grasp re-keyed at irregular times, with a curved approach and a pre-shape."""
    base = synthetic_grasp(fps=FPS, frames=frames)
    duration = base.duration_s
    times = duration * np.array([0.0, 0.17, 0.38, 0.55, 0.72, 0.86, 1.0])
    phase = times / duration
    pos, quat = base.root.sample(times)  # type: ignore[union-attr]
    pos = pos + np.stack(
        [np.zeros_like(phase), 0.02 * np.sin(np.pi * phase), 0.015 * np.sin(2 * np.pi * phase)], axis=1
    )
    twist = quaternion_from_axis_angle([0.0, 1.0, 0.0], np.radians(14.0) * np.sin(np.pi * phase))
    quat = np.array([quaternion_multiply(t, q) for t, q in zip(twist, quat, strict=True)])
    model = load_model("hand-right")
    lo, hi = model.dofs.limits()
    dofs = {}
    for name, track in base.dofs.items():
        j = model.dofs.index(name)
        wave = np.radians(10.0) * np.sin(2 * np.pi * phase) * (1.0 if "flexion" in name else 0.3)
        dofs[name] = Track(times_s=times, values_rad=np.clip(track.sample(times) + wave, lo[j], hi[j]))
    root = RootTrack(times_s=times, positions_m=pos, quaternions_wxyz=quat)
    return dataclasses.replace(base, dofs=dofs, root=root)


def _sphere(folder: Path) -> Path:
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.003)
    data = MeshData(vertices_m=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces), color_rgba=(1.0, 1.0, 1.0, 1.0))
    model = Model(
        name="dot",
        graph=NodeGraph(nodes=(Node(name="dot", parent=None, mesh=data),)),
        dofs=DofTable(name="dot", dofs=()),
    )
    glb, _ = save_model(model, folder / "dot.glb")
    return glb


def calibration_clicks(folder: Path, cameras: tuple[Camera, Camera], rng: np.random.Generator) -> list[np.ndarray]:
    """Render the object through the true cameras; click each sphere: its image centroid + noise."""
    _sphere(folder)
    actors = []
    for k, centre in enumerate(OBJECT_M):
        write_json(
            folder / f"p{k}.pose.json",
            {"root": {"position": centre.tolist(), "quaternion": [1, 0, 0, 0]}},
            "pose",
            error=CalibrationError,
        )
        actors.append(f'[[actor]]\nname = "p{k}"\nmodel = "dot.glb"\npose = "p{k}.pose.json"\n'
                      'material = { base_rgb = [1.0, 1.0, 1.0], shading = "unlit" }\n')  # fmt: skip
    (folder / "OBJECT.toml").write_text(
        "schema_version = 1\n[output]\nfps = 50\nframes = 1\nbackground_rgb = [0.0, 0.0, 0.0]\n"
        '[cameras]\nleft = "left.cam.json"\nright = "right.cam.json"\n' + "".join(actors), encoding="utf-8",
    )  # fmt: skip
    images = next(render_frames(prepare(load_scene(folder / "OBJECT.toml")), 0, 1))
    clicks = []
    for image, camera in zip(images, cameras, strict=True):
        weight = image[..., 0].astype(np.float64) ** 2.2
        uv = []
        height, width = weight.shape
        for u, v in camera.project(OBJECT_M):
            u0, v0 = int(round(u)), int(round(v))
            top, bottom, left, right = max(v0 - 10, 0), min(v0 + 11, height), max(u0 - 10, 0), min(u0 + 11, width)
            window = weight[top:bottom, left:right]  # cut at the image's edge
            vv, uu = np.mgrid[top:bottom, left:right]
            uv.append([(window * uu).sum() / window.sum(), (window * vv).sum() / window.sum()])
        clicks.append(np.array(uv) + rng.normal(0.0, CLICK_SD_PX, (len(uv), 2)))
    return clicks


def _poses(animation: Animation, model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame: DOFs (F, D), world_from_model (F, 4, 4), tips (F, 5, 3)."""
    samples = animation.frames(model)
    roots = rigid_transform(samples.positions_m, samples.quaternions_wxyz)
    return samples.dofs_rad, roots, Kinematics(model).tips(samples.dofs_rad, roots)


def animator_root(truth: Animation, keyframes: list[int], rng: np.random.Generator) -> RootTrack:
    times = np.array(keyframes) / FPS
    pos, quat = truth.root.sample(times)  # type: ignore[union-attr]
    pos = pos + rng.normal(0.0, ROOT_SD_M, pos.shape)
    noisy = []
    for q in quat:
        axis_angle = rng.normal(0.0, math.radians(ROOT_SD_DEG), 3)
        angle = float(np.linalg.norm(axis_angle))
        noisy.append(quaternion_multiply(quaternion_from_axis_angle(axis_angle / max(angle, 1e-12), angle), q))
    return RootTrack(times_s=times, positions_m=pos, quaternions_wxyz=np.array(noisy))


def _propagated(name: str, start: int, uv: dict[str, tuple[float, float]], stop: int, movie: Any,
                cams: tuple[Camera, Camera]) -> dict[tuple[int, str], np.ndarray]:  # fmt: skip
    """Trusted LK marks from `start` towards `stop` (either direction): (frame, eye) -> uv."""
    marks = propagate_mark(name, start, uv, stop, movie, cameras=cams)  # type: ignore[arg-type]
    return {(m.frame, m.eye): np.array(m.uv) for m in marks if m.trusted}


def track_tips(movie: Any, tips_true: np.ndarray, cams_true: tuple[Camera, Camera], cams: tuple[Camera, Camera],
               keyframes: list[int], rng: np.random.Generator) -> tuple[dict[str, np.ndarray], float, float]:  # fmt: skip
    """Marks at the keyframes, LK between them, triangulated and splined: (F, 3) per tip, share tracked,
    spline error RMS (mm).

    Between two keyframes each mark is propagated forward from the first and backward from the
    second, and where both are trusted they are blended, each weighted by its nearness to its own
    keyframe (the usual rotoscoping practice: drift grows with the distance from the click).
    """
    frames = tips_true.shape[0]
    names = [f"tip{t}" for t in range(tips_true.shape[1])]
    marks: list[Mark] = []
    tracked = 0
    for t, name in enumerate(names):
        clicked = {key: {eye: tuple(cam.project(tips_true[key, t][None])[0] + rng.normal(0.0, CLICK_SD_PX, 2))
                         for eye, cam in zip(("left", "right"), cams_true, strict=True)} for key in keyframes}  # fmt: skip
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
    return trajectories, tracked / max(untracked, 1), float(np.sqrt(np.mean(np.square(errors)))) * 1e3


def _image_difference(folder: Path, job: Any, replica: Animation) -> tuple[float, float]:
    recorded = open_movie("recording", catalog=folder / "stimuli").pairs()
    replica_job = prepare(job.scene, animations={"hand": replica})
    total, over, count = 0.0, 0, 0
    try:
        for (rec_l, rec_r), (rep_l, rep_r) in zip(
            recorded, render_frames(replica_job, 0, job.frame_count), strict=True
        ):
            for a, b in ((rec_l, rep_l), (rec_r, rep_r)):
                diff = np.abs(a.astype(np.int16) - b.astype(np.int16))
                total += float(diff.mean())
                over += int(np.count_nonzero(diff.max(axis=2) > 32))
                count += 1
    finally:
        recorded.close()
    return total / count, over / (count * job.eye_size[0] * job.eye_size[1])


def run(frames: int, ks: list[int], seed: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    model = load_model("hand-right")
    truth = known_grasp(frames)
    dofs_true, roots_true, tips_true = _poses(truth, model)
    with tempfile.TemporaryDirectory(prefix="replica-") as tmp:
        folder = Path(tmp)
        scene_path = write_example_scene(folder, frames=frames, fps=FPS)
        cams_true = example_cameras()
        job = prepare(load_scene(scene_path), animations={"hand": truth})
        started = time.perf_counter()
        render_stimulus(job, catalog=folder / "stimuli", stimulus_id="recording")
        render_s = time.perf_counter() - started
        clicks = calibration_clicks(folder, cams_true, rng)
        cams = tuple(calibrate(OBJECT_M, uv, cam.image_size, CalibrationOptions()).camera
                     for uv, cam in zip(clicks, cams_true, strict=True))  # fmt: skip
        movie = open_movie("recording", catalog=folder / "stimuli")
        rows = []
        for k in ks:
            keyframes = sorted({int(round(x)) for x in np.linspace(0, frames - 1, k)})
            trajectories, share, spline_mm = track_tips(movie, tips_true, cams_true, cams, keyframes, rng)  # type: ignore[arg-type]
            movie.close()
            root = animator_root(truth, keyframes, rng)
            features = dict(zip(trajectories, model.tips, strict=True))
            chosen = sorted(set(keyframes) | set(range(0, frames, KEY_EVERY)))
            replica, _ = solve_keys(model, trajectories, features, fps=FPS, frames=chosen, root=root)
            dofs, roots, tips = _poses(replica, model)
            tip_err = np.linalg.norm(tips - tips_true, axis=2) * 1e3
            mean_diff, share_over = _image_difference(folder, job, replica)
            rows.append({
                "keyframes": k, "clicks": 2 * len(OBJECT_M) + 2 * 5 * len(keyframes), "lk_tracked": round(share, 3),
                "fingertip_rms_mm": round(float(np.sqrt(np.mean(tip_err**2))), 3),
                "fingertip_max_mm": round(float(tip_err.max()), 3), "spline_rms_mm": round(spline_mm, 3),
                "root_rms_mm": round(float(np.sqrt(np.mean(np.sum((roots[:, :3, 3] - roots_true[:, :3, 3]) ** 2, axis=1)))) * 1e3, 3),
                "joint_rms_deg": round(math.degrees(float(np.sqrt(np.mean((dofs - dofs_true) ** 2)))), 3),
                "image_mean_abs_diff": round(mean_diff, 3), "image_pixels_over_32": round(share_over, 4),
            })  # fmt: skip
    calib_rms = [
        float(np.sqrt(np.mean(np.sum((c.project(OBJECT_M) - uv) ** 2, axis=1))))
        for c, uv in zip(cams, clicks, strict=True)
    ]
    return {
        "frames": frames, "fps": FPS, "duration_s": (frames - 1) / FPS, "eye_size": list(cams_true[0].image_size),
        "seed": seed, "recording_render_s": round(render_s, 2), "calibration_rms_px": [round(r, 3) for r in calib_rms],
        "rows": rows,
    }  # fmt: skip


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/replica.py            # a 4 s grasp (201 frames)",
            ".venv/bin/python benchmarks/replica.py --quick    # a 2 s grasp",
            ".venv/bin/python benchmarks/replica.py --json     # one JSON object with `rows`",
        ],
    )
    parser.add_argument("--quick", action="store_true", help="a 2 s grasp instead of 4 s")
    add_json_option(parser, "print one JSON object")
    parser.add_argument("--seed", type=non_negative_int, default=7, help="the take's random seed (default 7)")
    args = parser.parse_args()
    result = run(101 if args.quick else 201, [3, 4, 5, 10], args.seed)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"replica of a {result['duration_s']:g} s grasp, {result['frames']} frames at {FPS:g} fps, "
          f"{result['eye_size'][0]}x{result['eye_size'][1]} per eye; calibration rms "
          f"{result['calibration_rms_px'][0]:.3f} / {result['calibration_rms_px'][1]:.3f} px")  # fmt: skip
    print(
        "| K | clicks | LK tracked | fingertip RMS / max mm | spline RMS mm | root RMS mm | joint RMS deg | image mean abs diff | pixels > 32 |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in result["rows"]:
        print(f"| {r['keyframes']} | {r['clicks']} | {100 * r['lk_tracked']:.1f}% | {r['fingertip_rms_mm']:.2f} / "
              f"{r['fingertip_max_mm']:.2f} | {r['spline_rms_mm']:.2f} | {r['root_rms_mm']:.2f} | {r['joint_rms_deg']:.2f} | "
              f"{r['image_mean_abs_diff']:.2f} | {100 * r['image_pixels_over_32']:.2f}% |")  # fmt: skip
    met = [r for r in result["rows"] if r["clicks"] <= TARGET_CLICKS and r["fingertip_rms_mm"] <= TARGET_RMS_MM]
    print(f"target (<= {TARGET_CLICKS} clicks, fingertip RMS <= {TARGET_RMS_MM:g} mm): "
          + (f"met at K = {', '.join(str(r['keyframes']) for r in met)}" if met else "not met"))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
