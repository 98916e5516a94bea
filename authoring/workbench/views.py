"""Where things are drawn: image views with zoom and pan, and the three orthographic views.

Pixels of an eye image follow the project's convention ((0, 0) is the centre of the top-left pixel, v
down); window coordinates are the GUI's (origin top-left, y down). An image view fits the image into
a panel (`Rect`), centred, then scales it by `zoom` and shifts it by `pan_px` (window pixels):

    x = panel.x + offset_x + (u + 0.5) * scale,    scale = zoom * min(panel.w / W, panel.h / H)

`zoom_at` keeps the image point under the cursor where it is, as a person expects of a wheel zoom.

The orthographic views look at the world (metres, y up) from the front (x right, y up), the side (z
right, y up: the camera's depth across) and the top (x right, z down); `OrthoFrame` fits a set of
points into a panel with one scale for both axes and a margin.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ORTHO_VIEWS", "ImageView", "OrthoFrame", "OrthoView", "Rect"]

Array = NDArray[np.float64]
OrthoView = Literal["front", "side", "top"]
ORTHO_VIEWS: tuple[OrthoView, ...] = ("front", "side", "top")
_AXES: dict[OrthoView, tuple[int, int, float]] = {"front": (0, 1, -1.0), "side": (2, 1, -1.0), "top": (0, 2, 1.0)}
MIN_ZOOM, MAX_ZOOM = 0.25, 64.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Rect:
    """A panel in window pixels: top-left corner and size."""

    x: float
    y: float
    w: float
    h: float

    def contains(self, x: float, y: float) -> bool:
        return self.x <= x <= self.x + self.w and self.y <= y <= self.y + self.h


@dataclass(frozen=True, slots=True, kw_only=True)
class ImageView:
    """Zoom (1: the image fits the panel) and pan (window pixels) of one eye's view."""

    zoom: float = 1.0
    pan_px: tuple[float, float] = (0.0, 0.0)

    def scale(self, panel: Rect, image_size: tuple[int, int]) -> float:
        return self.zoom * min(panel.w / image_size[0], panel.h / image_size[1])

    def origin(self, panel: Rect, image_size: tuple[int, int]) -> tuple[float, float]:
        """Window position of the image's top-left corner (pixel (0, 0)'s outer corner)."""
        s = self.scale(panel, image_size)
        return (panel.x + (panel.w - image_size[0] * s) / 2 + self.pan_px[0],
                panel.y + (panel.h - image_size[1] * s) / 2 + self.pan_px[1])  # fmt: skip

    def to_window(self, panel: Rect, image_size: tuple[int, int], uv: ArrayLike) -> Array:
        """Image pixels (N, 2) -> window coordinates (N, 2)."""
        s = self.scale(panel, image_size)
        ox, oy = self.origin(panel, image_size)
        pts = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([ox + (pts[:, 0] + 0.5) * s, oy + (pts[:, 1] + 0.5) * s])

    def to_image(self, panel: Rect, image_size: tuple[int, int], xy: ArrayLike) -> Array:
        """Window coordinates (N, 2) -> image pixels (N, 2)."""
        s = self.scale(panel, image_size)
        ox, oy = self.origin(panel, image_size)
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([(pts[:, 0] - ox) / s - 0.5, (pts[:, 1] - oy) / s - 0.5])

    def zoom_at(self, panel: Rect, image_size: tuple[int, int], xy: tuple[float, float], factor: float) -> ImageView:
        """Zoomed by `factor` (clamped to 1/4..64) about window point `xy`."""
        before = self.to_image(panel, image_size, xy)[0]
        zoomed = replace(self, zoom=float(np.clip(self.zoom * factor, MIN_ZOOM, MAX_ZOOM)))
        after = zoomed.to_window(panel, image_size, before)[0]
        return replace(zoomed, pan_px=(zoomed.pan_px[0] + xy[0] - after[0], zoomed.pan_px[1] + xy[1] - after[1]))

    def panned(self, dx: float, dy: float) -> ImageView:
        return replace(self, pan_px=(self.pan_px[0] + dx, self.pan_px[1] + dy))


@dataclass(frozen=True, slots=True, kw_only=True)
class OrthoFrame:
    """The world box shown by the orthographic views: `centre` (3,) and `half_m`, the half-size that
    fits every point with a margin (the same in all three views, so they share a scale)."""

    centre: tuple[float, float, float]
    half_m: float

    @classmethod
    def around(cls, points: ArrayLike, margin: float = 0.15, minimum_m: float = 0.01) -> OrthoFrame:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if not len(pts):
            return cls(centre=(0.0, 0.0, 0.0), half_m=0.1)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        half = max(float(np.max(hi - lo)) / 2 * (1 + margin), minimum_m)
        c = (lo + hi) / 2
        return cls(centre=(float(c[0]), float(c[1]), float(c[2])), half_m=half)

    def project(self, view: OrthoView, panel: Rect, xyz: ArrayLike) -> Array:
        """World points (N, 3) -> window coordinates (N, 2) in `panel` seen from `view`."""
        a, b, sign = _AXES[view]
        pts = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        c = np.asarray(self.centre)
        s = min(panel.w, panel.h) / (2 * self.half_m)
        x = panel.x + panel.w / 2 + (pts[:, a] - c[a]) * s
        y = panel.y + panel.h / 2 + sign * (pts[:, b] - c[b]) * s
        return np.column_stack([x, y])
