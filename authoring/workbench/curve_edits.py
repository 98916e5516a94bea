"""The curve view's edits of one curve: keys moved in value (and time), scaled in value, and a
key's handle dragged to a new tangent.

Each is a pure function of a `Project` (like `authoring.workbench.posing`), so the window's undo
history steps over it. Keys are named by their frames; values are in the curve's stored unit:
radians for a DOF's track, metres for one of the root position's axes (`root x`, `root y`, `root z`:
`authoring.workbench.root_curves`). A root key moved in value changes that axis alone; moved in time
it is the whole root key that moves, position and orientation together (`posing.move_keys` of the
root). The root's orientation is not edited here, and its position has no per-key tension,
continuity or bias: its handles are not dragged (`set_tangent`, `set_parameters` refuse it).

A handle's tangent: the animation keeps a tension, continuity and bias per key (Kochanek-Bartels,
`authoring.animation.tracks.Track`), so `set_tangent` gives the dragged key the value of one of them
(`parameter`, its other two kept) that makes its handle leave (or arrive) along the slope dragged
to, clamped to [-1, 1]; the other keys keep theirs, and as a key's tangents depend on its own
parameters alone, their handles do not move. The track becomes `kochanek-bartels` (a `catmull-rom`
track is one with all three zero at every key). Each parameter's tangent is affine in it (tension
scales both of a key's tangents by 1 - t; continuity turns the in and out handles apart; bias leans
both towards the slope before or after the key), so the value is solved exactly from two
evaluations. `set_parameters` types the values in: one parameter (or several) at the chosen keys.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from authoring.animation.interpolate import key_tangents
from authoring.animation.tracks import TCB, TCBParameter, Track
from authoring.errors import AnimationError
from authoring.project import Project
from authoring.workbench import posing
from authoring.workbench.animation_section import section_of, with_section
from authoring.workbench.curve_view import CurveFrame, HandleSide, Pick, key_frames
from authoring.workbench.root_curves import ROOT_AXES, axis_track, owner

__all__ = [
    "TANGENT_PARAMETERS",
    "TangentParameter",
    "drag_edit",
    "drag_keys",
    "offset_values",
    "scale_values",
    "set_parameters",
    "set_tangent",
    "track_of",
]

TangentParameter = TCBParameter  # what a handle's drag sets: one of the key's Kochanek-Bartels parameters
TANGENT_PARAMETERS = TCB


def track_of(project: Project, dof: str) -> Track:
    """The project's track of `dof` (or the root's axis of that name, of metres); AnimationError
    naming the tracks there are."""
    anim = section_of(project).animation
    if anim is not None and anim.root is not None and dof in ROOT_AXES:
        return axis_track(anim.root, dof)
    if anim is None or dof not in anim.dofs:
        tracks = ", ".join(anim.dofs) if anim is not None and anim.dofs else "none"
        raise AnimationError(f"curve of {dof!r}: the animation has no such DOF track (tracks: {tracks})")
    return anim.dofs[dof]


def _with_track(project: Project, dof: str, track: Track) -> Project:
    section = section_of(project)
    anim = section.animation
    if anim is None:  # track_of checked it
        raise AnimationError("the project has no keys yet (set one: authoring keyframes key)")
    if dof in ROOT_AXES and anim.root is not None:  # only the axis's values change; its keys stay where they are
        positions = anim.root.positions_m.copy()
        positions[:, ROOT_AXES[dof]] = track.values_rad
        return with_section(project, replace(section, animation=replace(anim, root=replace(anim.root,
                            positions_m=positions))))  # fmt: skip
    return with_section(project, replace(section, animation=replace(anim, dofs={**anim.dofs, dof: track})))


def _fps(project: Project) -> float:
    anim = section_of(project).animation
    return 1.0 if anim is None else anim.fps


def _indices(project: Project, dof: str, frames: Iterable[int]) -> NDArray[np.intp]:
    track, chosen = track_of(project, dof), sorted(set(frames))
    keyed = key_frames(track, _fps(project)).tolist()
    missing = [f for f in chosen if f not in keyed]
    if not chosen or missing:
        raise AnimationError(f"keys of {dof!r} at frames {missing or chosen}: expected keyed frames, one of {keyed}")
    return np.array([keyed.index(f) for f in chosen], dtype=np.intp)


def _with_values(project: Project, dof: str, index: NDArray[np.intp], values: NDArray[np.float64]) -> Project:
    track = track_of(project, dof)
    new = track.values_rad.copy()
    new[index] = values
    if not np.all(np.isfinite(new)):
        raise AnimationError(f"keys of {dof!r}: the values would not be finite")
    return _with_track(project, dof, replace(track, values_rad=new))


def offset_values(project: Project, dof: str, frames: Iterable[int], delta: float) -> Project:
    """The keys of `dof` at `frames` moved `delta` in value (radians; metres for a root axis)."""
    index = _indices(project, dof, frames)
    return _with_values(project, dof, index, track_of(project, dof).values_rad[index] + delta)


def scale_values(project: Project, dof: str, frames: Iterable[int], factor: float) -> Project:
    """The keys of `dof` at `frames` spread `factor` times as far in value from their mean (0 flattens them)."""
    if not (np.isfinite(factor) and factor >= 0):
        raise AnimationError(f"scaling key values by {factor}: expected a factor >= 0")
    index = _indices(project, dof, frames)
    values = track_of(project, dof).values_rad[index]
    return _with_values(project, dof, index, values.mean() + (values - values.mean()) * factor)


def drag_keys(project: Project, dof: str, frames: Iterable[int], frame_offset: int, delta: float) -> Project:
    """The keys of `dof` at `frames` moved together: `delta` in value and `frame_offset` frames in
    time (`posing.move_keys`, of the whole root key for a root axis: AnimationError where one would
    land on a key that stays, or before frame 0)."""
    chosen = sorted(set(frames))
    moved = offset_values(project, dof, chosen, delta)
    if frame_offset == 0:
        return moved
    return posing.move_keys(moved, {f: f + frame_offset for f in chosen}, owner(dof))


def _kochanek_bartels(track: Track) -> dict[str, NDArray[np.float64]]:
    """The track's parameters per key as a `kochanek-bartels` track draws it (all zero for another kind)."""
    cubic = track.interpolation == "kochanek-bartels"
    return {name: track.per_key(name) if cubic else np.zeros(track.times_s.size) for name in TANGENT_PARAMETERS}


def _with_parameters(project: Project, dof: str, params: dict[str, NDArray[np.float64]]) -> Project:
    if dof in ROOT_AXES:
        raise AnimationError(f"the keys of {dof!r}: the root's position has no tension, continuity or bias per key; "
                             "expected a DOF track")  # fmt: skip
    track = track_of(project, dof)
    new = replace(track, interpolation="kochanek-bartels", tension=params["tension"],
                  continuity=params["continuity"], bias=params["bias"])  # fmt: skip
    return _with_track(project, dof, new)


def _tangent(track: Track, index: int, side: HandleSide, params: dict[str, NDArray[np.float64]]) -> float:
    inc, out = key_tangents(track.times_s, track.values_rad, "kochanek-bartels", **params)
    return float((inc if side == "in" else out)[index])


def set_tangent(
    project: Project, dof: str, frame: int, side: HandleSide, slope_rad_s: float, parameter: TangentParameter
) -> Project:
    """The `side` handle of the key of `dof` at `frame` along `slope_rad_s` (radians a second), by that
    key's `parameter`; the other keys keep theirs (see the module docstring)."""
    if parameter not in TANGENT_PARAMETERS:
        raise AnimationError(f"handle parameter {parameter!r}: expected one of {', '.join(TANGENT_PARAMETERS)}")
    if not np.isfinite(slope_rad_s):
        raise AnimationError(f"the {side} handle of {dof!r} at frame {frame}: slope {slope_rad_s}: expected a number")
    track = track_of(project, dof)
    if track.times_s.size < 2:
        raise AnimationError(f"the {side} handle of {dof!r} at frame {frame}: a track of one key has no tangents")
    index = int(_indices(project, dof, [frame])[0])
    params = _kochanek_bartels(track)
    ends = []
    for end in (0.0, 1.0):
        at_end = params[parameter].copy()
        at_end[index] = end
        ends.append(_tangent(track, index, side, {**params, parameter: at_end}))
    at0, at1 = ends
    if abs(at1 - at0) <= 1e-12 * max(1.0, abs(at0)):
        raise AnimationError(f"the {side} handle of {dof!r} at frame {frame}: its tangent does not depend on "
                             f"{parameter} here (the slopes beside the key leave it none to change); "
                             f"choose another of {', '.join(TANGENT_PARAMETERS)}")  # fmt: skip
    params[parameter][index] = float(np.clip((slope_rad_s - at0) / (at1 - at0), -1.0, 1.0))
    return _with_parameters(project, dof, params)


def set_parameters(project: Project, dof: str, frames: Iterable[int], **values: float) -> Project:
    """The keys of `dof` at `frames` given the `values` (of `TANGENT_PARAMETERS`, each in [-1, 1]); the
    other keys, and the parameters not given, keep theirs; the track becomes `kochanek-bartels`."""
    unknown = sorted(set(values) - set(TANGENT_PARAMETERS))
    if unknown or not values:
        raise AnimationError(
            f"key parameters {unknown or 'none'}: expected one or more of {', '.join(TANGENT_PARAMETERS)}"
        )
    for name, value in values.items():
        if not -1.0 <= value <= 1.0:
            raise AnimationError(f"the keys' {name} = {value}: expected a value in [-1, 1]")
    index = _indices(project, dof, frames)
    params = _kochanek_bartels(track_of(project, dof))
    for name, value in values.items():
        params[name][index] = value
    return _with_parameters(project, dof, params)


def drag_edit(
    project: Project, dof: str, frame: CurveFrame, grabbed: Pick, selected: Iterable[int],
    start_xy: tuple[float, float], end_xy: tuple[float, float], parameter: TangentParameter,
) -> Project:  # fmt: skip
    """What a drag in the curve view from `start_xy` to `end_xy` (window pixels, through `frame`) does:
    on a key, the selected keys (or that key alone, when not among them) move by the drag in value
    and by whole frames in time; on a handle, the handle's key gets the tangent towards `end_xy`."""
    if grabbed.kind == "key":
        chosen = sorted(set(selected)) if grabbed.frame in set(selected) else [grabbed.frame]
        (f0, v0), (f1, v1) = frame.to_data(start_xy), frame.to_data(end_xy)
        return drag_keys(project, dof, chosen, round(f1 - f0), v1 - v0)
    track = track_of(project, dof)
    index = int(_indices(project, dof, [grabbed.frame])[0])
    slope = frame.slope_to((float(grabbed.frame), float(track.values_rad[index])), grabbed.kind, end_xy)
    return set_tangent(project, dof, grabbed.frame, grabbed.kind, slope, parameter)
