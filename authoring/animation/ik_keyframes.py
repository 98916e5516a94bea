"""Joint keys from 3D feature trajectories: IK at chosen frames under the animator's root keys.

Input is plain data, so any tracker can feed it: `features` maps a feature name to an `(F, 3)` array
of world positions in metres, one row per video frame at `fps` (NaN rows: not tracked in that
frame), and `feature_tips` maps feature names to the model's tip names. The root pose comes from the
animator's root track (sampled at each frame's time) or is the identity. At every chosen frame the
solver fits the joints to the goals of that frame, warm-started from the previous solution, and the
solutions become keys of one track per DOF; the root track is kept as given.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from authoring.animation.interpolate import Interpolation
from authoring.animation.tracks import Animation, RootTrack, Track
from authoring.errors import AnimationError
from authoring.ik.cost import CostParams, IKProblem
from authoring.ik.solve import IKResult, Solver, solve
from authoring.model.model import Model
from authoring.model.rotations import rigid_transform

__all__ = ["KeyedFrame", "solve_keys"]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class KeyedFrame:
    """The IK result at one keyed frame and the goals it used."""

    frame: int
    time_s: float
    goals: tuple[str, ...]
    result: IKResult


def _check_features(
    features: Mapping[str, ArrayLike], feature_tips: Mapping[str, str], model: Model
) -> tuple[dict[str, np.ndarray], int]:
    if not feature_tips:
        raise AnimationError(
            "solve keys: no feature -> tip mapping; map some features to the tips " + ", ".join(model.tips)
        )
    arrays: dict[str, np.ndarray] = {}
    n_frames = -1
    for feature, tip in feature_tips.items():
        if feature not in features:
            raise AnimationError(
                f"solve keys: feature {feature!r} has no trajectory; features are {', '.join(features)}"
            )
        if tip not in model.tips:
            raise AnimationError(
                f"solve keys: feature {feature!r} maps to {tip!r}, not a tip of {model.name!r} ({', '.join(model.tips)})"
            )
        arr = np.asarray(features[feature], dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise AnimationError(
                f"solve keys: feature {feature!r} trajectory shape {arr.shape}: expected (frames, 3) metres"
            )
        if n_frames >= 0 and arr.shape[0] != n_frames:
            raise AnimationError(f"solve keys: feature {feature!r} has {arr.shape[0]} frames, others {n_frames}")
        n_frames = arr.shape[0]
        arrays[feature] = arr
    if len(set(feature_tips.values())) != len(feature_tips):
        raise AnimationError("solve keys: two features map to the same tip")
    return arrays, n_frames


def solve_keys(
    model: Model,
    features: Mapping[str, ArrayLike],
    feature_tips: Mapping[str, str],
    *,
    fps: float,
    frames: Iterable[int] | None = None,
    root: RootTrack | None = None,
    solver: Solver = "fast",
    params: CostParams | None = None,
    start: ArrayLike | None = None,
    interpolation: Interpolation = "catmull-rom",
) -> tuple[Animation, list[KeyedFrame]]:
    """An animation with joint keys solved at `frames` (default every frame); see the module docstring."""
    arrays, n_frames = _check_features(features, feature_tips, model)
    chosen = sorted(set(range(n_frames) if frames is None else frames))
    if not chosen:
        raise AnimationError("solve keys: no frames chosen")
    if chosen[0] < 0 or chosen[-1] >= n_frames:
        raise AnimationError(
            f"solve keys: frames {chosen[0]}..{chosen[-1]} outside the trajectories' 0..{n_frames - 1}"
        )
    x = model.dofs.rest() if start is None else np.asarray(start, dtype=np.float64)
    keyed: list[KeyedFrame] = []
    for f in chosen:
        t = f / fps
        goals = {tip: arrays[feat][f] for feat, tip in feature_tips.items() if np.all(np.isfinite(arrays[feat][f]))}
        if not goals:
            raise AnimationError(f"solve keys: frame {f} has no tracked feature (all NaN); choose frames with marks")
        pose = None if root is None else rigid_transform(*(a[0] for a in root.sample([t])))
        problem = IKProblem(model, goals, world_from_model=pose, params=params)
        result = solve(problem, solver=solver, start=x)
        x = result.dofs_rad
        keyed.append(KeyedFrame(frame=f, time_s=t, goals=tuple(goals), result=result))
    times = np.array([k.time_s for k in keyed])
    values = np.array([k.result.dofs_rad for k in keyed])
    tracks = {
        name: Track(times_s=times, values_rad=values[:, j], interpolation=interpolation)
        for j, name in enumerate(model.dofs.names)
    }
    return Animation(model=model.name, fps=fps, frame_count=n_frames, dofs=tracks, root=root), keyed
