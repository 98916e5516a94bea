"""Keyframe interpolation: scalar/vector values (step, linear, Catmull-Rom, Kochanek-Bartels) and
orientations (step, slerp, squad), evaluated at any times.

Shapes: `times_s (K,)` strictly increasing key times, `values (K, C)` key values, `t (N,)` query times;
results `(N, C)`. Quaternions are `(K, 4)` `[w, x, y, z]`. Outside the keyed range every method holds
the first or last key. Every method passes through its keys.

Cubic methods are Hermite splines whose tangents are time derivatives built from the slopes of the two
adjacent key intervals, so unevenly spaced keys do not overshoot from a short interval next to a long one:
Kochanek-Bartels (tension, continuity, bias, each in [-1, 1]) weights the incoming and outgoing slopes
as in Kochanek & Bartels (1984); Catmull-Rom is the case t = c = b = 0 (exactly Catmull-Rom for evenly
spaced keys). End tangents use the one adjacent slope.
Squad is Shoemake's (1987) spherical cubic through the keys (key spacing is not taken into account).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import AnimationError
from authoring.model.rotations import normalize_quaternion, quaternion_multiply

__all__ = [
    "INTERPOLATIONS",
    "Interpolation",
    "ORIENTATION_INTERPOLATIONS",
    "OrientationInterpolation",
    "check_keys",
    "continuous_hemisphere",
    "interpolate",
    "interpolate_quaternions",
    "slerp",
]

Array = NDArray[np.float64]
Interpolation = Literal["step", "linear", "catmull-rom", "kochanek-bartels"]
OrientationInterpolation = Literal["step", "slerp", "squad"]
INTERPOLATIONS: tuple[Interpolation, ...] = ("step", "linear", "catmull-rom", "kochanek-bartels")
ORIENTATION_INTERPOLATIONS: tuple[OrientationInterpolation, ...] = ("step", "slerp", "squad")


def _held_key(times_s: Array, t: Array) -> NDArray[np.intp]:
    """Index of the last key at or before each query time (the first key before the keys)."""
    return np.clip(np.searchsorted(times_s, t, side="right") - 1, 0, times_s.size - 1)


def _segments(times_s: Array, t: Array) -> tuple[NDArray[np.intp], Array]:
    """Segment index `k` (keys k, k+1) and local parameter in [0, 1] of each query time."""
    tc = np.clip(t, times_s[0], times_s[-1])
    k = np.clip(np.searchsorted(times_s, tc, side="right") - 1, 0, len(times_s) - 2)
    h = times_s[k + 1] - times_s[k]
    return k, (tc - times_s[k]) / h


def _tangents(times_s: Array, values: Array, tension: float, continuity: float, bias: float) -> tuple[Array, Array]:
    """Incoming and outgoing tangents (time derivatives) at every key, `(K, C)` each."""
    slopes = np.diff(values, axis=0) / np.diff(times_s)[:, None]  # (K-1, C)
    before = np.concatenate([slopes[:1], slopes])  # slope of the interval ending at each key
    after = np.concatenate([slopes, slopes[-1:]])  # slope of the interval starting at each key
    t, c, b = tension, continuity, bias
    out = 0.5 * (1 - t) * ((1 + b) * (1 + c) * before + (1 - b) * (1 - c) * after)
    inc = 0.5 * (1 - t) * ((1 + b) * (1 - c) * before + (1 - b) * (1 + c) * after)
    return inc, out


def check_keys(times_s: ArrayLike, what: str) -> Array:
    """Key times as floats, or AnimationError unless finite and strictly increasing."""
    ts = np.asarray(times_s, dtype=np.float64)
    if ts.ndim != 1 or ts.size == 0 or not np.all(np.isfinite(ts)):
        raise AnimationError(f"{what}: key times must be a non-empty list of finite seconds, got {np.shape(ts)}")
    if np.any(np.diff(ts) <= 0):
        i = int(np.flatnonzero(np.diff(ts) <= 0)[0])
        raise AnimationError(f"{what}: key times must increase strictly; key {i + 1} at {ts[i + 1]} s follows {ts[i]} s")
    return ts


def interpolate(
    times_s: ArrayLike,
    values: ArrayLike,
    t: ArrayLike,
    kind: Interpolation = "catmull-rom",
    *,
    tension: float = 0.0,
    continuity: float = 0.0,
    bias: float = 0.0,
) -> Array:
    """Values `(K, C)` keyed at `times_s` evaluated at `t` -> `(N, C)` (see the module docstring)."""
    ts = check_keys(times_s, "interpolate")
    v = np.asarray(values, dtype=np.float64)
    v = v[:, None] if v.ndim == 1 else v
    q = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if v.shape[0] != ts.size:
        raise AnimationError(f"interpolate: {v.shape[0]} values for {ts.size} key times")
    if kind not in INTERPOLATIONS:
        raise AnimationError(f"interpolation {kind!r}: expected one of {', '.join(INTERPOLATIONS)}")
    for name, x in (("tension", tension), ("continuity", continuity), ("bias", bias)):
        if not -1.0 <= x <= 1.0:
            raise AnimationError(f"kochanek-bartels {name} = {x}: expected a value in [-1, 1]")
    if ts.size == 1 or kind == "step":
        return v[_held_key(ts, q)]
    k, s = _segments(ts, q)
    if kind == "linear":
        return v[k] + s[:, None] * (v[k + 1] - v[k])
    if kind == "catmull-rom":
        tension = continuity = bias = 0.0
    inc, out = _tangents(ts, v, tension, continuity, bias)
    h = (ts[k + 1] - ts[k])[:, None]
    s = s[:, None]
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * v[k]
        + (s3 - 2 * s2 + s) * h * out[k]
        + (-2 * s3 + 3 * s2) * v[k + 1]
        + (s3 - s2) * h * inc[k + 1]
    )


def continuous_hemisphere(quaternions: ArrayLike) -> Array:
    """Unit quaternions with signs flipped so that each is within 90 degrees of the previous one."""
    q = normalize_quaternion(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4))
    for i in range(1, len(q)):
        if q[i] @ q[i - 1] < 0:
            q[i] = -q[i]
    return q


def slerp(a: ArrayLike, b: ArrayLike, s: ArrayLike) -> Array:
    """Spherical linear interpolation of `(N, 4)` unit quaternions at `(N,)` parameters in [0, 1]."""
    qa, qb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    u = np.asarray(s, dtype=np.float64)[:, None]
    dot = np.sum(qa * qb, axis=-1, keepdims=True)
    qb = np.where(dot < 0, -qb, qb)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    near = sin < 1e-9
    safe = np.where(near, 1.0, sin)
    wa = np.where(near, 1.0 - u, np.sin((1.0 - u) * theta) / safe)
    wb = np.where(near, u, np.sin(u * theta) / safe)
    return normalize_quaternion(wa * qa + wb * qb)


def _log(q: Array) -> Array:
    """Logarithm of unit quaternions: `(N, 3)` rotation half-angle vectors."""
    v = q[:, 1:]
    n = np.linalg.norm(v, axis=1, keepdims=True)
    angle = np.arctan2(n, q[:, :1])
    return np.where(n > 1e-12, v / np.where(n > 1e-12, n, 1.0) * angle, v)


def _exp(v: Array) -> Array:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    scale = np.where(n > 1e-12, np.sin(n) / np.where(n > 1e-12, n, 1.0), 1.0)
    return np.asarray(np.concatenate([np.cos(n), v * scale], axis=1), dtype=np.float64)


def _conj(q: Array) -> Array:
    return np.asarray(q * np.array([1.0, -1.0, -1.0, -1.0]), dtype=np.float64)


def interpolate_quaternions(
    times_s: ArrayLike, quaternions: ArrayLike, t: ArrayLike, kind: OrientationInterpolation = "slerp"
) -> Array:
    """Unit quaternions `(K, 4)` keyed at `times_s` evaluated at `t` -> `(N, 4)`."""
    ts = check_keys(times_s, "interpolate orientation")
    q = continuous_hemisphere(quaternions)
    if q.shape[0] != ts.size:
        raise AnimationError(f"interpolate orientation: {q.shape[0]} quaternions for {ts.size} key times")
    if kind not in ORIENTATION_INTERPOLATIONS:
        raise AnimationError(f"orientation interpolation {kind!r}: expected one of {', '.join(ORIENTATION_INTERPOLATIONS)}")
    tq = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if ts.size == 1 or kind == "step":
        return q[_held_key(ts, tq)]
    k, s = _segments(ts, tq)
    if kind == "slerp":
        return slerp(q[k], q[k + 1], s)
    # Shoemake's inner control points s_i = q_i exp(-(log(q_i^-1 q_i+1) + log(q_i^-1 q_i-1)) / 4).
    prev = np.concatenate([q[:1], q[:-1]])
    nxt = np.concatenate([q[1:], q[-1:]])
    inv = _conj(q)
    ctrl = quaternion_multiply(q, _exp(-0.25 * (_log(quaternion_multiply(inv, nxt)) + _log(quaternion_multiply(inv, prev)))))
    ctrl[0], ctrl[-1] = q[0], q[-1]
    return slerp(slerp(q[k], q[k + 1], s), slerp(ctrl[k], ctrl[k + 1], s), 2.0 * s * (1.0 - s))
