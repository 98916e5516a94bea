"""Animations to and from JSON (radians, metres, seconds, quaternions `[w, x, y, z]`).

    {"schema_version": 1, "kind": "mirrorstim.animation", "model": "hand-right",
     "fps": 50.0, "frame_count": 101,
     "root": {"times_s": [...], "position_m": [[x, y, z], ...], "quaternion_wxyz": [[w, x, y, z], ...],
              "position_interpolation": "catmull-rom", "orientation_interpolation": "squad"},
     "dofs": {"r_index_flexion1": {"times_s": [...], "values_rad": [...], "interpolation": "catmull-rom",
                                   "tension": 0.0, "continuity": 0.0, "bias": 0.0}, ...}}

`root` may be null. A DOF's `tension`, `continuity` and `bias` (Kochanek-Bartels, each in [-1, 1]) are
each a number for every key or a list of one number per key (`[0.0, 0.5, 0.0]`); the writer writes a
number where all keys agree, so files of one number a track read and write back unchanged. Files are written atomically (a temporary file renamed into place).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from authoring.animation.tracks import TCB, Animation, RootTrack, Track
from authoring.errors import AnimationError
from protocol.util.json_files import read_json, write_json

__all__ = [
    "KIND",
    "SCHEMA_VERSION",
    "animation_from_json",
    "animation_to_json",
    "load_animation",
    "save_animation",
    "track_to_json",
]

SCHEMA_VERSION = 1
KIND = "mirrorstim.animation"
_TOP = {"schema_version", "kind", "model", "fps", "frame_count", "root", "dofs"}
_TRACK = {"times_s", "values_rad", "interpolation", "tension", "continuity", "bias"}
_ROOT = {"times_s", "position_m", "quaternion_wxyz", "position_interpolation", "orientation_interpolation"}


def _floats(x: np.ndarray) -> list[Any]:
    return np.asarray(x, dtype=np.float64).tolist()  # type: ignore[no-any-return]


def track_to_json(track: Track) -> dict[str, Any]:
    """A DOF track's JSON object (see the module docstring)."""
    out: dict[str, Any] = {"times_s": _floats(track.times_s), "values_rad": _floats(track.values_rad),
                           "interpolation": track.interpolation}  # fmt: skip
    for name in TCB:
        value = getattr(track, name)
        out[name] = value if isinstance(value, float) else _floats(value)
    return out


def animation_to_json(animation: Animation) -> dict[str, Any]:
    root = None
    if animation.root is not None:
        r = animation.root
        root = {
            "times_s": _floats(r.times_s), "position_m": _floats(r.positions_m), "quaternion_wxyz": _floats(r.quaternions_wxyz),
            "position_interpolation": r.position_interpolation, "orientation_interpolation": r.orientation_interpolation,
        }  # fmt: skip
    dofs = {name: track_to_json(t) for name, t in animation.dofs.items()}
    return {
        "schema_version": SCHEMA_VERSION, "kind": KIND, "model": animation.model, "fps": animation.fps,
        "frame_count": animation.frame_count, "root": root, "dofs": dofs,
    }  # fmt: skip


def _check_keys(data: Any, allowed: set[str], where: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise AnimationError(f"{where}: expected a JSON object, got {type(data).__name__}")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise AnimationError(f"{where}: unknown key {unknown[0]!r}; allowed keys are {', '.join(sorted(allowed))}")
    return data


def _number(data: dict[str, Any], key: str, where: str, default: float | None = None) -> float:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise AnimationError(f"{where}: {key} = {value!r}: expected a finite number")
    return float(value)


def _parameter(data: dict[str, Any], key: str, where: str) -> float | np.ndarray:
    """A Kochanek-Bartels parameter: a number, or a list of numbers (one per key, checked by `Track`)."""
    value = data.get(key, 0.0)
    if isinstance(value, list) and all(isinstance(x, int | float) and not isinstance(x, bool) for x in value):
        return np.asarray(value, dtype=np.float64)
    if isinstance(value, list):
        raise AnimationError(
            f"{where}: {key} = {value!r}: expected a number in [-1, 1], or a list of them, one per key"
        )
    return _number(data, key, where, 0.0)


def animation_from_json(data: Any, *, where: str = "animation") -> Animation:
    """An Animation from parsed JSON; errors name `where`, the track and the key."""
    top = _check_keys(data, _TOP, where)
    if top.get("schema_version") != SCHEMA_VERSION or top.get("kind", KIND) != KIND:
        raise AnimationError(
            f"{where}: schema_version {top.get('schema_version')!r} kind {top.get('kind')!r}: expected {SCHEMA_VERSION}, {KIND!r}"
        )
    frames = top.get("frame_count")
    if isinstance(frames, bool) or not isinstance(frames, int):
        raise AnimationError(f"{where}: frame_count = {frames!r}: expected an integer")
    dofs: dict[str, Track] = {}
    raw_dofs = top.get("dofs", {})
    if not isinstance(raw_dofs, dict):
        raise AnimationError(f"{where}: dofs: expected an object of dof name -> track")
    for name, raw in raw_dofs.items():
        sec = f"{where} dof {name!r}"
        tr = _check_keys(raw, _TRACK, sec)
        try:
            dofs[name] = Track(
                times_s=np.asarray(tr.get("times_s"), dtype=np.float64),
                values_rad=np.asarray(tr.get("values_rad"), dtype=np.float64),
                interpolation=tr.get("interpolation", "catmull-rom"),
                tension=_parameter(tr, "tension", sec),
                continuity=_parameter(tr, "continuity", sec),
                bias=_parameter(tr, "bias", sec),
            )
        except (TypeError, ValueError) as exc:
            raise AnimationError(f"{sec}: times_s and values_rad must be lists of numbers ({exc})") from exc
        except AnimationError as exc:
            raise AnimationError(f"{sec}: {exc}") from exc
    root = None
    if top.get("root") is not None:
        r = _check_keys(top["root"], _ROOT, f"{where} root")
        try:
            root = RootTrack(
                times_s=np.asarray(r.get("times_s"), dtype=np.float64),
                positions_m=np.asarray(r.get("position_m"), dtype=np.float64),
                quaternions_wxyz=np.asarray(r.get("quaternion_wxyz"), dtype=np.float64),
                position_interpolation=r.get("position_interpolation", "catmull-rom"),
                orientation_interpolation=r.get("orientation_interpolation", "squad"),
            )
        except (TypeError, ValueError) as exc:
            raise AnimationError(f"{where} root: expected lists of numbers ({exc})") from exc
        except AnimationError as exc:
            raise AnimationError(f"{where} root: {exc}") from exc
    return Animation(
        model=str(top.get("model", "")), fps=_number(top, "fps", where), frame_count=frames, dofs=dofs, root=root
    )


def save_animation(animation: Animation, path: str | Path) -> None:
    """Write the animation as JSON (atomically)."""
    write_json(path, animation_to_json(animation), "animation", error=AnimationError)


def load_animation(path: str | Path) -> Animation:
    """Read an animation JSON file."""
    data = read_json(path, "animation", error=AnimationError)
    return animation_from_json(data, where=f"animation {Path(path).name!r}")
