"""The replica benchmark's take: a known grasp rendered over a recorded movie, its plate, and the
animator's simulated clicks (see `replica.py`'s docstring for the noise of each).

`render_take` writes the example scene over a recorded background (a test-pattern stimulus of the
take's length, frame k behind frame k, as the render benchmark's), renders the take and its plate
(the same scene without the hand: the background movie and the ball), and returns the take's job.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from authoring.animation.tracks import Animation, RootTrack, Track  # noqa: E402
from authoring.errors import CalibrationError  # noqa: E402
from authoring.export import write_stimulus  # noqa: E402
from authoring.geometry.camera import Camera  # noqa: E402
from authoring.model.dofs import DofTable  # noqa: E402
from authoring.model.fk import Kinematics  # noqa: E402
from authoring.model.graph import MeshData, Node, NodeGraph  # noqa: E402
from authoring.model.library import load_model, save_model  # noqa: E402
from authoring.model.model import Model  # noqa: E402
from authoring.model.rotations import quaternion_from_axis_angle, quaternion_multiply, rigid_transform  # noqa: E402
from authoring.render.example import synthetic_grasp, write_example_scene  # noqa: E402
from authoring.render.job import RenderJob, prepare  # noqa: E402
from authoring.render.pipeline import open_background, render_frames, render_stimulus  # noqa: E402
from authoring.render.scene import load_scene  # noqa: E402
from protocol.testpattern import iter_stereo_frames  # noqa: E402
from protocol.util.json_files import write_json  # noqa: E402

__all__ = [
    "FPS",
    "OBJECT_M",
    "animator_root",
    "calibration_clicks",
    "known_grasp",
    "poses",
    "render_take",
    "tip_clicks",
]

FPS = 50.0
CLICK_SD_PX = 0.5
ROOT_SD_M, ROOT_SD_DEG = 0.0015, 1.0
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


def poses(animation: Animation, model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def tip_clicks(tips_true: np.ndarray, cams_true: tuple[Camera, Camera], keyframes: list[int],
               rng: np.random.Generator) -> dict[int, list[tuple[np.ndarray, np.ndarray]]]:  # fmt: skip
    """The animator's clicks of the five tips at each keyframe: {key: [(left uv, right uv) per tip]}."""
    return {key: [tuple(cam.project(tips_true[key, t][None])[0] + rng.normal(0.0, CLICK_SD_PX, 2) for cam in cams_true)
                  for t in range(tips_true.shape[1])] for key in keyframes}  # type: ignore[misc]  # fmt: skip


def render_take(folder: Path, truth: Animation, frames: int) -> RenderJob:
    """Render the take (catalog id "recording") and its plate ("plate") into `folder / "stimuli"`."""
    background = list(iter_stereo_frames(frames, 768, 288))
    write_stimulus(folder / "background", "background", [p[0] for p in background], [p[1] for p in background],
                   fps=int(FPS), catalog=folder / "background")  # fmt: skip
    scene = load_scene(write_example_scene(folder, frames=frames, fps=FPS))
    output = dataclasses.replace(scene.output, frames=frames, background_stimulus="background",
                                 background_catalog=folder / "background")  # fmt: skip
    scene = dataclasses.replace(scene, output=output)
    job = prepare(scene, animations={"hand": truth})
    render_stimulus(job, catalog=folder / "stimuli", stimulus_id="recording")
    plate = dataclasses.replace(scene, actors=tuple(a for a in scene.actors if a.name != "hand"))
    render_stimulus(prepare(plate), catalog=folder / "stimuli", stimulus_id="plate")
    return job


def rendered_pairs(job: RenderJob, replica: Animation) -> Iterator[Any]:
    """The replica drawn into the take's scene (its background movie included), pair by pair."""
    replica_job = prepare(job.scene, animations={"hand": replica})
    background = open_background(replica_job, None)
    try:
        yield from render_frames(replica_job, 0, job.frame_count, background=background)
    finally:
        if background is not None:
            background.close()
