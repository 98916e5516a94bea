"""Keys out of a fit: each track reduced to the few keys that reproduce it within a tolerance.

A fit gives a pose at every frame; an animator edits keys. `reduce_track` keeps a track's first and
last frames as keys, then, while the track interpolated through its keys (the way the animation will
interpolate it: Catmull-Rom for values, Catmull-Rom positions and squad rotations for the root) strays
from the fitted values by more than the tolerance at some frame, adds the frame where it strays most.
So every frame is within the tolerance of the fit, with keys where the motion needs them; speed,
amplitude and retarget variants then work on these keys as on hand-made ones.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from authoring.animation.tracks import Animation, RootTrack, Track
from authoring.errors import TrackingError
from authoring.model.model import Model
from authoring.model.rotations import quaternion_from_matrix
from authoring.tracking.handfit.fit import FrameFit

__all__ = ["fits_to_animation", "reduce_root", "reduce_track"]

Array = NDArray[np.float64]


def _grow(keys: list[int], error: Array, tolerance: float) -> bool:
    """Add the frame of the largest error to `keys` if it is over `tolerance`; whether one was added."""
    worst = int(np.argmax(error))
    if error[worst] <= tolerance or worst in keys:
        return False
    keys.append(worst)
    keys.sort()
    return True


def reduce_track(times_s: Array, values_rad: Array, tolerance_rad: float) -> Track:
    """The fewest-keys Catmull-Rom track (greedy, see the module docstring) within `tolerance_rad`."""
    keys = sorted({0, len(times_s) - 1})
    while True:
        track = Track(times_s=times_s[keys], values_rad=values_rad[keys])
        if not _grow(keys, np.abs(track.sample(times_s) - values_rad), tolerance_rad):
            return track


def _angle(a: Array, b: Array) -> Array:
    return np.asarray(2.0 * np.arccos(np.clip(np.abs(np.sum(a * b, axis=1)), 0.0, 1.0)), dtype=np.float64)


def reduce_root(times_s: Array, positions_m: Array, quaternions_wxyz: Array, tolerance_m: float,
                tolerance_rad: float) -> RootTrack:  # fmt: skip
    """The root reduced likewise: every frame within `tolerance_m` and `tolerance_rad` of the fit."""
    keys = sorted({0, len(times_s) - 1})
    while True:
        root = RootTrack(times_s=times_s[keys], positions_m=positions_m[keys], quaternions_wxyz=quaternions_wxyz[keys])
        pos, quat = root.sample(times_s)
        # one scale for both: each error as a share of its tolerance
        error = np.maximum(
            np.linalg.norm(pos - positions_m, axis=1) / tolerance_m, _angle(quat, quaternions_wxyz) / tolerance_rad
        )
        if not _grow(keys, error, 1.0):
            return root


def fits_to_animation(model: Model, fits: Sequence[FrameFit], *, fps: float, tolerance_rad: float,
                      tolerance_m: float) -> Animation:  # fmt: skip
    """An animation of `model` from per-frame fits (consecutive frames), each track reduced."""
    if len(fits) < 1:
        raise TrackingError("keys from the fit: no frame was fitted")
    frames = np.array([f.frame for f in fits])
    if np.any(np.diff(frames) != 1):
        raise TrackingError(f"keys from the fit: frames {frames[0]}..{frames[-1]} are not consecutive")
    times = frames / fps
    dofs = np.array([f.dofs_rad for f in fits])
    tracks = {name: reduce_track(times, dofs[:, j], tolerance_rad) for j, name in enumerate(model.dofs.names)}
    roots = np.array([f.world_from_model for f in fits])
    quats = np.array([quaternion_from_matrix(m[:3, :3]) for m in roots])
    root = reduce_root(times, roots[:, :3, 3], quats, tolerance_m, tolerance_rad)
    return Animation(model=model.name, fps=fps, frame_count=int(frames[-1]) + 1, dofs=tracks, root=root)
