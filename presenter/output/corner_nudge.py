"""The preview's corner keys: select an eye's corner, move it, keep the corners in the rig (pure, no GL).

    nudge = CornerNudge(display_aspect=4 / 3)
    nudge.next_corner(settings)            # "left eye top-left corner at [128, 0]"
    nudge.move(settings, "D")              # 10 px right: "left eye top-left corner at [138, 0]"
    window.settings = nudge.applied(window.settings)     # shown on the next refresh
    nudge.corners                          # {"left": ((138.0, 0.0), ...)}: what `k` writes (write_corners)

`c` steps through the corners of the displayed eyes (left eye's top-left, top-right, bottom-right,
bottom-left, then the right eye's, then none); w, a, s, d move the selected corner 1 px up, left,
down, right, and W, A, S, D (shift) 10 px. An eye starts from its rig's `corners_px`, or from the
rectangle its image is drawn in without them (its offset and scale included, which the corners then
replace); an eye with a mesh, or the combined modes (no geometry there), are not nudged. A move that
would fold the image or take a corner far outside the eye's region is refused and says so. The
corners are those of the picture as the eye's mirrors leave it, in its region's pixels
(`presenter.rig.geometry`).
"""

from __future__ import annotations

import dataclasses

from presenter.gpu.screen_regions import COMBINED_MODES, eye_regions, image_rect, mirror_rect
from presenter.gpu.settings import CompositorSettings, EyeTransform
from presenter.media.frames import Eye
from presenter.rig.geometry import Point, outside_region, quad_fold

__all__ = ["CORNER_NAMES", "NUDGE_STEPS_PX", "CornerNudge"]

CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")
NUDGE_STEPS_PX: dict[str, tuple[float, float]] = {
    "w": (0.0, -1.0), "a": (-1.0, 0.0), "s": (0.0, 1.0), "d": (1.0, 0.0),
    "W": (0.0, -10.0), "A": (-10.0, 0.0), "S": (0.0, 10.0), "D": (10.0, 0.0),
}  # fmt: skip


class CornerNudge:
    """The corners moved by keys so far (`corners`, per display eye) and the corner selected (see
    the module docstring); `display_aspect` is the previewed stimulus'."""

    def __init__(self, *, display_aspect: float) -> None:
        self.display_aspect = display_aspect
        self.corners: dict[Eye, tuple[Point, ...]] = {}
        self.selected: tuple[Eye, int] | None = None

    def _nudgeable(self, settings: CompositorSettings) -> list[Eye]:
        if settings.mode in COMBINED_MODES:
            return []
        return [
            region.display_eye
            for region in eye_regions(settings)
            if settings.transform(region.display_eye).mesh is None
        ]

    def next_corner(self, settings: CompositorSettings) -> str:
        """Select the next corner (none after the last); what is selected now, in words."""
        order = [(eye, corner) for eye in self._nudgeable(settings) for corner in range(4)]
        if not order:
            self.selected = None
            return f"no corners to move in mode {settings.mode} (no eye without a mesh has a region of its own)"
        position = order.index(self.selected) + 1 if self.selected in order else 0
        self.selected = order[position] if position < len(order) else None
        return self._said(settings)

    def move(self, settings: CompositorSettings, key: str) -> str:
        """Move the selected corner by `key`'s step (NUDGE_STEPS_PX); what it did, in words."""
        if self.selected is None or self.selected[0] not in self._nudgeable(settings):
            self.selected = None
            return "no corner selected (c selects one)"
        eye, corner = self.selected
        points = list(self._corners(settings, eye))
        dx, dy = NUDGE_STEPS_PX[key]
        points[corner] = (points[corner][0] + dx, points[corner][1] + dy)
        fold = quad_fold(points)
        far = outside_region(points, self._region_size(settings, eye))
        if fold is not None or far is not None:
            return f"not moved: {fold or far}; {self._said(settings)}"
        self.corners[eye] = tuple(points)
        return self._said(settings)

    def applied(self, settings: CompositorSettings) -> CompositorSettings:
        """`settings` with the moved corners in place of each moved eye's offset and scale."""

        def moved(eye: Eye) -> EyeTransform:
            transform = settings.transform(eye)
            if eye not in self.corners:
                return transform
            return EyeTransform(mirror_h=transform.mirror_h, mirror_v=transform.mirror_v, corners_px=self.corners[eye])

        return dataclasses.replace(settings, left=moved("left"), right=moved("right"))

    def _region_size(self, settings: CompositorSettings, eye: Eye) -> tuple[int, int]:
        region = next(region for region in eye_regions(settings) if region.display_eye == eye)
        _, _, width, height = region.rect.pixels()
        return width, height

    def _corners(self, settings: CompositorSettings, eye: Eye) -> tuple[Point, ...]:
        """The eye's corners now: moved, the rig's, or its picture's rectangle (region pixels)."""
        transform = settings.transform(eye)
        if eye in self.corners:
            return self.corners[eye]
        if transform.corners_px is not None:
            return transform.corners_px
        region = next(region for region in eye_regions(settings) if region.display_eye == eye)
        picture = mirror_rect(image_rect(region.rect, self.display_aspect, transform), region.rect, transform)
        x, y, width, height = picture.pixels()
        rx, ry, _, _ = region.rect.pixels()
        left, top = float(x - rx), float(y - ry)
        return ((left, top), (left + width, top), (left + width, top + height), (left, top + height))

    def _said(self, settings: CompositorSettings) -> str:
        if self.selected is None:
            return "no corner selected"
        eye, corner = self.selected
        x, y = self._corners(settings, eye)[corner]
        return f"{eye} eye {CORNER_NAMES[corner]} corner at [{x:g}, {y:g}]"
