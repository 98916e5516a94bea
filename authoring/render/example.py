"""An example scene to start from: the default right hand reaching for a ball and closing on it.

`write_example_scene(folder)` writes a complete, renderable scene folder:

    SCENE.toml        the scene (hand + ball, both cameras, 768x288 eyes, 50 fps, M-JPEG)
    left.cam.json     two calibrated cameras (CAMERA.json) 120 mm apart, 0.8 m from the ball,
    right.cam.json    converging on it, principal points off centre; world y up, ball at the origin
    grasp.anim.json   the grasp: the wrist travels in from the right, fingers open then close
    ball.pose.json    the ball's pose (at the origin)

It is what `authoring render --example DIR` writes, what the render benchmark draws, and a scene a lab
can edit into its own (swap the cameras for its calibration, the animation for its reconstruction).
Its 50 fps stimulus plays on a 50 Hz rig, such as the shipped `rigs/offscreen-50hz.toml`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from authoring.animation.io import save_animation
from authoring.animation.tracks import Animation, RootTrack, Track
from authoring.errors import CalibrationError
from authoring.geometry.camera import Camera
from authoring.model.props import BALL_RADIUS_M
from authoring.model.rotations import quaternion_from_matrix
from protocol.util.atomic_files import write_atomic
from protocol.util.json_files import write_json

__all__ = ["example_cameras", "synthetic_grasp", "write_example_scene"]

EYE_SIZE = (768, 288)
# hand axes in the world: distal (+Y) towards -x, palmar (+Z) down (-y), radial (+X) towards the cameras (+z)
_HAND_IN_WORLD = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
_PALM_IN_HAND_M = np.array([0.0, 0.05, 0.012])  # the palm's centre in the hand frame, roughly
# DOF keys in degrees: open (start), wide open (before contact), closed on the ball
_FINGER_KEYS = {"flexion1": (5.0, -10.0, 50.0), "flexion2": (15.0, 5.0, 55.0), "flexion3": (8.0, 0.0, 40.0)}
_THUMB_KEYS = {
    "r_thumb_flexion1": (5.0, 0.0, 25.0), "r_thumb_pivot1": (10.0, 25.0, 30.0),
    "r_thumb_flexion2": (10.0, 0.0, 35.0), "r_thumb_flexion3": (10.0, 0.0, 30.0),
}  # fmt: skip
_SCENE = """\
# An example scene: the default right hand reaching for a ball and closing on it (see `authoring render --help`).
schema_version = 1

[output]
fps = {fps:g}                          # stereo pairs per second: rigs of {fps:g} Hz (or a multiple) play it
eye_size = [{width}, {height}]
codec = "mjpeg"
background_rgb = [0.12, 0.12, 0.14]

[cameras]
left = "left.cam.json"
right = "right.cam.json"

[[actor]]
name = "hand"
model = "hand-right"
animation = "grasp.anim.json"

[[actor]]
name = "ball"
model = "ball"
pose = "ball.pose.json"
material = {{ base_rgb = [0.35, 0.55, 0.85], roughness = 0.4 }}
"""


def example_cameras(*, distortion: bool = False) -> tuple[Camera, Camera]:
    """Two cameras 120 mm apart, 0.8 m in front of the ball, converging on a point above it (the
    whole hand stays in the picture from its approach to its grip)."""
    target = np.array([0.03, 0.05, 0.0])
    cameras = []
    for side, pp in ((-1.0, (380.0, 140.0)), (1.0, (387.0, 146.5))):
        cameras.append(
            Camera.looking_at(
                (side * 0.06, 0.16, 0.8),
                target,
                image_size=EYE_SIZE,
                fov_deg=38.0,
                principal_point=pp,
                k1=-0.12 if distortion else 0.0,
                k2=0.02 if distortion else 0.0,
            )  # fmt: skip
        )
    return cameras[0], cameras[1]


def synthetic_grasp(*, fps: float = 50.0, frames: int = 100) -> Animation:
    """The default right hand's grasp of the ball at the origin (`frames` frames at `fps`)."""
    duration = (frames - 1) / fps
    times = np.array([0.0, 0.5 * duration, duration])
    palm_target = np.array([0.0, BALL_RADIUS_M + 0.014, 0.0])
    arrive = palm_target - _HAND_IN_WORLD @ _PALM_IN_HAND_M
    start = arrive + np.array([0.13, 0.05, 0.02])
    positions = np.stack([start, arrive + np.array([0.02, 0.012, 0.0]), arrive])
    quaternion = quaternion_from_matrix(_HAND_IN_WORLD)
    root = RootTrack(times_s=times, positions_m=positions, quaternions_wxyz=np.tile(quaternion, (3, 1)))
    dofs: dict[str, Track] = {}
    for finger in ("index", "middle", "ring", "pinky"):
        for joint, keys in _FINGER_KEYS.items():
            dofs[f"r_{finger}_{joint}"] = Track(times_s=times, values_rad=np.radians(keys), interpolation="catmull-rom")
    for name, keys in _THUMB_KEYS.items():
        dofs[name] = Track(times_s=times, values_rad=np.radians(keys), interpolation="catmull-rom")
    return Animation(model="hand-right", fps=fps, frame_count=frames, dofs=dofs, root=root)


def write_example_scene(folder: str | Path, *, frames: int = 100, fps: float = 50.0, distortion: bool = False) -> Path:
    """Write the example scene into `folder` (created); returns the SCENE.toml path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    left, right = example_cameras(distortion=distortion)
    write_json(folder / "left.cam.json", left.to_json(), "camera file", error=CalibrationError)
    write_json(folder / "right.cam.json", right.to_json(), "camera file", error=CalibrationError)
    save_animation(synthetic_grasp(fps=fps, frames=frames), folder / "grasp.anim.json")
    write_json(
        folder / "ball.pose.json",
        {"root": {"position": [0.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}},
        "pose",
        error=CalibrationError,
    )
    scene = folder / "SCENE.toml"
    write_atomic(scene, _SCENE.format(fps=fps, width=EYE_SIZE[0], height=EYE_SIZE[1]))
    return scene
