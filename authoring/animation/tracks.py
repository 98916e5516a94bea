"""Key-framed animation data: one track per DOF, a root track, and the animation's frame timeline.

An `Animation` is meant for one model (`model`, its name, is provenance only: tracks are matched to
DOFs by name, so the same animation drives any model with those DOF names). Its timeline is
`frame_count` frames at `fps`: frame i is shown at `t = i / fps`, so the animation lasts
`duration_s = (frame_count - 1) / fps` from its first to its last frame. Key times are seconds on that
timeline (they may fall between frames). DOF values are radians; the root is a position in metres and
a unit quaternion `[w, x, y, z]` (world_from_model). A DOF without a track holds its rest value; no
root track means the identity root pose.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.animation.interpolate import (
    INTERPOLATIONS,
    ORIENTATION_INTERPOLATIONS,
    Interpolation,
    OrientationInterpolation,
    check_keys,
    continuous_hemisphere,
    interpolate,
    interpolate_quaternions,
    per_key,
)
from authoring.errors import AnimationError
from authoring.model.model import Model
from authoring.model.rotations import normalize_quaternion

__all__ = [
    "MAX_DURATION_S",
    "MAX_FPS",
    "MAX_FRAMES",
    "Animation",
    "PoseSamples",
    "RootTrack",
    "TCB",
    "TCBParameter",
    "Track",
    "frame_count_for",
]

Array = NDArray[np.float64]


def _check_kind(kind: str, allowed: tuple[str, ...], what: str) -> None:
    if kind not in allowed:
        raise AnimationError(f"{what} interpolation {kind!r}: expected one of {', '.join(allowed)}")


TCBParameter = Literal["tension", "continuity", "bias"]
TCB: tuple[TCBParameter, ...] = ("tension", "continuity", "bias")  # a DOF track's Kochanek-Bartels parameters
_SAME_S = 1e-6  # two key times this close are one key


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Track:
    """Keys of one DOF: `(K,)` times in seconds, `(K,)` values in radians, and how to interpolate.

    `tension`, `continuity` and `bias` (each in [-1, 1]; only `kochanek-bartels` uses them) are each
    one number for every key or `(K,)`, one per key; a track keeps a number where all its keys agree
    (so `Track(..., tension=[0.5, 0.5])` has `tension == 0.5`) and a read-only array otherwise.
    The key operations (`with_key`, `take`, `retimed`) keep each key's values with it.
    """

    times_s: Array
    values_rad: Array
    interpolation: Interpolation = "catmull-rom"
    tension: float | Array = 0.0
    continuity: float | Array = 0.0
    bias: float | Array = 0.0

    def __post_init__(self) -> None:
        ts = check_keys(self.times_s, "dof track")
        v = np.asarray(self.values_rad, dtype=np.float64).reshape(-1)
        if v.shape != ts.shape or not np.all(np.isfinite(v)):
            raise AnimationError(f"dof track: expected {ts.size} finite values in radians, got {v.size}")
        _check_kind(self.interpolation, INTERPOLATIONS, "dof track")
        for name in TCB:
            keys = per_key(getattr(self, name), ts.size, f"dof track {name}")
            keys.flags.writeable = False
            object.__setattr__(self, name, float(keys[0]) if np.all(keys == keys[0]) else keys)
        object.__setattr__(self, "times_s", ts)
        object.__setattr__(self, "values_rad", v)

    def per_key(self, name: TCBParameter) -> Array:
        """`name` (one of `TCB`) at every key, `(K,)`."""
        return per_key(getattr(self, name), self.times_s.size, name)

    def key_tcb(self, index: int) -> tuple[float, float, float]:
        """Tension, continuity and bias of key `index`."""
        t, c, b = (float(self.per_key(n)[index]) for n in TCB)
        return t, c, b

    def sample(self, t: ArrayLike) -> Array:
        """Values in radians at times `t` -> `(N,)`."""
        return interpolate(
            self.times_s, self.values_rad, t, self.interpolation,
            tension=self.tension, continuity=self.continuity, bias=self.bias,
        )[:, 0]  # fmt: skip

    def with_key(self, t_s: float, value_rad: float, tcb: tuple[float, ...] | None = None) -> Track:
        """This track with a key at `t_s` (replacing a key within 1 us of it), of tension, continuity
        and bias `tcb`; without `tcb`, a replaced key keeps its own, and a new key gets the mean of its
        two neighbours' (of its one neighbour's at either end), so a track whose keys agree still does."""
        keep = np.abs(self.times_s - t_s) > _SAME_S
        new = self.new_key_tcb(t_s) if tcb is None else tcb
        return self._from_keys(np.append(self.times_s[keep], t_s), np.append(self.values_rad[keep], value_rad),
                               np.vstack([self._tcb()[keep], np.asarray(new, dtype=np.float64).reshape(1, 3)]))  # fmt: skip

    def new_key_tcb(self, t_s: float) -> tuple[float, float, float]:
        """The tension, continuity and bias `with_key` gives a key at `t_s` given none: those of the key
        it replaces, else the mean of its neighbours'."""
        hit = np.flatnonzero(np.abs(self.times_s - t_s) <= _SAME_S)
        if hit.size:
            return self.key_tcb(int(hit[0]))
        after = int(np.searchsorted(self.times_s, t_s))
        beside = [i for i in (after - 1, after) if 0 <= i < self.times_s.size]
        t, c, b = (float(x) for x in self._tcb()[beside].mean(axis=0))
        return t, c, b

    def take(self, index: ArrayLike) -> Track:
        """The keys at `index` (integers, or a `(K,)` mask) alone, each with its tension, continuity and bias."""
        i = np.arange(self.times_s.size)[np.asarray(index)]
        return self._from_keys(self.times_s[i], self.values_rad[i], self._tcb()[i])

    def retimed(self, times_s: ArrayLike) -> Track:
        """The same keys at new times `(K,)` (key i to `times_s[i]`), reordered by time with their values,
        tension, continuity and bias."""
        ts = np.asarray(times_s, dtype=np.float64).reshape(-1)
        if ts.shape != self.times_s.shape:
            raise AnimationError(f"dof track: {ts.size} new key times for {self.times_s.size} keys")
        return self._from_keys(ts, self.values_rad, self._tcb())

    def _tcb(self) -> Array:
        """Tension, continuity and bias at every key, `(K, 3)` (columns in `TCB` order)."""
        return np.stack([self.per_key(n) for n in TCB], axis=1)

    def _from_keys(self, times_s: Array, values_rad: Array, tcb: Array) -> Track:
        """This track's interpolation over keys `(K,)`, `(K,)`, `(K, 3)`, sorted by time."""
        order = np.argsort(times_s, kind="stable")
        t = tcb[order]
        return replace(self, times_s=times_s[order], values_rad=values_rad[order], tension=t[:, 0],
                       continuity=t[:, 1], bias=t[:, 2])  # fmt: skip


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class RootTrack:
    """Keys of the root pose: `(K,)` seconds, `(K, 3)` metres, `(K, 4)` quaternions `[w, x, y, z]`."""

    times_s: Array
    positions_m: Array
    quaternions_wxyz: Array
    position_interpolation: Interpolation = "catmull-rom"
    orientation_interpolation: OrientationInterpolation = "squad"

    def __post_init__(self) -> None:
        ts = check_keys(self.times_s, "root track")
        p = np.asarray(self.positions_m, dtype=np.float64).reshape(-1, 3)
        q = np.asarray(self.quaternions_wxyz, dtype=np.float64).reshape(-1, 4)
        if len(p) != ts.size or len(q) != ts.size or not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise AnimationError(
                f"root track: expected {ts.size} finite positions and quaternions, got {len(p)} and {len(q)}"
            )
        if np.any(np.linalg.norm(q, axis=1) < 1e-9):
            raise AnimationError("root track: a quaternion is zero; expected unit quaternions [w, x, y, z]")
        _check_kind(self.position_interpolation, INTERPOLATIONS, "root position")
        _check_kind(self.orientation_interpolation, ORIENTATION_INTERPOLATIONS, "root orientation")
        object.__setattr__(self, "times_s", ts)
        object.__setattr__(self, "positions_m", p)
        object.__setattr__(self, "quaternions_wxyz", continuous_hemisphere(q))

    def sample(self, t: ArrayLike) -> tuple[Array, Array]:
        """Positions `(N, 3)` and unit quaternions `(N, 4)` at times `t`."""
        pos = interpolate(self.times_s, self.positions_m, t, self.position_interpolation)
        return pos, interpolate_quaternions(self.times_s, self.quaternions_wxyz, t, self.orientation_interpolation)

    def with_key(self, t_s: float, position_m: ArrayLike, quaternion_wxyz: ArrayLike) -> RootTrack:
        keep = np.abs(self.times_s - t_s) > 1e-6
        times = np.append(self.times_s[keep], t_s)
        pos = np.concatenate([self.positions_m[keep], np.asarray(position_m, dtype=np.float64).reshape(1, 3)])
        quat = np.concatenate([self.quaternions_wxyz[keep], normalize_quaternion(quaternion_wxyz).reshape(1, 4)])
        order = np.argsort(times)
        return replace(self, times_s=times[order], positions_m=pos[order], quaternions_wxyz=quat[order])


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PoseSamples:
    """An animation sampled for a model: `(N,)` times, `(N, 3)`, `(N, 4)` root, `(N, D)` DOFs."""

    times_s: Array
    positions_m: Array
    quaternions_wxyz: Array
    dofs_rad: Array


MAX_FPS = 1000.0  # an animation's frame rate at most
MAX_DURATION_S = 3600.0  # first to last frame: an hour (a stimulus lasts seconds, a tracked recording minutes)
MAX_FRAMES = 1_000_000  # frames of one animation


def frame_count_for(duration_s: float, fps: float) -> int:
    """Frames needed to show `duration_s` (first to last frame) at `fps`, rounding to the nearest frame."""
    return int(round(duration_s * fps)) + 1


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Animation:
    """DOF tracks by name, an optional root track and the timeline (see the module docstring)."""

    model: str
    fps: float
    frame_count: int
    dofs: Mapping[str, Track] = field(default_factory=dict)
    root: RootTrack | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fps) and 0 < self.fps <= MAX_FPS):
            raise AnimationError(f"animation fps = {self.fps}: expected a frame rate > 0 and <= {MAX_FPS:g}")
        if isinstance(self.frame_count, bool) or not isinstance(self.frame_count, int) or self.frame_count < 1:
            raise AnimationError(f"animation frame_count = {self.frame_count!r}: expected an integer >= 1")
        if self.frame_count > MAX_FRAMES or (self.frame_count - 1) / self.fps > MAX_DURATION_S:
            raise AnimationError(
                f"animation of {self.frame_count} frames at {self.fps:g} fps: expected at most {MAX_FRAMES} frames "
                f"and {MAX_DURATION_S:g} s (a key far in time makes the timeline that long)"
            )
        object.__setattr__(self, "dofs", dict(self.dofs))

    @property
    def duration_s(self) -> float:
        return (self.frame_count - 1) / self.fps

    def frame_times(self, fps: float | None = None) -> Array:
        """Times of the frames at `fps` (default the animation's) from 0 to `duration_s` inclusive."""
        rate = self.fps if fps is None else float(fps)
        if not (math.isfinite(rate) and rate > 0):
            raise AnimationError(f"sampling fps = {fps}: expected a positive frame rate")
        if rate == self.fps:
            return np.arange(self.frame_count) / rate
        return np.arange(int(math.floor(self.duration_s * rate + 1e-9)) + 1) / rate

    def sample(self, model: Model, t: ArrayLike, *, clamp: bool = True) -> PoseSamples:
        """Poses of `model` at times `t`: tracks by DOF name (rest without one), clamped to its limits."""
        ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
        dofs = np.repeat(model.dofs.rest()[None], ts.size, axis=0)
        for j, name in enumerate(model.dofs.names):
            track = self.dofs.get(name)
            if track is not None:
                dofs[:, j] = track.sample(ts)
        if clamp:
            lo, hi = model.dofs.limits()
            dofs = np.clip(dofs, lo, hi)
        if self.root is None:
            pos, quat = np.zeros((ts.size, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (ts.size, 1))
        else:
            pos, quat = self.root.sample(ts)
        return PoseSamples(times_s=ts, positions_m=pos, quaternions_wxyz=quat, dofs_rad=dofs)

    def frames(self, model: Model, fps: float | None = None) -> PoseSamples:
        """`sample` at every frame (of `fps` if given)."""
        return self.sample(model, self.frame_times(fps))

    def with_key(
        self,
        model: Model,
        t_s: float,
        dofs_rad: ArrayLike,
        *,
        root: tuple[ArrayLike, ArrayLike] | None = None,
        interpolation: Interpolation = "catmull-rom",
    ) -> Animation:
        """This animation with a key of every DOF of `model` (and of the root, if given) at `t_s`.

        New tracks get `interpolation`; the timeline grows to cover `t_s` if needed.
        """
        if not (math.isfinite(t_s) and t_s >= 0):
            raise AnimationError(f"key time {t_s} s: expected a finite time >= 0")
        values = np.asarray(dofs_rad, dtype=np.float64)
        if values.shape != (len(model.dofs),):
            raise AnimationError(f"key at {t_s} s: expected {len(model.dofs)} dof values, got shape {values.shape}")
        tracks = dict(self.dofs)
        for name, v in zip(model.dofs.names, values, strict=True):
            old = tracks.get(name)
            tracks[name] = (
                Track(times_s=np.array([t_s]), values_rad=np.array([v]), interpolation=interpolation)
                if old is None
                else old.with_key(t_s, float(v))
            )
        new_root = self.root
        if root is not None:
            pos, quat = root
            if new_root is None:
                new_root = RootTrack(
                    times_s=np.array([t_s]), positions_m=np.asarray(pos), quaternions_wxyz=np.asarray(quat)
                )
            else:
                new_root = new_root.with_key(t_s, pos, quat)
        frames = max(self.frame_count, int(math.ceil(t_s * self.fps - 1e-9)) + 1)
        return replace(self, dofs=tracks, root=new_root, frame_count=frames)
