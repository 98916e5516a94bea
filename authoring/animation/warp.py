"""Time warping (global scale, monotone warp curves) and motion warping (displacement curves).

Time warps keep the animation's frame rate and give a whole number of frames: the new timeline is
`N'` frames at `fps`, and the warp is adjusted so that the old last frame lands exactly on the new last
frame (`scale_time` reports the scale actually applied). A global scale multiplies the key times (the
keys and their interpolation survive). A warp curve maps new time to old time through control points
`(new_s, old_s)`: new times strictly increasing from 0, old times non-decreasing (a flat stretch holds
the pose), joined by a monotone cubic (PCHIP, never running backwards) or straight lines. The warped
animation is baked: a linear key per DOF and root on every new frame, so it is exact on its frames.

Motion warping (Witkin & Popovic 1995): `theta'(t) = theta(t) + d(t)` on chosen DOFs, where the
displacement `d` is a C1 cubic through the given `(t, offset)` points, with zero slope at the first and
last point and at local extrema (so it never overshoots the offsets), constant beyond them (one point:
a constant offset). The result is baked on
the animation's frames; with a model, values are clamped to its limits and the clamping reported.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from authoring.animation.tracks import Animation, RootTrack, Track, frame_count_for
from authoring.errors import AnimationError
from authoring.model.model import Model

__all__ = [
    "MotionWarpReport",
    "TimeWarpReport",
    "displacement_curve",
    "motion_warp",
    "parse_points",
    "scale_time",
    "warp_time",
]

Array = NDArray[np.float64]
WarpCurve = Literal["monotone-cubic", "linear"]


@dataclass(frozen=True, slots=True, kw_only=True)
class TimeWarpReport:
    """What a time warp did: frame counts, durations, the scale applied, the speed range."""

    old_frames: int
    new_frames: int
    old_duration_s: float
    new_duration_s: float
    scale: float
    min_speed: float  # d old / d new: 0 holds a pose, 1 is real time
    max_speed: float


def parse_points(text: str, what: str) -> list[tuple[float, float]]:
    """`A:B` pairs separated by commas (`0:0,1:0.2,2:1.96`), as `authoring warp` and the workbench's
    warp fields take a warp curve's or a displacement's points; AnimationError naming `what`."""
    try:
        pairs = [tuple(float(v) for v in item.split(":")) for item in text.split(",") if item.strip()]
    except ValueError as exc:
        raise AnimationError(f"{what} {text!r}: expected A:B pairs of numbers separated by commas") from exc
    if not pairs or any(len(p) != 2 for p in pairs):
        raise AnimationError(f"{what} {text!r}: expected A:B pairs of numbers separated by commas")
    return [(p[0], p[1]) for p in pairs]


def scale_time(animation: Animation, factor: float) -> tuple[Animation, TimeWarpReport]:
    """Play `factor` times longer (2: half speed), rounded to whole frames at the same fps."""
    if not (math.isfinite(factor) and factor > 0):
        raise AnimationError(f"time scale {factor}: expected a positive factor")
    old = animation.frame_count
    if old == 1:
        raise AnimationError("time scale: the animation has a single frame; nothing to scale")
    new = frame_count_for(animation.duration_s * factor, animation.fps)
    if new < 2:
        raise AnimationError(f"time scale {factor}: the animation would last less than one frame")
    scale = (new - 1) / (old - 1)
    tracks = {n: replace(t, times_s=t.times_s * scale) for n, t in animation.dofs.items()}
    root = None if animation.root is None else replace(animation.root, times_s=animation.root.times_s * scale)
    out = replace(animation, dofs=tracks, root=root, frame_count=new)
    report = TimeWarpReport(
        old_frames=old, new_frames=new, old_duration_s=animation.duration_s, new_duration_s=out.duration_s,
        scale=scale, min_speed=1.0 / scale, max_speed=1.0 / scale,
    )  # fmt: skip
    return out, report


def _bake(animation: Animation, new_frames: int, old_times: Array) -> Animation:
    """Linear keys on every new frame with the old animation's values at `old_times`."""
    new_t = np.arange(new_frames) / animation.fps
    tracks = {
        n: Track(times_s=new_t, values_rad=t.sample(old_times), interpolation="linear")
        for n, t in animation.dofs.items()
    }
    root = None
    if animation.root is not None:
        pos, quat = animation.root.sample(old_times)
        root = RootTrack(
            times_s=new_t, positions_m=pos, quaternions_wxyz=quat, position_interpolation="linear",
            orientation_interpolation="slerp",
        )  # fmt: skip
    return replace(animation, dofs=tracks, root=root, frame_count=new_frames)


def warp_time(
    animation: Animation, points: Sequence[tuple[float, float]], *, curve: WarpCurve = "monotone-cubic"
) -> tuple[Animation, TimeWarpReport]:
    """Re-time through a warp curve `new time -> old time` given by `(new_s, old_s)` points."""
    if curve not in ("monotone-cubic", "linear"):
        raise AnimationError(f"warp curve {curve!r}: expected monotone-cubic or linear")
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise AnimationError(
            f"warp curve: expected at least two (new_s, old_s) points, got {np.asarray(points).tolist()}"
        )
    new_s, old_s = pts[:, 0], pts[:, 1]
    if new_s[0] != 0.0:
        raise AnimationError(f"warp curve: the first point's new time is {new_s[0]} s; it must be 0")
    if np.any(np.diff(new_s) <= 0):
        raise AnimationError(f"warp curve: new times {new_s.tolist()} must increase strictly")
    if np.any(np.diff(old_s) < 0):
        raise AnimationError(f"warp curve: old times {old_s.tolist()} must not decrease (time cannot run backwards)")
    end = animation.duration_s
    if old_s.min() < 0 or old_s.max() > end + 1e-9:
        raise AnimationError(f"warp curve: old times {old_s.tolist()} must lie within the animation, [0, {end:g}] s")
    new_frames = frame_count_for(new_s[-1], animation.fps)
    if new_frames < 2:
        raise AnimationError(f"warp curve: new duration {new_s[-1]} s is shorter than one frame at {animation.fps} fps")
    # Frame-exact: stretch the curve's new-time axis so its last point falls on the last frame.
    new_s = new_s * ((new_frames - 1) / animation.fps / new_s[-1])
    t = np.arange(new_frames) / animation.fps
    if curve == "linear":
        old_t = np.interp(t, new_s, old_s)
        slopes = np.diff(old_s) / np.diff(new_s)
    else:
        f = PchipInterpolator(new_s, old_s)
        old_t = f(t)
        slopes = f.derivative()(np.linspace(0, new_s[-1], 20 * new_frames))
    old_t = np.clip(np.maximum.accumulate(old_t), 0.0, end)  # rounding must never run time backwards
    out = _bake(animation, new_frames, old_t)
    report = TimeWarpReport(
        old_frames=animation.frame_count, new_frames=new_frames, old_duration_s=end, new_duration_s=out.duration_s,
        scale=out.duration_s / end if end > 0 else math.inf, min_speed=float(np.min(slopes)), max_speed=float(np.max(slopes)),
    )  # fmt: skip
    return out, report


def displacement_curve(points: Sequence[tuple[float, float]]) -> CubicHermiteSpline | None:
    """The C1 displacement through `(t_s, offset_rad)` points (None for one point: a constant).

    Tangents are Fritsch-Carlson (PCHIP) at interior points, zero at the ends, so the curve never
    overshoots the offsets given: a peak offset is the peak of the displacement.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1 or not np.all(np.isfinite(pts)):
        raise AnimationError(f"motion warp: expected (t_s, offset_rad) points, got {np.asarray(points).tolist()}")
    order = np.argsort(pts[:, 0])
    pts = pts[order]
    if np.any(np.diff(pts[:, 0]) <= 0):
        raise AnimationError(f"motion warp: two offsets at the same time in {pts[:, 0].tolist()}")
    if len(pts) == 1:
        return None
    t, v = pts[:, 0], pts[:, 1]
    h, slope = np.diff(t), np.diff(v) / np.diff(t)
    tangents = np.zeros_like(v)
    for k in range(1, len(v) - 1):
        if slope[k - 1] * slope[k] > 0:
            w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
            tangents[k] = (w1 + w2) / (w1 / slope[k - 1] + w2 / slope[k])
    return CubicHermiteSpline(t, v, tangents, extrapolate=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class MotionWarpReport:
    """The DOFs warped, the peak displacement, and the frames clamped to the model's limits per DOF."""

    dofs: tuple[str, ...]
    max_offset_rad: float
    clamped_frames: dict[str, int]


def motion_warp(
    animation: Animation,
    dofs: Sequence[str],
    points: Sequence[tuple[float, float]],
    *,
    model: Model | None = None,
) -> tuple[Animation, MotionWarpReport]:
    """Add the displacement curve through `points` to each DOF of `dofs` (see the module docstring)."""
    if not dofs:
        raise AnimationError("motion warp: no dofs given; name the dofs to displace")
    spline = displacement_curve(points)
    t = np.arange(animation.frame_count) / animation.fps
    pts = np.asarray(points, dtype=np.float64)
    if spline is None:
        offset = np.full(t.shape, pts[0, 1])
    else:
        offset = spline(np.clip(t, pts[:, 0].min(), pts[:, 0].max()))  # held constant beyond the end points
    tracks = dict(animation.dofs)
    clamped: dict[str, int] = {}
    for name in dofs:
        if model is not None and name not in model.dofs:
            names = ", ".join(model.dofs.names)
            raise AnimationError(f"motion warp: dof {name!r} is not in model {model.name!r}; dofs are {names}")
        old = tracks.get(name)
        if old is not None:
            base = old.sample(t)
        elif model is not None:  # no track: displace the model's rest value
            base = np.full(t.shape, model.dofs.dofs[model.dofs.index(name)].rest_rad)
        else:
            raise AnimationError(
                f"motion warp: the animation has no track {name!r} (give the model to warp its rest value)"
            )
        values = base + offset
        if model is not None:
            d = model.dofs.dofs[model.dofs.index(name)]
            clipped = np.clip(values, d.min_rad, d.max_rad)
            clamped[name] = int(np.sum(np.abs(clipped - values) > 1e-12))
            values = clipped
        tracks[name] = Track(times_s=t, values_rad=values, interpolation="linear")
    report = MotionWarpReport(dofs=tuple(dofs), max_offset_rad=float(np.max(np.abs(offset))), clamped_frames=clamped)
    return replace(animation, dofs=tracks), report
