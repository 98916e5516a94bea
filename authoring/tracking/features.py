"""Tracked features: marks -> 3D points at frames marked in both eyes -> a sampled 3D trajectory.

`feature_points` triangulates every frame where a feature is marked (and trusted) in both eyes;
`sample_trajectory` runs the feature's spline (`authoring.tracking.spline`) through those points and
samples it at any frames, reprojecting each sample into both views so it can be drawn over the movie.
Shapes: frames (K,), metres (K, 3), pixels (K, 2) per eye.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import TrackingError
from authoring.geometry.camera import Camera
from authoring.geometry.triangulation import triangulate
from authoring.tracking.marks import MarkSet
from authoring.tracking.spline import FeatureSpline, SplineKind

__all__ = ["FeaturePoints", "Trajectory", "feature_points", "sample_trajectory"]

Array = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class FeaturePoints:
    """A feature's triangulated marks: ``frames`` (M,), ``xyz`` (M, 3) metres, ``reprojection_px`` (M, 2)."""

    feature: str
    frames: NDArray[np.int64]
    xyz: Array
    reprojection_px: Array


@dataclass(frozen=True, slots=True, kw_only=True)
class Trajectory:
    """A feature sampled at ``frames`` (K,): ``xyz`` (K, 3) metres, its projections ``uv_left`` and
    ``uv_right`` (K, 2) pixels, ``extrapolated`` (K,) outside the marked range, ``is_mark`` (K,) at a
    triangulated mark."""

    feature: str
    spline: SplineKind
    frames: Array
    xyz: Array
    uv_left: Array
    uv_right: Array
    extrapolated: NDArray[np.bool_]
    is_mark: NDArray[np.bool_]


def feature_points(
    marks: MarkSet, feature: str, left: Camera, right: Camera, *, include_untrusted: bool = False
) -> FeaturePoints:
    """Triangulate ``feature`` at every frame it is marked in both eyes (trusted marks only, by default)."""
    own = [m for m in marks.of(feature) if include_untrusted or m.trusted]
    if not own:
        raise TrackingError(f"feature {feature!r}: no {'' if include_untrusted else 'trusted '}marks")
    by_frame: dict[int, dict[str, tuple[float, float]]] = {}
    for m in own:
        by_frame.setdefault(m.frame, {})[m.eye] = m.uv
    frames = np.array(sorted(f for f, eyes in by_frame.items() if len(eyes) == 2), dtype=np.int64)
    if frames.size == 0:
        raise TrackingError(
            f"feature {feature!r}: marked at frames {sorted(by_frame)} but never in both eyes of one frame: a 3D "
            "point needs the feature marked in the left and the right view of the same frame"
        )
    uv_l = np.array([by_frame[int(f)]["left"] for f in frames])
    uv_r = np.array([by_frame[int(f)]["right"] for f in frames])
    result = triangulate(left, right, uv_l, uv_r)
    behind = np.flatnonzero(~result.in_front)
    if behind.size:
        raise TrackingError(
            f"feature {feature!r} frame {int(frames[behind[0]])}: the marks triangulate behind a camera: check "
            "that left and right marks are the same point and the cameras are not swapped"
        )
    return FeaturePoints(feature=feature, frames=frames, xyz=result.xyz, reprojection_px=result.reprojection_px)


def sample_trajectory(
    points: FeaturePoints, frames: ArrayLike, left: Camera, right: Camera, *, spline: SplineKind = "pchip"
) -> Trajectory:
    """The feature's spline sampled at ``frames`` (K,) and reprojected into both views."""
    f = np.asarray(frames, dtype=float).reshape(-1)
    if f.size == 0 or not np.all(np.isfinite(f)):
        raise TrackingError(f"sampling feature {points.feature!r}: expected one or more finite frames")
    curve = FeatureSpline(frames=points.frames.astype(float), xyz=points.xyz, kind=spline)
    xyz = curve(f)
    return Trajectory(
        feature=points.feature,
        spline=spline,
        frames=f,
        xyz=xyz,
        uv_left=left.project(xyz),
        uv_right=right.project(xyz),
        extrapolated=curve.extrapolated(f),
        is_mark=np.isin(f, points.frames.astype(float)),
    )
