"""A turntable contact sheet of a model: five views side by side, drawn by the stereo renderer.

`contact_sheet(model)` places the model, centred, before one camera (its left eye is kept) in five
panels: `front` (three-quarter view from the back-of-hand, thumb side, slightly from above), `side`
(the thumb side), `back` (the back of the hand), `palm`, and `fist` (the fist of
`authoring.model.poses`, in the front view). Fingers point up. The model frame is the hand's (+Y
distal, +Z palmar, +X radial for a right hand); other models are shown in the same frame. The views
are labelled in the panels' top-left corners. It is what `authoring model show MODEL --preview OUT.png`
writes.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from authoring.geometry.camera import Camera
from authoring.model.fk import Kinematics
from authoring.model.model import Model
from authoring.model.poses import pose_dofs
from authoring.model.rotations import axis_angle_matrix
from authoring.render.cameras import eye_camera
from authoring.render.gl import StereoRenderer, create_context
from authoring.render.job import Actor, RenderJob
from authoring.render.meshes import actor_geometry
from authoring.render.scene import ActorSpec, CameraFiles, LightSpec, OutputSpec, SceneFile

__all__ = ["VIEWS", "contact_sheet"]

Array = NDArray[np.float64]
Image = NDArray[np.uint8]
# (name, turn about the vertical in degrees (0: palm to the camera), tilt towards the camera, pose)
VIEWS: tuple[tuple[str, float, float, str], ...] = (
    ("front", -135.0, 20.0, "rest"),
    ("side", -90.0, 0.0, "rest"),
    ("back", 180.0, 0.0, "rest"),
    ("palm", 0.0, 0.0, "rest"),
    ("fist", -135.0, 20.0, "fist"),
)
BACKGROUND_RGB = (0.93, 0.93, 0.95)
DISTANCE_M = 0.75


def _centre(model: Model) -> Array:
    """The centre of the model's meshes' box at rest (skinned meshes: their bind pose), model frame."""
    world = Kinematics(model).world(model.dofs.rest())[0]
    points = []
    for node, matrix in zip(model.graph.nodes, world, strict=True):
        if node.mesh is not None and len(node.mesh.vertices_m):
            v = node.mesh.vertices_m
            points.append(v if node.mesh.skin is not None else v @ matrix[:3, :3].T + matrix[:3, 3])
    if not points:
        return np.zeros(3)
    every = np.concatenate(points)
    return np.asarray((every.min(axis=0) + every.max(axis=0)) / 2.0)


def _root(turn_deg: float, tilt_deg: float, centre: Array) -> Array:
    """world_from_model: the model's +Y up, its +Z (palm) towards the camera turned by `turn_deg`."""
    turn = axis_angle_matrix(np.array([0.0, 1.0, 0.0]), math.radians(turn_deg))
    tilt = axis_angle_matrix(np.array([1.0, 0.0, 0.0]), math.radians(tilt_deg))
    m = np.eye(4)
    m[:3, :3] = tilt @ turn
    m[:3, 3] = -m[:3, :3] @ centre
    return m


def contact_sheet(model: Model, *, panel_px: int = 320, msaa: int = 4) -> Image:
    """`(panel_px, 5 * panel_px, 3)` sRGB image of the five views (see the module docstring).

    The drawing runs in a thread of its own that owns its GL context, as `render_frames` does, so that
    a caller's own context (a test's, a window's) is left alone."""
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="contact-sheet") as pool:
        return pool.submit(_draw, model, panel_px, msaa).result()


def _draw(model: Model, panel_px: int, msaa: int) -> Image:
    camera = Camera.looking_at((0.0, 0.0, DISTANCE_M), (0.0, 0.0, 0.0), image_size=(panel_px, panel_px), fov_deg=19.0)
    eye = eye_camera(camera, (panel_px, panel_px), "contact sheet")
    spec = ActorSpec(name=model.name, model=model.name)
    output = OutputSpec(
        fps=Fraction(1), frames=1, eye_size=(panel_px, panel_px), msaa=msaa, background_rgb=BACKGROUND_RGB
    )
    scene = SceneFile(path=Path(f"<contact sheet of {model.name}>"), output=output, actors=(spec,),
                      cameras=CameraFiles(left=Path("-"), right=Path("-")), light=LightSpec())  # fmt: skip
    light = camera.R.T @ np.asarray(LightSpec().direction)
    light /= np.linalg.norm(light)
    geometry = actor_geometry(model.name, model, spec.material, (), "contact sheet")
    kinematics = Kinematics(model)
    centre = _centre(model)
    ctx = create_context()
    panels = []
    try:
        for name, turn, tilt, pose in VIEWS:
            actor = Actor(spec=spec, model=model, geometry=geometry, kinematics=kinematics, animation=None,
                          fixed_dofs=pose_dofs(model, pose), fixed_root=_root(turn, tilt, centre))  # fmt: skip
            job = RenderJob(scene=scene, eyes=(eye, eye), actors=(actor,), fps=Fraction(1), frame_count=1,
                            eye_size=(panel_px, panel_px), display_aspect=Fraction(1),
                            light_direction_world=(float(light[0]), float(light[1]), float(light[2])), inputs=())  # fmt: skip
            renderer = StereoRenderer(ctx, job)
            try:
                left, _ = renderer.render([actor.matrices(np.zeros(1))[0]])
            finally:
                renderer.release()
            panel = np.ascontiguousarray(left)
            cv2.putText(panel, name, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (60, 60, 70), 1, cv2.LINE_AA)
            panels.append(panel)
    finally:
        ctx.release()
    return np.concatenate(panels, axis=1)
