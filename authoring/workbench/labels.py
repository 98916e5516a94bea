"""Labels that never overlap: each text placed beside its point where no label placed before it is.

`place_labels` works in window pixels (labels keep their size whatever the zoom). A label goes to
the first free place among: up-right of its point (the usual place), down-right, up-left, down-left,
then further up or down in rows of its height on the right, then on the left, preferring places
inside the view. A row of n labels leaves a free place within 2n + 1 rows, so every label finds one
that overlaps no other; the GUI draws a thin line from a label moved off its usual place to its point.
"""

from __future__ import annotations

from collections.abc import Sequence

from authoring.workbench.views import Rect

__all__ = ["GAP_PX", "Box", "overlap", "place_labels"]

Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in window pixels
GAP_PX = 6.0  # between a point and its label


def overlap(a: Box, b: Box) -> bool:
    """Whether two boxes share any area (touching edges do not)."""
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _inside(box: Box, bounds: Rect | None) -> bool:
    if bounds is None:
        return True
    return box[0] >= bounds.x and box[1] >= bounds.y and box[2] <= bounds.x + bounds.w and box[3] <= bounds.y + bounds.h


def _candidates(x: float, y: float, w: float, h: float, rows: int) -> list[Box]:
    right, left, up, down = x + GAP_PX, x - GAP_PX - w, y - GAP_PX - h, y + GAP_PX
    out = [(right, up), (right, down), (left, up), (left, down)]
    for k in range(1, rows + 1):
        step = k * (h + 1.0)
        out += [(right, up - step), (right, down + step), (left, up - step), (left, down + step)]
    return [(cx, cy, cx + w, cy + h) for cx, cy in out]


def place_labels(
    anchors: Sequence[tuple[float, float]], sizes: Sequence[tuple[float, float]], bounds: Rect | None = None
) -> list[Box]:
    """A box per label (`sizes` its text's width and height) beside its anchor, no two overlapping."""
    placed: list[Box] = []
    rows = 2 * len(anchors) + 1
    for (x, y), (w, h) in zip(anchors, sizes, strict=True):
        free = [c for c in _candidates(x, y, w, h, rows) if not any(overlap(c, p) for p in placed)]
        inside = [c for c in free if _inside(c, bounds)]
        placed.append((inside or free)[0])
    return placed
