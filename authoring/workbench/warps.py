"""The window's warps of the project's animation: a time warp by a curve and a motion warp of DOFs.

Both call `authoring.animation.warp` (what `authoring warp time --curve` and `authoring warp motion`
do to an exported animation) on the project's keys, with their points typed as those commands take
them (`NEW_S:OLD_S,...` and `TIME_S:OFFSET_RAD,...`, `authoring.animation.warp.parse_points`). The
result is baked, a linear key on every frame, as the commands write it; undo takes it back.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from authoring.animation.tracks import Animation
from authoring.animation.warp import MotionWarpReport, TimeWarpReport, motion_warp, parse_points, warp_time
from authoring.errors import AnimationError
from authoring.model.model import Model
from authoring.project import Project
from authoring.workbench.animation_section import section_of, with_section

__all__ = ["motion_warp_keys", "time_warp_keys"]


def _keyed(project: Project) -> Animation:
    anim = section_of(project).animation
    if anim is None:
        raise AnimationError("the project has no keys yet (set one: authoring keyframes key)")
    return anim


def time_warp_keys(project: Project, curve: str, *, linear: bool = False) -> tuple[Project, TimeWarpReport]:
    """The animation re-timed through the warp curve `curve` (`NEW_S:OLD_S,...`, from `0:...`)
    (`authoring warp time --curve`, with `--linear` for `linear`)."""
    points = parse_points(curve, "warp curve")
    out, report = warp_time(_keyed(project), points, curve="linear" if linear else "monotone-cubic")
    return with_section(project, replace(section_of(project), animation=out)), report


def motion_warp_keys(
    project: Project, dofs: Sequence[str], offsets: str, model: Model
) -> tuple[Project, MotionWarpReport]:
    """`dofs` displaced by the smooth curve through `offsets` (`TIME_S:OFFSET_RAD,...`), clamped to
    `model`'s limits (`authoring warp motion --dof ... --offset ... --model`)."""
    points = parse_points(offsets, "motion warp offsets")
    out, report = motion_warp(_keyed(project), list(dofs), points, model=model)
    return with_section(project, replace(section_of(project), animation=out)), report
