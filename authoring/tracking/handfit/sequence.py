"""Tracking a take: frame-by-frame fits, forward and backward between the keyframes, blended.

The forward sweep starts at the first frame from the animator's pose and fits each frame from the one
before (its prediction; the features tracked from it); the backward sweep starts from the forward
sweep's last fit and runs back. At a keyframe both fits meet the animator's marks (and root, if given).
Between two keyframes `a < b` the result at frame `f` blends the forward fit (anchored at `a`) and the
backward one (anchored at `b`) by nearness and by how well each explains the images: the forward
one's odds are `(b - f) / (f - a)` times `exp((r_b - r_f) / RESIDUAL_SCALE_PX)`, `r` each fit's
silhouette residual (px), so that a sweep that has drifted from the hand, and shows it in its
residual, counts little (the DOFs and position linearly, the rotation along the shortest arc).
Before the first keyframe and after the last only one sweep is anchored, and that one is kept.

A sweep that fails (a fit diverges, an eye loses the hand) stops there: `HandTrack.error` says where,
and the fits made so far are kept. `should_stop`, asked before each frame is fitted (a frame boundary),
stops the tracking there when it answers True: `HandTrack.stopped`, with the fits made so far (the
forward sweep's alone where the backward one had not started; blended where both reached a frame).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from authoring.animation.tracks import RootTrack
from authoring.errors import TrackingError
from authoring.geometry.camera import Camera
from authoring.geometry.triangulation import triangulate
from authoring.ik.cost import IKProblem
from authoring.ik.solve import solve
from authoring.model.rotations import matrix_from_quaternion, quaternion_from_matrix
from authoring.tracking.handfit.features import feature_targets
from authoring.tracking.handfit.fit import Anchor, FitWeights, FrameFit, FrameInput, fit_frame
from authoring.tracking.handfit.observe import EyeView
from authoring.tracking.handfit.surface import HandSurface, RootPose

__all__ = ["EVALUATIONS", "KEY_EVALUATIONS", "HandTrack", "Keyframe", "frame_input", "start_dofs", "track_hand"]

Array = NDArray[np.float64]
Views = Callable[[int], tuple[EyeView, EyeView]]
KEY_EVALUATIONS, EVALUATIONS = 20, 8  # least_squares evaluations at a keyframe, elsewhere
RESIDUAL_SCALE_PX = 0.1  # a sweep's fit whose silhouette residual is this much lower counts e times more


@dataclass(frozen=True, slots=True, kw_only=True)
class Keyframe:
    """The animator's work at one frame: marks of the tips, and optionally the root's pose (a frame
    with only propagated marks and no root is not a keyframe: it only lends its marks)."""

    frame: int
    anchors: tuple[Anchor, ...]
    root: RootPose | None = None


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class HandTrack:
    """Fits of the frames tracked (in frame order), and the line that stopped a sweep, if one did."""

    fits: tuple[FrameFit, ...]
    error: str | None = None
    stopped: bool = False  # `should_stop` answered True before every frame was fitted


def frame_input(surface: HandSurface, frame: int, views: tuple[EyeView, EyeView], previous: FrameFit,
           before: tuple[EyeView, EyeView] | None, cameras: tuple[Camera, Camera], key: Keyframe | None,
           root: RootPose | None) -> FrameInput:  # fmt: skip
    """What `fit_frame` needs to fit `frame` from the fit of the frame before (`previous`; `before`: its
    views, for the features; None fits without them), the animator's work at `frame` (`key`) and the
    animator's root there (`root`, interpolated between keyframes; None: no root prior). The workbench's
    re-fit of one frame after a correction is `fit_frame(surface, cameras, frame_input(...))`."""
    reference = RootPose.from_matrix(previous.world_from_model)
    features: tuple[tuple[NDArray[np.int64], Array], ...] = ()
    if before is not None:
        dense = surface.dense_points(surface.vector(previous.dofs_rad), reference, previous.dofs_rad)
        features = tuple(feature_targets(b, a, cam, dense) for b, a, cam in zip(before, views, cameras, strict=True))
    return FrameInput(
        frame=frame, views=views, reference=reference, held_rad=previous.dofs_rad,
        prediction=surface.vector(previous.dofs_rad), rest=surface.model.dofs.rest()[surface.fitted],
        anchors=() if key is None else key.anchors, features=features,
        root_anchor=root if key is None or key.root is None else key.root,
        root_anchor_keyed=key is not None and key.root is not None,
    )  # fmt: skip


def _animator_root(keyframes: Sequence[Keyframe]) -> Callable[[int], RootPose | None]:
    """The animator's root keys interpolated (Catmull-Rom positions, squad rotations) at a frame."""
    keyed = sorted((k for k in keyframes if k.root is not None), key=lambda k: k.frame)
    if not keyed:
        return lambda frame: None
    track = RootTrack(times_s=np.array([float(k.frame) for k in keyed]),
                      positions_m=np.array([k.root.position_m for k in keyed if k.root is not None]),
                      quaternions_wxyz=np.array([quaternion_from_matrix(k.root.rotation) for k in keyed if k.root is not None]))  # fmt: skip

    def at(frame: int) -> RootPose:
        pos, quat = track.sample([float(frame)])
        return RootPose(rotation=matrix_from_quaternion(quat[0]), position_m=pos[0])

    return at


def _sweep(surface: HandSurface, cameras: tuple[Camera, Camera], views: Views, order: Sequence[int], start: FrameFit,
           keys: dict[int, Keyframe], weights: FitWeights, tick: Callable[[], None],
           should_stop: Callable[[], bool]) -> tuple[list[FrameFit], str | None, bool]:  # fmt: skip
    """The fits of `order` from `start`, the error that ended the sweep, and whether `should_stop` did."""
    root_at = _animator_root(list(keys.values()))
    fresh = {f for f, k in keys.items() if k.root is not None}
    fits: list[FrameFit] = []
    previous, before = start, None
    for frame in order:
        if should_stop():
            return fits, None, True
        key = keys.get(frame)
        try:
            now = views(frame)
            if frame in fresh and key is not None and key.root is not None:  # start again from the animator's pose
                dofs = start_dofs(surface, cameras, key, key.root) if key.anchors else previous.dofs_rad
                previous = replace(previous, world_from_model=key.root.matrix(), dofs_rad=dofs)
            data = frame_input(surface, frame, now, previous, before, cameras, key, root_at(frame))
            fit = fit_frame(
                surface, cameras, data, weights, max_evaluations=KEY_EVALUATIONS if frame in fresh else EVALUATIONS
            )
        except TrackingError as error:
            return fits, str(error), False
        fits.append(fit)
        previous, before = fit, now
        tick()
    return fits, None, False


def _forward_share(nearness: float, forward: FrameFit, backward: FrameFit) -> float:
    """The forward fit's weight in the blend (see the module docstring): `nearness` in (0, 1) to its
    keyframe, shifted towards the fit with the lower silhouette residual."""
    odds = (1.0 - nearness) / nearness * math.exp((forward.residual_px - backward.residual_px) / RESIDUAL_SCALE_PX)
    return 1.0 / (1.0 + odds)


def _blend(a: FrameFit, b: FrameFit, w: float) -> FrameFit:
    """`w` of `a` and `1 - w` of `b`."""
    ra, rb = Rotation.from_matrix(a.world_from_model[:3, :3]), Rotation.from_matrix(b.world_from_model[:3, :3])
    m = np.eye(4)
    m[:3, :3] = (ra * Rotation.from_rotvec((1 - w) * (ra.inv() * rb).as_rotvec())).as_matrix()
    m[:3, 3] = w * a.world_from_model[:3, 3] + (1 - w) * b.world_from_model[:3, 3]
    return replace(a, dofs_rad=w * a.dofs_rad + (1 - w) * b.dofs_rad, world_from_model=m,
                   residual_px=max(a.residual_px, b.residual_px), unsure=a.unsure or b.unsure)  # fmt: skip


def track_hand(surface: HandSurface, cameras: tuple[Camera, Camera], views: Views, frames: range,
               start_dofs_rad: Array, start_root: RootPose, keyframes: Sequence[Keyframe], *,
               weights: FitWeights | None = None, tick: Callable[[], None] = lambda: None,
               should_stop: Callable[[], bool] = lambda: False) -> HandTrack:  # fmt: skip
    """Fit every frame of `frames` (see the module docstring); `tick` is called after each fit,
    `should_stop` before each (True: stop there, keeping the fits made)."""
    w = weights or FitWeights()
    keys = {k.frame: k for k in keyframes}
    seed = FrameFit(frame=frames[0], dofs_rad=np.asarray(start_dofs_rad, dtype=np.float64),
                    world_from_model=start_root.matrix(), residual_px=0.0, unsure=False, evaluations=0)  # fmt: skip
    forward, error, stopped = _sweep(surface, cameras, views, list(frames), seed, keys, w, tick, should_stop)
    if error is not None or stopped or len(forward) < 2:
        return HandTrack(fits=tuple(forward), error=error, stopped=stopped)
    backward_list, error, stopped = _sweep(surface, cameras, views, list(reversed(frames))[1:], forward[-1], keys, w,
                                           tick, should_stop)  # fmt: skip
    backward = {f.frame: f for f in backward_list}
    marked = sorted(f for f, k in keys.items() if k.root is not None or any(not a.propagated for a in k.anchors))
    out = []
    for fit in forward:
        back = backward.get(fit.frame)
        i = bisect.bisect_right(marked, fit.frame)
        if back is None or fit.frame in marked or i == len(marked):
            out.append(fit)  # anchored by the keyframe before it
        elif i == 0:
            out.append(back)  # anchored by the keyframe after it
        else:
            a, b = marked[i - 1], marked[i]
            out.append(_blend(fit, back, _forward_share((b - fit.frame) / (b - a), fit, back)))
    return HandTrack(fits=tuple(out), error=error, stopped=stopped)


def start_dofs(surface: HandSurface, cameras: tuple[Camera, Camera], key: Keyframe, root: RootPose) -> Array:
    """DOFs to start from at a keyframe: the tips marked in both eyes triangulated, and the project's IK
    solved for them at `root` with the DOFs the fit holds (the wrist's) at rest, as the fit keeps them
    (rest values for a hand with no tip marked in both eyes)."""
    model = surface.model
    uv: dict[int, dict[int, tuple[float, float]]] = {}
    for a in key.anchors:
        uv.setdefault(a.tip, {})[a.eye] = a.uv
    both = sorted(t for t, eyes in uv.items() if len(eyes) == 2)
    if not both:
        return model.dofs.rest()
    xyz = triangulate(*cameras, [uv[t][0] for t in both], [uv[t][1] for t in both]).xyz
    goals = {model.tips[t]: xyz[k] for k, t in enumerate(both)}
    # the wrist moved by the IK would stay so for the whole sweep, and the root answer for it
    active = [model.dofs.names[j] for j in surface.fitted]
    return solve(IKProblem(model, goals, world_from_model=root.matrix(), active=active)).dofs_rad
