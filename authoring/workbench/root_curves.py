"""The root's curves in the curve view: its position as three curves of millimetres (`root x`,
`root y`, `root z`, each a `Track` of the root track's metres on that axis, keyed where the root is)
and its orientation as three Euler angles in degrees (`root orientation`), to look at.

The orientation's angles are scipy's ``'xyz'`` convention (extrinsic rotations about the fixed x,
then y, then z axes: `scipy.spatial.transform.Rotation.as_euler("xyz")`), of the quaternions the
root track gives as it interpolates them (its squad, slerp or step) on the frames drawn, unwrapped
along time so that a curve does not jump by 360 degrees where an angle passes +-180. Near gimbal lock
(the y angle at +-90 degrees) the x and z angles are not unique; scipy picks one, as it says.

    track = axis_track(root, "root y")                 # a Track: root.times_s, root.positions_m[:, 1]
    angles = euler_rad(root, times_s)                  # (N,) seconds -> (N, 3) radians, unwrapped
    owner("root y")                                    # "root": the track a curve's keys belong to
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from authoring.animation.tracks import RootTrack, Track
from authoring.workbench.animation_section import ROOT
from authoring.workbench.curve_view import DEGREES, MILLIMETRES, CurveUnit

__all__ = [
    "EULER_AXES",
    "ROOT_AXES",
    "ROOT_CURVES",
    "ROOT_ORIENTATION",
    "axis_track",
    "euler_curves",
    "euler_rad",
    "owner",
    "unit_of",
]

ROOT_AXES = {"root x": 0, "root y": 1, "root z": 2}  # a curve's name -> its column of positions_m
ROOT_ORIENTATION = "root orientation"
ROOT_CURVES = (*ROOT_AXES, ROOT_ORIENTATION)  # the curve view's entries for the root
EULER_AXES = "xyz"  # scipy's extrinsic x, then y, then z


def owner(name: str) -> str:
    """The track whose keys a curve draws: `ROOT` for the root's curves, else the name itself (a DOF)."""
    return ROOT if name in ROOT_CURVES else name


def unit_of(name: str) -> CurveUnit:
    """How the view shows the curve `name`: millimetres for a root axis, degrees otherwise."""
    return MILLIMETRES if name in ROOT_AXES else DEGREES


def axis_track(root: RootTrack, name: str) -> Track:
    """The root position's axis `name` (of `ROOT_AXES`) as a track of metres, interpolated as the root's
    position is (no per-key tension, continuity or bias: `RootTrack` has none)."""
    return Track(times_s=root.times_s, values_rad=root.positions_m[:, ROOT_AXES[name]],
                 interpolation=root.position_interpolation)  # fmt: skip


def euler_rad(root: RootTrack, times_s: ArrayLike) -> NDArray[np.float64]:
    """`(N,)` seconds (in order, close enough that an angle moves less than 180 degrees between two)
    -> `(N, 3)` Euler angles in radians (`EULER_AXES`) of the root's orientation there, unwrapped."""
    _, quats = root.sample(np.asarray(times_s, dtype=np.float64).reshape(-1))
    with warnings.catch_warnings():  # at gimbal lock scipy says it sets the third angle to 0: drawn as it says
        warnings.filterwarnings("ignore", "Gimbal lock detected", UserWarning)
        angles = Rotation.from_quat(quats[:, [1, 2, 3, 0]]).as_euler(EULER_AXES)
    return np.asarray(np.unwrap(angles, axis=0), dtype=np.float64)


def euler_curves(
    root: RootTrack, *, fps: float, last_frame: float, first_frame: float = 0.0, samples_per_frame: int = 4
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The orientation's Euler angles over the frames `first_frame..last_frame`: `(M,)` frames and
    `(M, 3)` radians, sampled `samples_per_frame` times a frame from frame 0 (or earlier, from the
    first frame shown) so that every view unwraps them alike; every whole frame is among the samples."""
    start = min(0.0, float(np.floor(first_frame)))
    frames = start + np.arange(int(np.ceil((last_frame - start) * samples_per_frame)) + 1) / samples_per_frame
    return frames, euler_rad(root, frames / fps)
