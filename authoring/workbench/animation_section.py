"""The project's animation section: key-framed tracks of one model, and tips snapped to features.

`authoring.project` keeps ``animation`` opaque; the workbench and `authoring keyframes` give it this shape:

    "animation": {"model": "hand-right",
                  "keys": {mirrorstim.animation JSON, see authoring.animation.io} | null,
                  "snaps": {"r_index_distal_tip": "index_tip"},
                  "locks": ["r_wrist_pivot"], "ik": {"prior_weight": 1.0, "length_m": 0.01},
                  "fit": {the hand fit's plate and per-frame residuals, see authoring.workbench.fit_record}}

``model`` is what the keys pose (a built-in name or a model file, relative to the project's folder);
``snaps`` ties model tips to tracked features, whose 3D splines give the IK goals of every frame;
``locks`` are DOFs the IK keeps as they are, ``ik`` the IK cost's prior weight and reference length
(`authoring.ik.cost.CostParams`; the defaults where absent); ``fit`` what the workbench's hand fit
left (`authoring.workbench.fit_record`).
Keys are set at frames of the source movie: frame k is at ``k / fps`` on the animation's timeline.

Key edits (`set_key`, `key_channel`, `delete_key`, `move_key`, `interpolate`) are pure functions of an
`Animation`: a key of every DOF (and the root) at a time, or of one DOF (or the root) alone; deleted
or moved per DOF, per root, or all at once; a DOF track's interpolation and its tension, continuity
and bias (Kochanek-Bartels). A key keeps its own tension, continuity and bias when it moves or
others are deleted (`authoring.animation.tracks.Track`: a new key gets its neighbours' mean).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from authoring.animation.interpolate import Interpolation
from authoring.animation.io import animation_from_json, animation_to_json
from authoring.animation.tracks import Animation, RootTrack, Track
from authoring.errors import AnimationError, AuthoringError, ProjectError
from authoring.model.model import Model
from authoring.project import Project
from authoring.workbench.fit_record import FitRecord, record_from_json, record_to_json

__all__ = [
    "IK_PARAMS",
    "ROOT",
    "AnimationSection",
    "delete_key",
    "interpolate",
    "key_channel",
    "key_times",
    "move_key",
    "section_of",
    "set_key",
    "with_section",
]

ROOT = "root"  # the name of the root track wherever a DOF name is expected
_SECTION_KEYS = {"model", "keys", "snaps", "locks", "ik", "fit"}
IK_PARAMS = ("prior_weight", "length_m")  # the IK cost's parameters a project may set
_SAME_S = 1e-6  # two key times this close are one key (as Track.with_key)


@dataclass(frozen=True, slots=True, kw_only=True)
class AnimationSection:
    """What the project's ``animation`` object holds (see the module docstring)."""

    model: str | None = None
    animation: Animation | None = None
    snaps: Mapping[str, str] = field(default_factory=dict)
    locks: tuple[str, ...] = ()
    ik: Mapping[str, float] = field(default_factory=dict)
    fit: FitRecord | None = None


def _ik(obj: Any, where: str) -> dict[str, float]:
    ok = isinstance(obj, dict) and set(obj) <= set(IK_PARAMS)
    if not ok or not all(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0 for v in obj.values()):
        raise ProjectError(f"{where} animation: ik = {obj!r}: expected {{{', '.join(IK_PARAMS)}}}, numbers >= 0")
    return {k: float(v) for k, v in obj.items()}


def section_of(project: Project, where: str = "project") -> AnimationSection:
    """The project's animation section, checked; ProjectError naming the key that is wrong."""
    obj: Any = dict(project.animation)
    if not obj:
        return AnimationSection()
    unknown = sorted(set(obj) - _SECTION_KEYS)
    if unknown:
        raise ProjectError(
            f"{where} animation: unknown key {unknown[0]!r}: expected {', '.join(sorted(_SECTION_KEYS))}"
        )
    model = obj.get("model")
    if model is not None and not isinstance(model, str):
        raise ProjectError(f"{where} animation: model = {model!r}: expected a model name or file")
    snaps = obj.get("snaps", {})
    if not isinstance(snaps, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in snaps.items()):
        raise ProjectError(f"{where} animation: snaps = {snaps!r}: expected an object of tip name -> feature name")
    animation = None
    if obj.get("keys") is not None:
        try:
            animation = animation_from_json(obj["keys"], where=f"{where} animation keys")
        except AuthoringError as exc:
            raise ProjectError(str(exc)) from exc
    locks = obj.get("locks", [])
    if not isinstance(locks, list) or not all(isinstance(n, str) for n in locks):
        raise ProjectError(f"{where} animation: locks = {locks!r}: expected a list of DOF names")
    return AnimationSection(model=model, animation=animation, snaps=dict(snaps), locks=tuple(locks),
                            ik=_ik(obj.get("ik", {}), where),
                            fit=None if obj.get("fit") is None else record_from_json(obj["fit"], where))  # fmt: skip


def with_section(project: Project, section: AnimationSection) -> Project:
    """The project with this animation section (an empty section clears it)."""
    obj: dict[str, Any] = {}
    if section.model is not None:
        obj["model"] = section.model
    if section.animation is not None:
        obj["keys"] = animation_to_json(section.animation)
    if section.snaps:
        obj["snaps"] = dict(sorted(section.snaps.items()))
    if section.locks:
        obj["locks"] = sorted(section.locks)
    if section.ik:
        obj["ik"] = dict(sorted(section.ik.items()))
    if section.fit is not None:
        obj["fit"] = record_to_json(section.fit)
    return replace(project, animation=obj)


def _check_time(t_s: float, what: str) -> float:
    if not (math.isfinite(t_s) and t_s >= 0):
        raise AnimationError(f"{what} at {t_s} s: expected a finite time >= 0")
    return float(t_s)


def set_key(
    animation: Animation, model: Model, t_s: float, dofs_rad: NDArray[np.float64],
    root: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
) -> Animation:  # fmt: skip
    """A key of every DOF of `model` (and of the root, if given) at `t_s`, replacing one there."""
    return animation.with_key(model, _check_time(t_s, "key"), dofs_rad, root=root)


def key_channel(
    animation: Animation, model: Model, t_s: float, dof: str, dofs_rad: NDArray[np.float64],
    root: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> Animation:  # fmt: skip
    """A key of `dof` alone (a DOF of `model`, or `ROOT`) at `t_s`, from the pose `dofs_rad` / `root`;
    the other tracks keep their keys."""
    t_s = _check_time(t_s, "key")
    if dof == ROOT:
        pos, quat = root
        new_root = (RootTrack(times_s=np.array([t_s]), positions_m=pos[None], quaternions_wxyz=quat[None])
                    if animation.root is None else animation.root.with_key(t_s, pos, quat))  # fmt: skip
        return replace(animation, root=new_root)
    if dof not in model.dofs.names:
        raise AnimationError(f"key of {dof!r}: not a DOF of model {model.name!r} (nor {ROOT!r})")
    value = float(dofs_rad[model.dofs.names.index(dof)])
    old = animation.dofs.get(dof)
    track = Track(times_s=np.array([t_s]), values_rad=np.array([value])) if old is None else old.with_key(t_s, value)
    return replace(animation, dofs={**animation.dofs, dof: track})


def interpolate(
    animation: Animation, dof: str, kind: Interpolation, *, tension: float | NDArray[np.float64] = 0.0,
    continuity: float | NDArray[np.float64] = 0.0, bias: float | NDArray[np.float64] = 0.0,
) -> Animation:  # fmt: skip
    """DOF track `dof` interpolated by `kind`, with its Kochanek-Bartels tension, continuity and bias
    (each in [-1, 1], a number for every key or one per key; only `kochanek-bartels` uses them)."""
    if dof not in animation.dofs:
        raise AnimationError(f"interpolating {dof!r}: the animation has no such DOF track (tracks: "
                             f"{', '.join(animation.dofs) or 'none'})")  # fmt: skip
    track = replace(animation.dofs[dof], interpolation=kind, tension=tension, continuity=continuity, bias=bias)
    return replace(animation, dofs={**animation.dofs, dof: track})


def _without_time(times: NDArray[np.float64], t_s: float) -> NDArray[np.bool_]:
    return np.asarray(np.abs(times - t_s) > _SAME_S)


def _track_without(track: Track, t_s: float) -> Track | None:
    keep = _without_time(track.times_s, t_s)
    if keep.all():
        return track
    return track.take(keep) if keep.any() else None


def _root_without(root: RootTrack, t_s: float) -> RootTrack | None:
    keep = _without_time(root.times_s, t_s)
    if keep.all():
        return root
    if not keep.any():
        return None
    return replace(root, times_s=root.times_s[keep], positions_m=root.positions_m[keep],
                   quaternions_wxyz=root.quaternions_wxyz[keep])  # fmt: skip


def _names(animation: Animation, dof: str | None) -> list[str]:
    if dof is None:
        return [*animation.dofs, ROOT]
    if dof != ROOT and dof not in animation.dofs:
        tracks = ", ".join([*animation.dofs, ROOT]) if animation.dofs or animation.root else "none"
        raise AnimationError(f"key of {dof!r}: the animation has no such track (tracks: {tracks})")
    return [dof]


def delete_key(animation: Animation, t_s: float, dof: str | None = None) -> Animation:
    """Without the key at `t_s` of `dof` (a DOF name or `ROOT`; None: every track's key there).

    A track left without keys is removed (the DOF holds its rest value again). AnimationError when
    no track named has a key at `t_s`.
    """
    t_s = _check_time(t_s, "deleting a key")
    tracks, root, removed = dict(animation.dofs), animation.root, 0
    for name in _names(animation, dof):
        if name == ROOT:
            if root is not None:
                new_root = _root_without(root, t_s)
                removed += new_root is not root
                root = new_root
            continue
        new = _track_without(tracks[name], t_s)
        removed += new is not tracks[name]
        if new is None:
            del tracks[name]
        else:
            tracks[name] = new
    if not removed:
        raise AnimationError(f"deleting the key at {t_s:g} s of {dof or 'any track'}: there is no key at that time")
    return replace(animation, dofs=tracks, root=root)


def move_key(animation: Animation, from_s: float, to_s: float, dof: str | None = None) -> Animation:
    """The key at `from_s` of `dof` (None: of every track keyed there) moved to `to_s`, replacing
    any key at `to_s`; the timeline grows to cover `to_s`."""
    from_s, to_s = _check_time(from_s, "moving a key"), _check_time(to_s, "moving a key")
    moved = delete_key(animation, from_s, dof)
    tracks = dict(moved.dofs)
    for name in _names(animation, dof):
        if name == ROOT:
            continue
        old = animation.dofs[name]
        hit = np.flatnonzero(~_without_time(old.times_s, from_s))
        if hit.size:  # the key goes with its tension, continuity and bias
            kept, key = tracks.get(name), int(hit[0])
            tracks[name] = (old.take([key]).retimed([to_s]) if kept is None
                            else kept.with_key(to_s, float(old.values_rad[key]), old.key_tcb(key)))  # fmt: skip
    root = moved.root
    if ROOT in _names(animation, dof) and animation.root is not None:
        hit = np.flatnonzero(~_without_time(animation.root.times_s, from_s))
        if hit.size:
            pos, quat = animation.root.positions_m[hit[0]], animation.root.quaternions_wxyz[hit[0]]
            root = (replace(animation.root, times_s=np.array([to_s]), positions_m=pos[None], quaternions_wxyz=quat[None])
                    if root is None else root.with_key(to_s, pos, quat))  # fmt: skip
    frames = max(moved.frame_count, int(math.ceil(to_s * moved.fps - 1e-9)) + 1)
    return replace(moved, dofs=tracks, root=root, frame_count=frames)


def key_times(animation: Animation | None) -> dict[str, tuple[float, ...]]:
    """Key times in seconds per track name (`ROOT` for the root), in track order."""
    if animation is None:
        return {}
    out = {name: tuple(float(t) for t in track.times_s) for name, track in animation.dofs.items()}
    if animation.root is not None:
        out[ROOT] = tuple(float(t) for t in animation.root.times_s)
    return out
