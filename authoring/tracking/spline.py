"""The interpolating 3D spline of a feature over time (paper section 4.2, figure 3).

The user marks a feature in "a small set of interesting frames"; the spline gives its position at any
frame and passes exactly through every triangulated mark. Time (the frame number) is the parameter,
because the spline's job is position *as a function of time* for keyframing; that rules out the
centripetal Catmull-Rom, which re-parametrises by distance and so would no longer hit each mark at its
own frame.

Why PCHIP (scipy's piecewise cubic Hermite interpolating polynomial, Fritsch-Carlson), the default:

- **No overshoot between uneven marks.** Marks are sparse and unevenly spaced (dense around a grasp,
  sparse in the approach). Between two marks each coordinate stays between its values at those marks
  (monotone where the marks are), so a fingertip never travels past where it was seen, e.g. into the
  object it grasps. A C2 cubic spline must keep curvature continuous across a long gap next to a short
  one and swings far past the marks (on the test's grasp-like marks: 120 mm past a 60 mm range);
  modified Akima overshoots much less but still does (14 mm on the same marks).
- **Local.** Moving or adding one mark changes the curve only in the neighbouring intervals, so editing
  the approach does not disturb the grasp.
- **C1**: continuous velocity, enough for keyframing and the IK that follows.
- The price: velocity of a coordinate is set to zero at a mark where that coordinate has a local
  extremum (right when the user marks the extremal moment, e.g. peak aperture or contact, a little
  early or late otherwise), acceleration jumps at marks, and the shape depends on the world axes.

``makima`` (Akima 1970 with the 2019 modification; smoother, little overshoot), ``cubic`` (scipy's
not-a-knot C2 spline, smoothest for dense, evenly spaced marks) and ``linear`` are available where a
user prefers them. With one mark the position is constant; with two, every kind is the straight line.
Outside the marked range the position is held at the first or last mark and reported as extrapolated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import Akima1DInterpolator, CubicSpline, PchipInterpolator

from authoring.errors import TrackingError

__all__ = ["SPLINE_KINDS", "FeatureSpline", "SplineKind"]

Array = NDArray[np.float64]
SplineKind = Literal["makima", "pchip", "cubic", "linear"]
SPLINE_KINDS: tuple[SplineKind, ...] = ("pchip", "makima", "cubic", "linear")


@dataclass(frozen=True, slots=True, kw_only=True)
class FeatureSpline:
    """A spline through 3D points ``xyz`` (M, 3) metres at strictly increasing ``frames`` (M,)."""

    frames: Array
    xyz: Array
    kind: SplineKind = "pchip"

    def __post_init__(self) -> None:
        if self.kind not in SPLINE_KINDS:
            raise TrackingError(f"spline kind = {self.kind!r}: expected one of {', '.join(SPLINE_KINDS)}")
        frames = np.asarray(self.frames, dtype=float).reshape(-1)
        xyz = np.asarray(self.xyz, dtype=float)
        if len(frames) == 0 or xyz.shape != (len(frames), 3):
            raise TrackingError(
                f"spline: {len(frames)} frames and xyz of shape {xyz.shape}: expected at least one point, (M, 3)"
            )
        if not (np.all(np.isfinite(frames)) and np.all(np.isfinite(xyz))):
            raise TrackingError("spline: frames and xyz must be finite")
        if np.any(np.diff(frames) <= 0):
            raise TrackingError(f"spline: frames {frames.tolist()} must be strictly increasing")
        object.__setattr__(self, "frames", frames)
        object.__setattr__(self, "xyz", xyz)

    @property
    def first_frame(self) -> float:
        return float(self.frames[0])

    @property
    def last_frame(self) -> float:
        return float(self.frames[-1])

    def extrapolated(self, frames: ArrayLike) -> NDArray[np.bool_]:
        """Which of ``frames`` lie outside the marked range (their position is held)."""
        f = np.asarray(frames, dtype=float).reshape(-1)
        return np.asarray((f < self.first_frame) | (f > self.last_frame), dtype=bool)

    def __call__(self, frames: ArrayLike) -> Array:
        """Positions (K, 3) metres at ``frames`` (K,), which may be fractional."""
        f = np.clip(np.asarray(frames, dtype=float).reshape(-1), self.first_frame, self.last_frame)
        if not np.all(np.isfinite(f)):
            raise TrackingError("spline: sample frames must be finite")
        n = len(self.frames)
        if n == 1:
            return np.repeat(self.xyz, len(f), axis=0)
        if n == 2 or self.kind == "linear":
            return np.stack([np.interp(f, self.frames, self.xyz[:, k]) for k in range(3)], axis=1)
        if self.kind == "makima":
            spline = Akima1DInterpolator(self.frames, self.xyz, axis=0, method="makima")
        elif self.kind == "pchip":
            spline = PchipInterpolator(self.frames, self.xyz, axis=0)
        else:
            spline = CubicSpline(self.frames, self.xyz, axis=0)
        return np.asarray(spline(f), dtype=float)
