"""The project's marks as the fit's anchors: a mark of a model's tip, and the keyframes they make.

A mark names its tip by the feature's name: the model's tip node (``r_index_distal_tip``) or the
digit with ``_tip`` (``index_tip``). Only trusted marks anchor the fit; one propagated by
Lucas-Kanade counts less (`Anchor.propagated`). `authoring track` and the workbench's fit actions
both read marks this way.
"""

from __future__ import annotations

from collections.abc import Mapping

from authoring.model.model import Model
from authoring.tracking.handfit.fit import Anchor
from authoring.tracking.handfit.sequence import Keyframe
from authoring.tracking.handfit.surface import RootPose
from authoring.tracking.marks import EYES, MarkSet

__all__ = ["keyframes_from_marks", "tip_of"]


def tip_of(model: Model, feature: str) -> int | None:
    """The index of the model's tip that feature `feature` marks, or None for a feature of no tip."""
    for t, tip in enumerate(model.tips):
        digit = tip.split("_")[1] if tip.count("_") >= 2 else tip
        if feature in (tip, f"{digit}_tip"):
            return t
    return None


def keyframes_from_marks(model: Model, marks: MarkSet, roots: Mapping[int, RootPose], frames: range) -> list[Keyframe]:
    """A keyframe at every frame of `frames` with a trusted mark of a tip or a root (`roots`: the
    animator's root at its key frames), in frame order."""
    anchors: dict[int, list[Anchor]] = {}
    for m in marks.marks:
        tip = tip_of(model, m.feature)
        if tip is not None and m.trusted and m.frame in frames:
            anchors.setdefault(m.frame, []).append(
                Anchor(tip=tip, eye=EYES.index(m.eye), uv=m.uv, propagated=m.source == "lk")
            )
    return [
        Keyframe(frame=f, anchors=tuple(anchors.get(f, ())), root=roots.get(f))
        for f in sorted(set(anchors) | set(roots))
    ]
