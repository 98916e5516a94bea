"""A mesh from photographs of the dot grid, for a projection no homography fits (a lens or a screen
that curves it): each eye's grid of control points, what the rig's `mesh = "FILE"` reads
(`presenter.rig.geometry`).

    geometry = screen_geometry(dots, grids, camera=camera, aspect=4 / 3)      # photo_geometry
    meshes = screen_meshes(geometry, grids)                                   # eye -> PhotoMesh
    meshes["left"].nodes_px          # (rows, cols, 2): where the picture's grid lands in the left buffer

1. Per eye, each dot's place in the buffer less where the inverse of the eye's homography puts its
   (undistorted) photographed centre is the residual, a smooth function of the photo point. It is
   fitted by a thin-plate spline with a cubic polynomial (scipy's `RBFInterpolator`, all but
   through the dots: they are found to about a tenth of a pixel, and smoothing more only bends the
   fit away from the lens); the cubic part carries a lens's curvature past the outer dots, out to
   the rectangle's edges, where a spline alone would go on in a straight line.
2. The nodes are a regular grid over the common rectangle (the one corners_px place the picture in,
   `ScreenGeometry.rectangle_photo`), twice as dense as the dots (2 cols - 1 by 2 rows - 1), each
   through the inverse homography plus the fitted residual; the rig interpolates between them with
   Catmull-Rom splines (`interpolation = "spline"`).
3. `predicted_px` says how well the fit holds between the dots: the rms distance (buffer pixels)
   of each dot from where the fit to all the others puts it (leave one out; the outer dots
   extrapolated, so it is the pessimistic side of the mesh's error).

The nodes are in the picture's own order (its top-left first, as the camera sees it); the rig copy
names a mirrored landing with mirror_h and gives the mirrored picture's nodes
(`presenter.calibration.procedure.rig_mesh`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import RBFInterpolator

from presenter.calibration.dot_grid import DotGrid
from presenter.calibration.photo_geometry import ScreenGeometry, apply_homography
from presenter.media.frames import Eye

__all__ = ["SMOOTHING", "PhotoMesh", "screen_meshes"]

Array = NDArray[np.float64]
SMOOTHING = 1e-3  # of the spline, over photo points scaled to the dots' extent


@dataclass(frozen=True, slots=True, kw_only=True)
class PhotoMesh:
    nodes_px: Array  # (rows, cols, 2): the picture's node (i / (cols - 1), j / (rows - 1)) in the buffer
    predicted_px: float  # rms distance of each dot from the fit to the others, buffer pixels

    def mesh_json(self) -> dict[str, object]:
        """The mesh file's object (`presenter.rig.geometry`), nodes to a thousandth of a pixel."""
        rows, cols = self.nodes_px.shape[:2]
        points = [[round(float(x), 3), round(float(y), 3)] for x, y in self.nodes_px.reshape(-1, 2)]
        return {"rows": rows, "cols": cols, "interpolation": "spline", "points_px": points}


def _eye_mesh(grid: DotGrid, dots_photo: Array, homography: Array, rectangle: Array) -> PhotoMesh:
    back = np.asarray(np.linalg.inv(homography), np.float64)
    low, span = dots_photo.min(axis=0), np.maximum(np.ptp(dots_photo, axis=0), 1.0)
    scaled = (dots_photo - low) / span
    residual = grid.centres_px - apply_homography(back, dots_photo)

    def fit(keep: NDArray[np.bool_]) -> RBFInterpolator:
        return RBFInterpolator(scaled[keep], residual[keep], kernel="thin_plate_spline", smoothing=SMOOTHING, degree=3)

    spline = fit(np.ones(len(scaled), dtype=bool))
    misses = []
    for index in range(len(scaled)):
        others = np.arange(len(scaled)) != index
        misses.append(fit(others)(scaled[index : index + 1])[0] - residual[index])
    rows, cols = 2 * grid.rows - 1, 2 * grid.cols - 1
    u, v = np.meshgrid(np.linspace(0.0, 1.0, cols), np.linspace(0.0, 1.0, rows))
    top_left, top_right, _, bottom_left = rectangle
    photo = (top_left + u[..., None] * (top_right - top_left) + v[..., None] * (bottom_left - top_left)).reshape(-1, 2)
    nodes = apply_homography(back, photo) + spline((photo - low) / span)
    rms = float(np.sqrt(np.mean(np.sum(np.asarray(misses) ** 2, axis=1))))
    return PhotoMesh(nodes_px=nodes.reshape(rows, cols, 2), predicted_px=rms)


def screen_meshes(geometry: ScreenGeometry, grids: Mapping[Eye, DotGrid]) -> dict[Eye, PhotoMesh]:
    """Each eye's mesh (steps 1 to 3 of the module docstring) over `geometry`'s common rectangle."""
    return {
        eye: _eye_mesh(grids[eye], geometry.dots_photo[eye], matrix, geometry.rectangle_photo)
        for eye, matrix in geometry.homographies.items()
    }
