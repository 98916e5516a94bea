"""A scene file made ready to draw: models, animations, poses and cameras loaded and checked together.

`prepare(scene)` reads every file the scene names and refuses, before anything is drawn or written,
what cannot be rendered: an unknown model, a missing or unreadable camera, cameras of different image
sizes, an eye size that is not a uniform scale of the cameras' image, an animation with a DOF the
model lacks or a key outside a DOF's limits, a scene of poses only without a frame count (the scene
file states its frame rate: `authoring.render.scene`). Every
error names the file and the key. The `RenderJob` it returns samples each actor's pose at every output
frame (frame k at time k / fps; an animation holds its last pose after its end).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from authoring.animation.io import load_animation
from authoring.animation.tracks import Animation
from authoring.errors import AuthoringError, ModelError, RenderError
from authoring.geometry.files import read_camera
from authoring.model.fk import Kinematics
from authoring.model.library import BUILTIN_MODELS, load_model
from authoring.model.model import Model, pose_from_json
from authoring.model.rotations import rigid_transform
from authoring.render.cameras import EyeCamera, display_cameras, eye_camera
from authoring.render.meshes import ActorGeometry, actor_geometry, node_matrices
from authoring.render.scene import ActorSpec, SceneFile
from protocol.util.json_files import read_json

__all__ = ["Actor", "RenderJob", "prepare"]

Array = NDArray[np.float64]
POSE_BATCH = 64  # frames whose node matrices are computed in one vectorised call
_ASPECT_AGREE = 0.01  # two pixel or display aspects within 1 % are one


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Actor:
    """One actor: its model, geometry, and either an animation or a fixed pose."""

    spec: ActorSpec
    model: Model
    geometry: ActorGeometry
    kinematics: Kinematics
    animation: Animation | None
    fixed_dofs: Array | None = None
    fixed_root: Array | None = None  # (4, 4) world_from_model

    def matrices(self, times_s: Array) -> NDArray[np.float32]:
        """`(P, R, 7, 4)` matrix rows at `times_s` (see `node_matrices`)."""
        if self.animation is None:
            count = len(times_s)
            dofs = np.broadcast_to(
                self.fixed_dofs if self.fixed_dofs is not None else np.zeros(0), (count, len(self.model.dofs))
            )
            root = np.broadcast_to(self.fixed_root if self.fixed_root is not None else np.eye(4), (count, 4, 4))
            return node_matrices(self.kinematics, np.ascontiguousarray(dofs), np.ascontiguousarray(root), self.geometry)
        held = np.minimum(times_s, self.animation.duration_s)
        poses = self.animation.sample(self.model, held)
        root = rigid_transform(poses.positions_m, poses.quaternions_wxyz)
        return node_matrices(self.kinematics, poses.dofs_rad, root, self.geometry)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class RenderJob:
    """Everything the renderer needs, checked: eyes, actors, frame timeline, output settings."""

    scene: SceneFile
    eyes: tuple[EyeCamera, EyeCamera]
    actors: tuple[Actor, ...]
    fps: Fraction
    frame_count: int
    eye_size: tuple[int, int]
    display_aspect: Fraction
    light_direction_world: tuple[float, float, float]
    inputs: tuple[tuple[str, Path], ...]  # (role, file) of every file read, for provenance

    def frame_matrices(self, start: int, stop: int) -> Iterator[tuple[int, list[NDArray[np.float32]]]]:
        """(frame, one (R, 7, 4) array per actor) for frames start .. stop - 1, computed in batches."""
        for first in range(start, stop, POSE_BATCH):
            frames = np.arange(first, min(stop, first + POSE_BATCH))
            times = frames / float(self.fps)
            batches = [actor.matrices(times) for actor in self.actors]
            for k, frame in enumerate(frames):
                yield int(frame), [batch[k] for batch in batches]


def _where(scene: SceneFile, section: str = "") -> str:
    return f"scene '{scene.path}'" + (f" [{section}]" if section else "")


def _check_animation(animation: Animation, model: Model, path: Path, where: str) -> None:
    lo, hi = model.dofs.limits()
    for name, track in animation.dofs.items():
        if name not in model.dofs:
            raise RenderError(
                f"{where} animation '{path}': track for dof {name!r}, which model {model.name!r} does not have "
                f"(retarget it first: authoring animate retarget)"
            )
        j = model.dofs.index(name)
        bad = np.flatnonzero((track.values_rad < lo[j] - 1e-9) | (track.values_rad > hi[j] + 1e-9))
        if bad.size:
            k = int(bad[0])
            raise RenderError(
                f"{where} animation '{path}': dof {name!r} key at {track.times_s[k]:g} s is "
                f"{math.degrees(track.values_rad[k]):.3f} deg: expected within its limits "
                f"[{math.degrees(lo[j]):g}, {math.degrees(hi[j]):g}] deg"
            )


def _actor(
    scene: SceneFile, spec: ActorSpec, index: int, given: Animation | None = None
) -> tuple[Actor, list[tuple[str, Path]]]:
    where = _where(scene, f"actor #{index + 1}")
    try:
        model = load_model(spec.model)
    except AuthoringError as exc:
        raise RenderError(f"{where} model: {exc}") from exc
    inputs: list[tuple[str, Path]] = []
    if spec.model not in BUILTIN_MODELS:
        inputs.append((f"actor.{spec.name}.model", Path(spec.model)))
    for material in (spec.material, *(m for _, m in spec.node_materials)):
        if material.texture is not None:
            inputs.append((f"actor.{spec.name}.texture", material.texture))
    geometry = actor_geometry(spec.name, model, spec.material, spec.node_materials, where)
    kinematics = Kinematics(model)
    if spec.animation is not None:
        try:
            animation = load_animation(spec.animation) if given is None else given
        except AuthoringError as exc:
            raise RenderError(f"{where} animation: {exc}") from exc
        _check_animation(animation, model, spec.animation, where)
        inputs.append((f"actor.{spec.name}.animation", spec.animation))
        return Actor(spec=spec, model=model, geometry=geometry, kinematics=kinematics, animation=animation), inputs
    if spec.pose is None:
        raise RenderError(f"{where}: expected an animation or a pose")
    try:
        pose = pose_from_json(model, read_json(spec.pose, "pose file", error=ModelError), what=f"pose '{spec.pose}'")
    except AuthoringError as exc:
        raise RenderError(f"{where} pose: {exc}") from exc
    inputs.append((f"actor.{spec.name}.pose", spec.pose))
    root = pose.world_from_model()
    return Actor(spec=spec, model=model, geometry=geometry, kinematics=kinematics, animation=None,
                 fixed_dofs=pose.dofs_rad, fixed_root=root), inputs  # fmt: skip


def _display_aspect(scene: SceneFile, eyes: tuple[EyeCamera, EyeCamera], eye_size: tuple[int, int]) -> Fraction:
    """One eye's shape as shown: the scene's, else the calibrated cameras' (W * pixel_aspect / H: 4/3 for a
    PAL field's 768x288 with fy = fx / 2), else square pixels. Cameras with non-square pixels must agree
    with the scene's (a stimulus shown at another shape than its cameras saw is distorted)."""
    given = scene.output.display_aspect
    if scene.display is not None:
        return given or Fraction(*eye_size)
    aspects = [eye.camera.pixel_aspect for eye in eyes]
    if abs(aspects[0] - aspects[1]) > _ASPECT_AGREE * aspects[0]:
        raise RenderError(
            f"{_where(scene, 'cameras')}: pixel aspects {aspects[0]:g} (left) and {aspects[1]:g} (right): expected "
            "the same pixel shape in both eyes (one stimulus has one display aspect)"
        )
    # A shown shape is a simple ratio (4/3, 16/9): a fitted pixel aspect of 0.50001 shows at 4/3.
    shown = Fraction(eye_size[0] * aspects[0] / eye_size[1]).limit_denominator(100)
    if given is None:
        return shown if aspects[0] != 1.0 else Fraction(*eye_size)
    if aspects[0] != 1.0 and abs(float(given) - float(shown)) > _ASPECT_AGREE * float(shown):
        raise RenderError(
            f"{_where(scene, 'output')}: display_aspect = '{given}': the cameras (pixel aspect {aspects[0]:g}) show "
            f"{eye_size[0]}x{eye_size[1]} at {shown} ({float(shown):.4g}): expected that, or leave display_aspect out"
        )
    return given


def _eyes(scene: SceneFile) -> tuple[tuple[EyeCamera, EyeCamera], tuple[int, int], list[tuple[str, Path]]]:
    where = _where(scene, "cameras")
    if scene.display is not None:
        eye_size = scene.output.eye_size
        if eye_size is None:
            raise RenderError(f"{_where(scene, 'output')}: a display-geometry camera needs eye_size = [width, height]")
        return display_cameras(scene.display, eye_size, where), eye_size, []
    if scene.cameras is None:
        raise RenderError(f"{where}: expected left and right camera files or a display geometry")
    cameras = []
    for eye, path in (("left", scene.cameras.left), ("right", scene.cameras.right)):
        try:
            cameras.append(read_camera(path)[0])
        except AuthoringError as exc:
            raise RenderError(f"{where} {eye}: {exc}") from exc
    left, right = cameras
    if left.image_size != right.image_size:
        raise RenderError(
            f"{where}: the left camera's image is {left.image_size[0]}x{left.image_size[1]}, the right one's "
            f"{right.image_size[0]}x{right.image_size[1]}: expected one image size for both eyes"
        )
    eye_size = scene.output.eye_size or left.image_size
    eyes = (eye_camera(left, eye_size, f"{where} left"), eye_camera(right, eye_size, f"{where} right"))
    return eyes, eye_size, [("camera.left", scene.cameras.left), ("camera.right", scene.cameras.right)]


def _light(scene: SceneFile, eyes: tuple[EyeCamera, EyeCamera]) -> tuple[float, float, float]:
    direction = np.asarray(scene.light.direction, dtype=np.float64)
    norm = float(np.linalg.norm(direction))
    if norm < 1e-9:
        raise RenderError(
            f"{_where(scene, 'light')} direction = {list(scene.light.direction)}: expected a non-zero vector"
        )
    if scene.light.frame == "camera":
        direction = eyes[0].camera.R.T @ direction  # camera axes -> world
    direction = direction / np.linalg.norm(direction)
    return float(direction[0]), float(direction[1]), float(direction[2])


def prepare(scene: SceneFile, *, animations: Mapping[str, Animation] | None = None) -> RenderJob:
    """Load and check everything `scene` names (see the module docstring).

    `animations` maps actor names to animations built in memory (a batch's variants) that replace
    the ones their actors' files hold; the files stay the recorded inputs, and the given animations
    are checked against the models like read ones.
    """
    given = dict(animations or {})
    unknown = sorted(set(given) - {spec.name for spec in scene.actors if spec.animation is not None})
    if unknown:
        raise RenderError(f"{_where(scene)}: no animated actor named {unknown[0]!r} to give an animation to")
    eyes, eye_size, inputs = _eyes(scene)
    actors = []
    for index, spec in enumerate(scene.actors):
        actor, actor_inputs = _actor(scene, spec, index, given.get(spec.name))
        actors.append(actor)
        inputs += actor_inputs
    animated = [actor.animation for actor in actors if actor.animation is not None]
    output = _where(scene, "output")
    fps = scene.output.fps
    frames = scene.output.frames
    if frames is None:
        if not animated:
            raise RenderError(f"{output}: a scene of poses only needs frames = ... (stereo pairs to render)")
        frames = max(int(math.floor(animation.duration_s * float(fps) + 1e-9)) + 1 for animation in animated)
    if scene.output.codec == "h264" and (eye_size[0] % 2 or eye_size[1] % 2):
        raise RenderError(
            f"{output} codec = 'h264': eye_size {eye_size[0]}x{eye_size[1]}: expected an even width and height"
        )
    aspect = _display_aspect(scene, eyes, eye_size)
    if scene.output.background_stimulus is not None and Path(scene.output.background_stimulus).exists():
        inputs.append(("background", Path(scene.output.background_stimulus)))
    return RenderJob(
        scene=scene, eyes=eyes, actors=tuple(actors), fps=fps, frame_count=frames, eye_size=eye_size,
        display_aspect=aspect, light_direction_world=_light(scene, eyes), inputs=tuple(inputs),
    )  # fmt: skip
