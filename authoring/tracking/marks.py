"""Marks: a named feature's clicked (or propagated) pixel in one eye of one frame.

A `Mark` is ``(feature, frame, eye, u, v)`` plus where it came from (``manual`` click or ``lk``
propagation) and whether it is trusted; propagation flags the frames it does not trust instead of
silently accepting them, and untrusted marks are left out of triangulation unless asked for.
`MarkSet` holds at most one mark per (feature, frame, eye), sorted, immutable.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

from authoring.errors import TrackingError

__all__ = ["EYES", "SOURCES", "Eye", "Mark", "MarkSet", "MarkSource", "check_feature_name"]

Eye = Literal["left", "right"]
EYES: tuple[Eye, ...] = ("left", "right")
MarkSource = Literal["manual", "lk"]
SOURCES: tuple[MarkSource, ...] = ("manual", "lk")

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]{0,63}$")


def check_feature_name(name: str) -> str:
    """A feature name such as ``index_tip``: a letter or _, then letters, digits, _ . -, at most 64."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise TrackingError(
            f"feature name {name!r}: expected a letter or '_' followed by letters, digits, '_', '.' or '-' "
            "(at most 64 characters), e.g. 'index_tip'"
        )
    return name


@dataclass(frozen=True, slots=True, kw_only=True)
class Mark:
    """One feature's position ``uv`` (pixels) in ``eye`` at ``frame`` (0-based)."""

    feature: str
    frame: int
    eye: Eye
    uv: tuple[float, float]
    source: MarkSource = "manual"
    trusted: bool = True
    note: str = ""

    def __post_init__(self) -> None:
        check_feature_name(self.feature)
        if isinstance(self.frame, bool) or not isinstance(self.frame, int) or self.frame < 0:
            raise TrackingError(f"mark {self.feature!r}: frame = {self.frame!r}: expected an integer >= 0")
        if self.eye not in EYES:
            raise TrackingError(f"mark {self.feature!r} frame {self.frame}: eye = {self.eye!r}: expected left or right")
        if self.source not in SOURCES:
            raise TrackingError(
                f"mark {self.feature!r}: source = {self.source!r}: expected one of {', '.join(SOURCES)}"
            )
        if len(self.uv) != 2 or not all(isinstance(c, (int, float)) and math.isfinite(c) for c in self.uv):
            raise TrackingError(
                f"mark {self.feature!r} frame {self.frame} {self.eye}: uv = {self.uv!r}: expected two finite numbers"
            )
        object.__setattr__(self, "uv", (float(self.uv[0]), float(self.uv[1])))

    @property
    def key(self) -> tuple[str, int, Eye]:
        return (self.feature, self.frame, self.eye)


@dataclass(frozen=True, slots=True, kw_only=True)
class MarkSet:
    """Marks, one per (feature, frame, eye), sorted by feature, frame, eye."""

    marks: tuple[Mark, ...] = ()

    def __post_init__(self) -> None:
        by_key: dict[tuple[str, int, Eye], Mark] = {}
        for mark in self.marks:
            if mark.key in by_key:
                raise TrackingError(
                    f"marks: two marks for feature {mark.feature!r}, frame {mark.frame}, {mark.eye} eye"
                )
            by_key[mark.key] = mark
        object.__setattr__(self, "marks", tuple(by_key[k] for k in sorted(by_key)))

    def __len__(self) -> int:
        return len(self.marks)

    def features(self) -> tuple[str, ...]:
        return tuple(sorted({m.feature for m in self.marks}))

    def of(self, feature: str) -> tuple[Mark, ...]:
        return tuple(m for m in self.marks if m.feature == feature)

    def get(self, feature: str, frame: int, eye: Eye) -> Mark | None:
        return next((m for m in self.marks if m.key == (feature, frame, eye)), None)

    def with_marks(self, marks: Iterable[Mark]) -> MarkSet:
        """A copy with ``marks`` added, each replacing any mark at the same (feature, frame, eye)."""
        new = {m.key: m for m in marks}
        return MarkSet(marks=tuple(m for m in self.marks if m.key not in new) + tuple(new.values()))

    def without(self, feature: str, frame: int | None = None, eye: Eye | None = None) -> MarkSet:
        """A copy without the feature's marks at ``frame`` (all frames if None) in ``eye`` (both if None)."""

        def drop(m: Mark) -> bool:
            return m.feature == feature and frame in (None, m.frame) and eye in (None, m.eye)

        return MarkSet(marks=tuple(m for m in self.marks if not drop(m)))
