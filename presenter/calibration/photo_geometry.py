"""Geometry from photographs: where each eye's dot grid landed, the screen rectangle both eyes can fill,
and each eye's `corners_px`.

    found = find_dots(photo, grid, where="left photo")           # (N, 2) photo pixels, in the grid's order
    result = screen_geometry({"left": found_l, "right": found_r}, {"left": grid_l, "right": grid_r},
                             camera=camera, aspect=16 / 9)
    result.corners_px["left"]                                    # (4, 2): TL, TR, BR, BL in the left buffer

1. The dots are found with OpenCV's blob detector and `findCirclesGrid` (symmetric grid, clustering:
   it copes with perspective); the grid's turn and mirroring (a rear projection is mirrored, a
   ceiling projector upside down) is told by its one larger dot, the buffer's top-left
   (`presenter.calibration.dot_grid`): of the four orders a found grid may be read in, the one that
   puts the largest corner dot first is the buffer's. A photo where the grid is not found is refused
   with how many dots the detector saw of how many.
2. The found points are undistorted with the camera's K and distortion (`camera_file`), so that the
   photo is a pinhole camera's: straight lines on the screen are straight in it.
3. Each eye's homography buffer -> photo is fitted to its dots (`cv2.findHomography`, least squares
   over all of them); its residuals are reported.
4. The common rectangle is the largest axis-aligned rectangle of the eye image's aspect inside both
   eyes' projected buffers (the intersection of two convex quadrilaterals), found as a linear
   program (centre x, y and half-height s, with each corner inside each edge of each quadrilateral),
   then centred where it could slide. Axis-aligned in the photo: the camera is to look square-on at
   the screen, its rows level (a tilted camera gives a rectangle that is a trapezoid on the screen).
5. Each eye's `corners_px` is its inverse homography of the rectangle's corners, top-left first
   (the top-left as the camera, i.e. the subject, sees it), in the buffer's pixels (pixel edges at
   whole numbers): it includes the projector's mirroring; the rig copy names a mirrored landing with
   mirror_h and gives the mirrored picture's corners, clockwise, and sets mirror_v, offset_px and scale
   neutral (`presenter.calibration.procedure.rig_corners`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

from presenter.calibration.camera_file import CameraIntrinsics
from presenter.calibration.dot_grid import DotGrid
from presenter.errors import CalibrationError
from presenter.media.frames import Eye

__all__ = ["ScreenGeometry", "apply_homography", "common_rectangle", "find_dots", "screen_geometry"]

Array = NDArray[np.float64]


def _detector(grid: DotGrid, photo_shape: tuple[int, ...]) -> Any:
    blobs: Any = cv2  # the stubs lack the blob detector's factory and parameters
    params = blobs.SimpleBlobDetector_Params()
    params.blobColor = 255
    params.filterByArea = True
    params.minArea = 6.0
    params.maxArea = float(photo_shape[0] * photo_shape[1]) / (grid.cols * grid.rows)
    params.filterByCircularity = True
    params.minCircularity = 0.5
    params.filterByInertia = True
    params.minInertiaRatio = 0.2
    params.filterByConvexity = True
    params.minConvexity = 0.8
    return blobs.SimpleBlobDetector_create(params)


def _grey(photo: NDArray[np.uint8], where: str) -> NDArray[np.uint8]:
    if photo.dtype != np.uint8 or photo.ndim not in (2, 3) or min(photo.shape[:2]) < 16:
        raise CalibrationError(f"{where}: expected an 8-bit image of at least 16x16 pixels")
    if photo.ndim == 2:
        return photo
    return np.asarray(cv2.cvtColor(photo, cv2.COLOR_RGB2GRAY), dtype=np.uint8)


def _dot_area(labels: NDArray[np.int32], stats: NDArray[np.int32], point: Array) -> int:
    x, y = (int(round(v)) for v in point)
    label = int(labels[min(max(y, 0), labels.shape[0] - 1), min(max(x, 0), labels.shape[1] - 1)])
    return int(stats[label, cv2.CC_STAT_AREA]) if label > 0 else 0


def find_dots(photo: NDArray[np.uint8], grid: DotGrid, *, where: str) -> Array:
    """The photo's dot centres (photo pixels, (0, 0) the top-left pixel's centre) in `grid.centres_px`'s order."""
    grey = _grey(photo, where)
    detector = _detector(grid, grey.shape)
    flags = cv2.CALIB_CB_SYMMETRIC_GRID | cv2.CALIB_CB_CLUSTERING
    found, centres = cv2.findCirclesGrid(grey, (grid.cols, grid.rows), flags=flags, blobDetector=detector)
    if not found:
        seen = len(detector.detect(grey))
        raise CalibrationError(f"{where}: the dot grid was not found: {seen} dots seen of {grid.cols * grid.rows} "
                               f"({grid.cols} x {grid.rows}); is the whole grid in the photo, in focus, brighter "
                               "than the screen around it?")  # fmt: skip
    points = centres.reshape(grid.rows, grid.cols, 2).astype(np.float64)
    _, binary = cv2.threshold(cv2.GaussianBlur(grey, (5, 5), 0), 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(binary)
    labels, stats = np.asarray(labels, np.int32), np.asarray(stats, np.int32)
    orders = (points, points[::-1], points[:, ::-1], points[::-1, ::-1])
    areas = [_dot_area(labels, stats, order[0, 0]) for order in orders]
    best = int(np.argmax(areas))
    others = sorted(areas[:best] + areas[best + 1 :])
    if areas[best] < 1.5 * others[-1]:
        raise CalibrationError(f"{where}: the grid's larger top-left dot was not told apart (corner dots of "
                               f"{', '.join(map(str, sorted(areas)))} pixels): is the photo sharp?")  # fmt: skip
    ordered: Array = orders[best].reshape(-1, 2)
    return ordered


def apply_homography(matrix: Array, points: Array) -> Array:
    """(N, 2) points through a 3x3 homography."""
    homogeneous = np.column_stack([points, np.ones(len(points))]) @ matrix.T
    mapped: Array = homogeneous[:, :2] / homogeneous[:, 2:3]
    return mapped


def _half_planes(quad: Array) -> tuple[Array, Array]:
    """(normals (4, 2), offsets (4,)) with normal . p <= offset inside the convex quadrilateral."""
    centre = quad.mean(axis=0)
    edges = np.roll(quad, -1, axis=0) - quad
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    offsets = np.einsum("ij,ij->i", normals, quad)
    inside = normals @ centre <= offsets
    sign = np.where(inside, 1.0, -1.0)
    return normals * sign[:, None], offsets * sign


def common_rectangle(quads: list[Array], aspect: float) -> Array:
    """The largest axis-aligned rectangle of width / height `aspect` inside every convex quadrilateral
    ((4, 2) each), centred where it could slide: its corners TL, TR, BR, BL (y down)."""
    rows, bounds = [], []
    for quad in quads:
        normals, offsets = _half_planes(quad)
        for (nx, ny), offset in zip(normals, offsets, strict=True):
            for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):  # corner = (cx + sx * aspect * s, cy + sy * s)
                rows.append([nx, ny, nx * sx * aspect + ny * sy])
                bounds.append(offset)
    a_ub, b_ub = np.array(rows), np.array(bounds)

    def solve(objective: list[float], extra: Sequence[tuple[list[float], float]] = ()) -> Array:
        a = np.vstack([a_ub, *[row for row, _ in extra]]) if extra else a_ub
        b = np.concatenate([b_ub, [bound for _, bound in extra]]) if extra else b_ub
        solved = linprog(objective, A_ub=a, b_ub=b, bounds=[(None, None), (None, None), (0, None)], method="highs")
        if not solved.success:
            raise CalibrationError(f"the eyes' projected buffers have no common rectangle ({solved.message})")
        return np.asarray(solved.x, dtype=np.float64)

    s = solve([0.0, 0.0, -1.0])[2] * (1.0 - 1e-9)
    if s <= 0:
        raise CalibrationError("the two eyes' projected buffers do not overlap in the photos")
    keep = ([0.0, 0.0, -1.0], -s)
    cx = (solve([1.0, 0.0, 0.0], [keep])[0] + solve([-1.0, 0.0, 0.0], [keep])[0]) / 2
    at_x = ([1.0, 0.0, 0.0], cx)
    not_below = ([-1.0, 0.0, 0.0], -cx)
    cy = (solve([0.0, 1.0, 0.0], [keep, at_x, not_below])[1] + solve([0.0, -1.0, 0.0], [keep, at_x, not_below])[1]) / 2
    half_w = aspect * s
    return np.array([[cx - half_w, cy - s], [cx + half_w, cy - s], [cx + half_w, cy + s], [cx - half_w, cy + s]])


@dataclass(frozen=True, slots=True, kw_only=True)
class ScreenGeometry:
    homographies: dict[Eye, Array]  # buffer pixels -> undistorted photo pixels
    rectangle_photo: Array  # (4, 2) TL, TR, BR, BL in the undistorted photo
    corners_px: dict[Eye, Array]  # (4, 2) each: where the eye image's corners go in that eye's buffer
    residuals_px: dict[Eye, float]  # rms distance of the dots from their homography's, photo pixels
    dots_photo: dict[Eye, Array]  # (N, 2) each: the found dots, undistorted, in the grid's order


def _undistorted(points: Array, camera: CameraIntrinsics | None) -> Array:
    if camera is None:
        return points
    ideal = cv2.undistortPoints(points.reshape(-1, 1, 2), camera.K, camera.distortion, P=camera.K)
    result: Array = ideal.reshape(-1, 2).astype(np.float64)
    return result


def screen_geometry(
    dots: Mapping[Eye, Array], grids: Mapping[Eye, DotGrid], *, camera: CameraIntrinsics | None, aspect: float
) -> ScreenGeometry:
    """Steps 2 to 5 of the module docstring, from each eye's found dots (`find_dots`)."""
    homographies: dict[Eye, Array] = {}
    residuals: dict[Eye, float] = {}
    undistorted: dict[Eye, Array] = {}
    quads = []
    for eye, found in dots.items():
        grid = grids[eye]
        ideal = undistorted[eye] = _undistorted(found, camera)
        fitted, _ = cv2.findHomography(grid.centres_px, ideal, 0)
        if fitted is None:
            raise CalibrationError(f"{eye} photo: no homography fits its dots (are they in a line?)")
        matrix = homographies[eye] = np.asarray(fitted, dtype=np.float64)
        residuals[eye] = float(
            np.sqrt(np.mean(np.sum((apply_homography(matrix, grid.centres_px) - ideal) ** 2, axis=1)))
        )
        width, height = grid.size_px
        quads.append(apply_homography(matrix, np.array([[0, 0], [width, 0], [width, height], [0, height]], float)))
    rectangle = common_rectangle(quads, aspect)
    corners = {
        eye: apply_homography(np.asarray(np.linalg.inv(matrix), np.float64), rectangle)
        for eye, matrix in homographies.items()
    }
    return ScreenGeometry(homographies=homographies, rectangle_photo=rectangle, corners_px=corners,
                          residuals_px=residuals, dots_photo=undistorted)  # fmt: skip
