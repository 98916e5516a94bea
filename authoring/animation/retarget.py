"""Retargeting: the same tracks on another model, matched by DOF name (paper section 4.4).

Tracks whose (optionally renamed) DOF the target has are kept; the report lists the target's DOFs
that get no track (they hold their rest value: `missing`) and the tracks the target cannot use
(`extra`, dropped). Key values outside the target's limits are clamped to them, and each clamped DOF
is reported with the number of keys, the worst excess in radians and the times it spans. The root
track is kept: the target is placed where the source was.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from authoring.animation.tracks import Animation, Track
from authoring.errors import AnimationError
from authoring.model.model import Model

__all__ = ["ClampReport", "RetargetReport", "prefix_rename", "retarget"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ClampReport:
    """Keys of one DOF moved onto the target's limits."""

    dof: str
    keys: int
    max_excess_rad: float
    first_s: float
    last_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class RetargetReport:
    """What retargeting matched, left at rest, dropped and clamped."""

    target: str
    mapped: tuple[str, ...]
    missing: tuple[str, ...]
    extra: tuple[str, ...]
    clamped: tuple[ClampReport, ...]


def prefix_rename(names: tuple[str, ...], old: str, new: str) -> dict[str, str]:
    """A rename map swapping a name prefix (e.g. `r_` -> `l_` to drive a left hand with right tracks)."""
    return {n: new + n[len(old) :] for n in names if n.startswith(old)}


def retarget(
    animation: Animation, target: Model, *, rename: Mapping[str, str] | None = None
) -> tuple[Animation, RetargetReport]:
    """`animation` for `target` (see the module docstring); `rename` maps source to target DOF names."""
    rename = dict(rename or {})
    tracks: dict[str, Track] = {}
    extra: list[str] = []
    for name, track in animation.dofs.items():
        new_name = rename.get(name, name)
        if new_name in tracks:
            raise AnimationError(f"retarget: tracks {name!r} and another both map to dof {new_name!r}")
        if new_name in target.dofs:
            tracks[new_name] = track
        else:
            extra.append(name)
    clamped: list[ClampReport] = []
    for d in target.dofs.dofs:
        found = tracks.get(d.name)
        if found is None:
            continue
        track = found
        values = np.clip(track.values_rad, d.min_rad, d.max_rad)
        moved = np.abs(values - track.values_rad) > 1e-12
        if moved.any():
            clamped.append(
                ClampReport(
                    dof=d.name,
                    keys=int(moved.sum()),
                    max_excess_rad=float(np.max(np.abs(values - track.values_rad))),
                    first_s=float(track.times_s[moved][0]),
                    last_s=float(track.times_s[moved][-1]),
                )  # fmt: skip
            )
            tracks[d.name] = replace(track, values_rad=values)
    report = RetargetReport(
        target=target.name,
        mapped=tuple(n for n in target.dofs.names if n in tracks),
        missing=tuple(n for n in target.dofs.names if n not in tracks),
        extra=tuple(extra),
        clamped=tuple(clamped),
    )
    ordered = {n: tracks[n] for n in target.dofs.names if n in tracks}
    return replace(animation, model=target.name, dofs=ordered), report
