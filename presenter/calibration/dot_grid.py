"""The dot-grid test pattern, in one buffer's pixels: what each projector shows for geometry from a photograph.

    grid = DotGrid(size_px=(1920, 1080))          # 9 x 6 dots by default
    grid.centres_px                               # (rows * cols, 2): x right, y down, pixel edges at whole numbers
    image = grid.image()                          # (H, W) uint8: white dots on black, anti-aliased

The dots are a regular `cols` x `rows` grid (row by row from the top-left) inset by `margin` of the
buffer from each edge; the top-left dot's radius is `KEY_SCALE` times the others', so that the grid's
orientation can be told from a photograph of a mirrored or upside-down projection. Coordinates follow
the rig's `corners_px`: origin at the buffer's top-left corner, x right, y down, pixel edges at whole
numbers (pixel (0, 0) spans 0..1, its centre is at 0.5). Each pixel's value is the dot's coverage of
it (from the distance of its centre to the dot's edge), so the dots' centroids are where the grid says
they are. It lives with the presenter (the presenter shows it, in its own buffer's pixels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from presenter.errors import CalibrationError

__all__ = ["KEY_SCALE", "DotGrid"]

KEY_SCALE = 1.6


@dataclass(frozen=True, slots=True, kw_only=True)
class DotGrid:
    size_px: tuple[int, int]
    cols: int = 9
    rows: int = 6
    margin: float = 0.08  # of the buffer's width and height, to the outer dots' centres
    radius_share: float = 0.18  # of the smaller spacing between dots

    def __post_init__(self) -> None:
        width, height = self.size_px
        if not (3 <= self.cols <= 64 and 3 <= self.rows <= 64 and self.cols != self.rows):
            raise CalibrationError(f"dot grid {self.cols}x{self.rows}: expected 3 to 64 columns and rows, "
                                   "not as many of one as of the other (the grid's turn must be told apart)")  # fmt: skip
        if self.radius < 2.0:
            raise CalibrationError(f"dot grid {self.cols}x{self.rows} on {width}x{height} pixels: dots of "
                                   f"{self.radius:.1f} px: expected fewer dots or a larger buffer")  # fmt: skip

    @property
    def spacing_px(self) -> tuple[float, float]:
        width, height = self.size_px
        return (width * (1 - 2 * self.margin) / (self.cols - 1), height * (1 - 2 * self.margin) / (self.rows - 1))

    @property
    def radius(self) -> float:
        return self.radius_share * min(self.spacing_px)

    @property
    def centres_px(self) -> NDArray[np.float64]:
        """(rows * cols, 2) dot centres, row by row from the top-left, in buffer pixels."""
        width, height = self.size_px
        dx, dy = self.spacing_px
        xs = width * self.margin + dx * np.arange(self.cols)
        ys = height * self.margin + dy * np.arange(self.rows)
        grid_x, grid_y = np.meshgrid(xs, ys)
        return np.stack([grid_x.ravel(), grid_y.ravel()], axis=1)

    def image(self) -> NDArray[np.uint8]:
        """The pattern as an (H, W) uint8 image, row 0 at the top."""
        width, height = self.size_px
        out = np.zeros((height, width), np.float64)
        for index, (cx, cy) in enumerate(self.centres_px):
            radius = self.radius * (KEY_SCALE if index == 0 else 1.0)
            x0, x1 = max(0, int(cx - radius - 2)), min(width, int(cx + radius + 3))
            y0, y1 = max(0, int(cy - radius - 2)), min(height, int(cy + radius + 3))
            px, py = np.meshgrid(np.arange(x0, x1) + 0.5, np.arange(y0, y1) + 0.5)
            coverage = np.clip(radius - np.hypot(px - cx, py - cy) + 0.5, 0.0, 1.0)
            out[y0:y1, x0:x1] = np.maximum(out[y0:y1, x0:x1], coverage)
        image: NDArray[np.uint8] = np.round(out * 255).astype(np.uint8)
        return image
