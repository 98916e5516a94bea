"""The workbench's pose and key actions: the model, its pose at a frame, keys, warps, snaps and live IK.

Like `authoring.workbench.actions`, each is a pure function of a `Project` (or of a pose) calling the
library: key edits are `authoring.workbench.animation_section`, time warping `authoring.animation.warp`,
retargeting `authoring.animation.retarget`, the inverse technique the fast IK solver on the goals
that tips snapped to features give (their 3D splines at the frame). Their command is `authoring keyframes`.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from authoring.animation.interpolate import Interpolation
from authoring.animation.retarget import RetargetReport, prefix_rename, retarget
from authoring.animation.tracks import Animation
from authoring.animation.warp import TimeWarpReport, scale_time
from authoring.errors import AnimationError, AuthoringError, ProjectError
from authoring.ik.cost import CostParams, IKProblem
from authoring.ik.solve import IKResult, solve
from authoring.model.library import BUILTIN_MODELS, load_model
from authoring.model.model import Model, Pose
from authoring.project import Project
from authoring.tracking.features import feature_points
from authoring.tracking.spline import FeatureSpline
from authoring.workbench import animation_section as key_edits
from authoring.workbench.actions import cameras_of
from authoring.workbench.animation_section import AnimationSection, section_of, with_section

__all__ = [
    "DEFAULT_MODEL",
    "delete_key",
    "frame_time",
    "goals_at",
    "interpolate",
    "key_channel",
    "lock",
    "solve_in",
    "model_of",
    "move_key",
    "move_keys",
    "pose_at",
    "retarget_keys",
    "scale_keys",
    "section_of",
    "set_key",
    "snap",
    "solve_pose",
    "warp_keys",
    "with_ik",
    "with_model",
]

DEFAULT_MODEL = "hand-right"


def _model_path(spec: str, project_path: str | os.PathLike[str]) -> str:
    if spec in BUILTIN_MODELS or Path(spec).is_absolute():
        return spec
    return str(Path(project_path).parent / spec)


def model_of(project: Project, project_path: str | os.PathLike[str]) -> Model:
    """The model the project's keys pose (`DEFAULT_MODEL` until one is chosen)."""
    spec = section_of(project).model or DEFAULT_MODEL
    return load_model(_model_path(spec, project_path))


def with_model(project: Project, spec: str, project_path: str | os.PathLike[str]) -> Project:
    """The project posing model `spec` (checked by loading it); existing keys are kept as they are."""
    load_model(_model_path(spec, project_path))
    return with_section(project, replace(section_of(project), model=spec))


def _fps(project: Project, section: AnimationSection) -> float:
    if section.animation is not None:
        return section.animation.fps
    if project.source is not None and project.source.fps is not None:
        return project.source.fps
    raise ProjectError("keys are set at frames of the source movie: set the source first (authoring project source)")


def frame_time(project: Project, frame: int) -> float:
    """The time in seconds of source frame `frame` on the animation's timeline."""
    if frame < 0:
        raise AnimationError(f"frame {frame}: expected a frame >= 0")
    return frame / _fps(project, section_of(project))


def _animation(project: Project, model: Model) -> Animation:
    section = section_of(project)
    if section.animation is not None:
        return section.animation
    frames = project.source.frame_count if project.source is not None and project.source.frame_count else 1
    return Animation(model=model.name, fps=_fps(project, section), frame_count=frames)


def pose_at(project: Project, model: Model, frame: int) -> Pose:
    """The animated pose at `frame` (DOFs clamped to the model's limits); the rest pose without keys."""
    section = section_of(project)
    if section.animation is None:
        return Pose(dofs_rad=model.dofs.rest())
    samples = section.animation.sample(model, [frame_time(project, frame)])
    return Pose(position_m=samples.positions_m[0], quaternion_wxyz=samples.quaternions_wxyz[0],
                dofs_rad=samples.dofs_rad[0])  # fmt: skip


def _with_animation(project: Project, animation: Animation | None) -> Project:
    return with_section(project, replace(section_of(project), animation=animation))


def set_key(project: Project, model: Model, frame: int, pose: Pose, *, root: bool = True) -> Project:
    """A key of every DOF (and of the root, unless `root` is False) at `frame` (`keyframes key`)."""
    anim = _animation(project, model)
    root_key = (pose.position_m, pose.quaternion_wxyz) if root else None
    return _with_animation(project, key_edits.set_key(anim, model, frame_time(project, frame), pose.dofs_rad, root_key))


def key_channel(project: Project, model: Model, frame: int, pose: Pose, dof: str) -> Project:
    """A key of `dof` alone (or `animation_section.ROOT`) at `frame`, from `pose` (`keyframes key --dof`)."""
    anim = _animation(project, model)
    changed = key_edits.key_channel(anim, model, frame_time(project, frame), dof, pose.dofs_rad,
                                    (pose.position_m, pose.quaternion_wxyz))  # fmt: skip
    return _with_animation(project, changed)


def interpolate(project: Project, dof: str, kind: Interpolation, *, tension: float | NDArray[np.float64] = 0.0,
                continuity: float | NDArray[np.float64] = 0.0, bias: float | NDArray[np.float64] = 0.0) -> Project:  # fmt: skip
    """DOF track `dof`'s interpolation and its tension, continuity and bias (`keyframes interpolate`)."""
    anim = key_edits.interpolate(_keyed(project), dof, kind, tension=tension, continuity=continuity, bias=bias)
    return _with_animation(project, anim)


def _keyed(project: Project) -> Animation:
    anim = section_of(project).animation
    if anim is None:
        raise AnimationError("the project has no keys yet (set one: authoring keyframes key)")
    return anim


def delete_key(project: Project, frame: int, dof: str | None = None) -> Project:
    """Without the key at `frame` of `dof` (`animation_section.ROOT` for the root; None: all) (`keyframes unkey`)."""
    anim = key_edits.delete_key(_keyed(project), frame_time(project, frame), dof)
    return _with_animation(project, anim if anim.dofs or anim.root is not None else None)


def move_key(project: Project, frame: int, to_frame: int, dof: str | None = None) -> Project:
    """The key at `frame` of `dof` (None: all tracks keyed there) moved to `to_frame` (`keyframes move`)."""
    anim = _keyed(project)
    return _with_animation(
        project, key_edits.move_key(anim, frame_time(project, frame), frame_time(project, to_frame), dof)
    )


def move_keys(project: Project, moves: Mapping[int, int], dof: str | None = None) -> Project:
    """Keys at several frames moved at once (frame -> new frame) of `dof` (None: all tracks keyed there);
    AnimationError where two would land on one frame, or one on a key that stays."""
    staying = _key_frames(project, dof) - set(moves)
    targets = list(moves.values())
    if len(set(targets)) != len(targets) or staying & set(targets) or min(targets, default=0) < 0:
        raise AnimationError(f"moving keys {dict(moves)}: they would land on one frame, on a key that stays, "
                             "or before frame 0: expected distinct free frames >= 0")  # fmt: skip
    anim = _keyed(project)
    fps = anim.fps
    # through times no key has (past the end), then to the targets: no move lands on a key still to move
    parked = {f: anim.frame_count + 1 + i for i, f in enumerate(moves)}
    for f, p in parked.items():
        anim = key_edits.move_key(anim, f / fps, p / fps, dof)
    for f, p in parked.items():
        anim = key_edits.move_key(anim, p / fps, moves[f] / fps, dof)
    frames = max(moves.values(), default=0) + 1
    return _with_animation(project, replace(anim, frame_count=max(frames, _keyed(project).frame_count)))


def scale_keys(project: Project, frames: Iterable[int], factor: float, dof: str | None = None) -> Project:
    """The keys at `frames` spread `factor` times as far from the first of them (whole frames)."""
    chosen = sorted(set(frames))
    if not chosen or not (np.isfinite(factor) and factor > 0):
        raise AnimationError(f"scaling keys {chosen} by {factor}: expected keys and a factor > 0")
    first = chosen[0]
    return move_keys(project, {f: first + round((f - first) * factor) for f in chosen if f != first}, dof)


def _key_frames(project: Project, dof: str | None) -> set[int]:
    anim = _keyed(project)
    times = key_edits.key_times(anim)
    picked = times.values() if dof is None else [times.get(dof, ())]
    return {round(t * anim.fps) for ts in picked for t in ts}


def warp_keys(project: Project, factor: float) -> tuple[Project, TimeWarpReport]:
    """The animation played `factor` times longer (whole frames, same fps) (`keyframes warp`)."""
    anim, report = scale_time(_keyed(project), factor)
    return _with_animation(project, anim), report


def retarget_keys(
    project: Project, spec: str, project_path: str | os.PathLike[str], *, rename_prefix: tuple[str, str] | None = None
) -> tuple[Project, RetargetReport]:
    """The keys moved onto model `spec` by DOF name (optionally renaming a prefix) (`keyframes retarget`)."""
    anim = _keyed(project)
    target = load_model(_model_path(spec, project_path))
    rename = None if rename_prefix is None else prefix_rename(tuple(anim.dofs), *rename_prefix)
    out, report = retarget(anim, target, rename=rename)
    section = replace(section_of(project), model=spec, animation=out)
    return with_section(project, section), report


def snap(project: Project, model: Model, tip: str, feature: str | None) -> Project:
    """Tie `tip` to `feature`'s trajectory (None: release it) (`keyframes snap`)."""
    if tip not in model.tips:
        raise ProjectError(f"snap {tip!r}: not a tip of model {model.name!r}; tips are {', '.join(model.tips)}")
    section = section_of(project)
    snaps = dict(section.snaps)
    if feature is None:
        snaps.pop(tip, None)
    else:
        if feature not in project.marks.features():
            known = ", ".join(project.marks.features()) or "none"
            raise ProjectError(f"snap {tip!r} to {feature!r}: no such feature (features: {known})")
        snaps[tip] = feature
    return with_section(project, replace(section, snaps=snaps))


def goals_at(project: Project, frame: int) -> dict[str, NDArray[np.float64]]:
    """The 3D goal (metres) of every snapped tip at `frame`: its feature's spline there (held past
    the marked range); tips whose feature has no 3D points yet are left out."""
    cams = cameras_of(project)
    if cams is None:
        return {}
    goals: dict[str, NDArray[np.float64]] = {}
    for tip, feature in section_of(project).snaps.items():
        try:
            points = feature_points(project.marks, feature, *cams)
        except AuthoringError:
            continue
        curve = FeatureSpline(frames=points.frames.astype(float), xyz=points.xyz, kind=project.spline_of(feature))
        goals[tip] = np.asarray(curve(np.array([float(frame)]))[0], dtype=np.float64)
    return goals


def lock(project: Project, model: Model, dof: str, locked: bool) -> Project:
    """`dof` kept out of the IK (`locked`) or given back to it (`keyframes ik --lock / --unlock`)."""
    if dof not in model.dofs.names:
        raise ProjectError(f"lock {dof!r}: not a DOF of model {model.name!r}")
    section = section_of(project)
    locks = (set(section.locks) | {dof}) if locked else (set(section.locks) - {dof})
    return with_section(project, replace(section, locks=tuple(sorted(locks))))


def with_ik(project: Project, **params: float) -> Project:
    """The IK cost's parameters (`animation_section.IK_PARAMS`) set, checked by `CostParams`."""
    section = section_of(project)
    ik = {**section.ik, **params}
    try:
        CostParams(**ik)
    except TypeError as exc:
        raise ProjectError(f"ik parameters {sorted(params)}: expected {', '.join(key_edits.IK_PARAMS)}") from exc
    return with_section(project, replace(section, ik=ik))


def solve_in(project: Project, model: Model, pose: Pose, goals: Mapping[str, NDArray[np.float64]],
             *, locked: Iterable[str] = ()) -> tuple[Pose, IKResult | None]:  # fmt: skip
    """`solve_pose` with the project's locks (and `locked`) and IK parameters (`keyframes solve`)."""
    section = section_of(project)
    params = CostParams(**section.ik) if section.ik else None
    return solve_pose(model, pose, goals, locked=(*section.locks, *locked), params=params)


def solve_pose(
    model: Model, pose: Pose, goals: Mapping[str, NDArray[np.float64]], *, locked: Iterable[str] = (),
    params: CostParams | None = None,
) -> tuple[Pose, IKResult | None]:  # fmt: skip
    """The DOFs that bring the tips to `goals` under the pose's root (the fast solver, warm-started
    from the pose; `locked` DOFs keep their values). Without goals the pose is returned unchanged."""
    if not goals:
        return pose, None
    held = set(locked)
    active = [n for n in model.dofs.names if n not in held] if held else None
    world = pose.world_from_model()
    problem = IKProblem(model, dict(goals), world_from_model=world, params=params, active=active)
    result = solve(problem, solver="fast", start=pose.dofs_rad)
    return replace(pose, dofs_rad=result.dofs_rad), result
