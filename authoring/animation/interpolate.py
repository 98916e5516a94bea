"""Keyframe interpolation: scalar/vector values (step, linear, Catmull-Rom, Kochanek-Bartels) and
orientations (step, slerp, squad), evaluated at any times.

Shapes: `times_s (K,)` strictly increasing key times, `values (K, C)` key values, `t (N,)` query times;
results `(N, C)`. Quaternions are `(K, 4)` `[w, x, y, z]`. Outside the keyed range every method holds
the first or last key. Every method passes through its keys.

Cubic methods are Hermite splines whose tangents are time derivatives built from the slopes of the two
adjacent key intervals, so unevenly spaced keys do not overshoot from a short interval next to a long one:
Kochanek-Bartels (tension, continuity, bias, each in [-1, 1]: one number for every key, or one per key,
`(K,)`) weights the incoming and outgoing slopes at each key as in Kochanek & Bartels (1984); Catmull-Rom is the case t = c = b = 0 (exactly Catmull-Rom for evenly
spaced keys). End tangents use the one adjacent slope.
Squad is Shoemake's (1987) spherical cubic through the keys (key spacing is not taken into account).
Rotations are scipy's (`Rotation`, `Slerp`); the Kochanek-Bartels tangents are written out here, as
scipy has no such spline.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from authoring.errors import AnimationError
from authoring.model.rotations import normalize_quaternion

__all__ = [
    "INTERPOLATIONS",
    "Interpolation",
    "ORIENTATION_INTERPOLATIONS",
    "OrientationInterpolation",
    "check_keys",
    "continuous_hemisphere",
    "interpolate",
    "interpolate_quaternions",
    "key_tangents",
    "per_key",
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


def per_key(value: ArrayLike, keys: int, what: str) -> Array:
    """A Kochanek-Bartels parameter as `(keys,)` values: one number broadcast to every key, or one
    value per key; AnimationError naming `what` unless each is a number in [-1, 1]."""
    try:
        x = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise AnimationError(f"{what} = {value!r}: expected a number or {keys} numbers, in [-1, 1]") from exc
    if x.ndim > 1 or (x.ndim == 1 and x.size != keys):
        raise AnimationError(f"{what}: {x.size} values for {keys} keys: expected one number, or one per key")
    bad = np.flatnonzero(~((x >= -1.0) & (x <= 1.0)).reshape(-1))  # NaN fails too
    if bad.size:
        where = "" if x.ndim == 0 else f" at key {int(bad[0])}"
        raise AnimationError(f"{what} = {x.reshape(-1)[bad[0]]}{where}: expected a value in [-1, 1]")
    return np.broadcast_to(x, (keys,)).copy()


def _tangents(
    times_s: Array, values: Array, tension: ArrayLike, continuity: ArrayLike, bias: ArrayLike
) -> tuple[Array, Array]:
    """Incoming and outgoing tangents (time derivatives) at every key, `(K, C)` each; the parameters
    are one number or `(K,)`, one per key."""
    slopes = np.diff(values, axis=0) / np.diff(times_s)[:, None]  # (K-1, C)
    before = np.concatenate([slopes[:1], slopes])  # slope of the interval ending at each key
    after = np.concatenate([slopes, slopes[-1:]])  # slope of the interval starting at each key
    k = times_s.size
    t, c, b = (per_key(x, k, f"kochanek-bartels {n}")[:, None] for n, x in
               (("tension", tension), ("continuity", continuity), ("bias", bias)))  # fmt: skip
    out = 0.5 * (1 - t) * ((1 + b) * (1 + c) * before + (1 - b) * (1 - c) * after)
    inc = 0.5 * (1 - t) * ((1 + b) * (1 - c) * before + (1 - b) * (1 + c) * after)
    return inc, out


def key_tangents(
    times_s: ArrayLike, values: ArrayLike, kind: Interpolation, *, tension: ArrayLike = 0.0,
    continuity: ArrayLike = 0.0, bias: ArrayLike = 0.0,
) -> tuple[Array, Array]:  # fmt: skip
    """The time derivative arriving at and leaving each key, `(K,)` each, as `interpolate` draws the
    curve: the cubic methods' Hermite tangents, the adjacent slopes for `linear`, zero for `step` (and
    for a single key). The parameters are one number or one per key, `(K,)`. The workbench's curve
    view draws them as the keys' handles."""
    ts = check_keys(times_s, "key tangents")
    v = np.asarray(values, dtype=np.float64).reshape(-1, 1)
    if ts.size == 1 or kind == "step":
        return np.zeros(ts.size), np.zeros(ts.size)
    if kind == "linear":
        slopes = np.diff(v[:, 0]) / np.diff(ts)
        return np.concatenate([slopes[:1], slopes]), np.concatenate([slopes, slopes[-1:]])
    if kind == "catmull-rom":
        tension = continuity = bias = 0.0
    inc, out = _tangents(ts, v, tension, continuity, bias)
    return inc[:, 0], out[:, 0]


MAX_KEY_TIME_S = 3600.0  # an animation lasts at most an hour (authoring.animation.tracks.MAX_DURATION_S)


def check_keys(times_s: ArrayLike, what: str) -> Array:
    """Key times as floats, or AnimationError unless finite and strictly increasing."""
    ts = np.asarray(times_s, dtype=np.float64)
    if ts.ndim != 1 or ts.size == 0 or not np.all(np.isfinite(ts)):
        raise AnimationError(f"{what}: key times must be a non-empty list of finite seconds, got {np.shape(ts)}")
    if np.any(np.abs(ts) > MAX_KEY_TIME_S):
        bad = float(ts[np.flatnonzero(np.abs(ts) > MAX_KEY_TIME_S)[0]])
        raise AnimationError(f"{what}: a key at {bad:g} s: expected key times within +-{MAX_KEY_TIME_S:g} s")
    if np.any(np.diff(ts) <= 0):
        i = int(np.flatnonzero(np.diff(ts) <= 0)[0])
        raise AnimationError(
            f"{what}: key times must increase strictly; key {i + 1} at {ts[i + 1]} s follows {ts[i]} s"
        )
    return ts


def interpolate(
    times_s: ArrayLike,
    values: ArrayLike,
    t: ArrayLike,
    kind: Interpolation = "catmull-rom",
    *,
    tension: ArrayLike = 0.0,
    continuity: ArrayLike = 0.0,
    bias: ArrayLike = 0.0,
) -> Array:
    """Values `(K, C)` keyed at `times_s` evaluated at `t` -> `(N, C)` (see the module docstring); the
    Kochanek-Bartels parameters are each one number or `(K,)`, one per key."""
    ts = check_keys(times_s, "interpolate")
    v = np.asarray(values, dtype=np.float64)
    v = v[:, None] if v.ndim == 1 else v
    q = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if v.shape[0] != ts.size:
        raise AnimationError(f"interpolate: {v.shape[0]} values for {ts.size} key times")
    if kind not in INTERPOLATIONS:
        raise AnimationError(f"interpolation {kind!r}: expected one of {', '.join(INTERPOLATIONS)}")
    for name, x in (("tension", tension), ("continuity", continuity), ("bias", bias)):
        per_key(x, ts.size, f"kochanek-bartels {name}")  # checked whatever the kind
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
    """Spherical linear interpolation of `(N, 4)` unit quaternions at `(N,)` parameters in [0, 1], along
    the shorter arc; the results keep `a`'s hemisphere."""
    qa = np.asarray(a, dtype=np.float64)
    ra, rb = _rotation(qa), _rotation(b)
    step = (ra.inv() * rb).as_rotvec() * np.asarray(s, dtype=np.float64)[:, None]  # as_rotvec: the shorter arc
    return _hemisphere_of(qa, (ra * Rotation.from_rotvec(step)).as_quat(scalar_first=True))


def _rotation(q: ArrayLike) -> Rotation:
    return Rotation.from_quat(normalize_quaternion(np.asarray(q, dtype=np.float64).reshape(-1, 4)), scalar_first=True)


def _hemisphere_of(reference: Array, q: Array) -> Array:
    """`q` `(N, 4)`, each sign flipped where needed to lie within 90 degrees of its `reference`."""
    return np.asarray(np.where(np.sum(q * reference, axis=-1, keepdims=True) < 0, -q, q), dtype=np.float64)


def interpolate_quaternions(
    times_s: ArrayLike, quaternions: ArrayLike, t: ArrayLike, kind: OrientationInterpolation = "slerp"
) -> Array:
    """Unit quaternions `(K, 4)` keyed at `times_s` evaluated at `t` -> `(N, 4)`."""
    ts = check_keys(times_s, "interpolate orientation")
    q = continuous_hemisphere(quaternions)
    if q.shape[0] != ts.size:
        raise AnimationError(f"interpolate orientation: {q.shape[0]} quaternions for {ts.size} key times")
    if kind not in ORIENTATION_INTERPOLATIONS:
        raise AnimationError(
            f"orientation interpolation {kind!r}: expected one of {', '.join(ORIENTATION_INTERPOLATIONS)}"
        )
    tq = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if ts.size == 1 or kind == "step":
        return q[_held_key(ts, tq)]
    k, s = _segments(ts, tq)
    if kind == "slerp":
        held = np.clip(tq, ts[0], ts[-1])  # outside the keys: the first or last key
        return _hemisphere_of(q[k], Slerp(ts, _rotation(q))(held).as_quat(scalar_first=True))
    # Shoemake's inner control points s_i = q_i exp(-(log(q_i^-1 q_i+1) + log(q_i^-1 q_i-1)) / 4); a
    # quaternion's log is half its rotation vector, and the keys are in one hemisphere (see above).
    rotations = _rotation(q)
    inverse = rotations.inv()
    keys = np.arange(q.shape[0])
    before, after = rotations[np.maximum(keys - 1, 0)], rotations[np.minimum(keys + 1, keys[-1])]
    turn = (inverse * after).as_rotvec() + (inverse * before).as_rotvec()
    ctrl = _hemisphere_of(q, (rotations * Rotation.from_rotvec(-0.25 * turn)).as_quat(scalar_first=True))
    ctrl[0], ctrl[-1] = q[0], q[-1]
    return slerp(slerp(q[k], q[k + 1], s), slerp(ctrl[k], ctrl[k + 1], s), 2.0 * s * (1.0 - s))
