"""An eye's geometry (`corners_px` or a mesh, `presenter.rig.geometry`) as the buffer pass samples it
(pure numpy, no GL).

The pass draws an eye's image by sampling it, per buffer pixel, at that pixel's image coordinate
`uv` ((0, 0) the image's top-left, (1, 1) its bottom-right). Without a geometry that is the
interpolated `image_uv` of the rectangle `image_px` (buffer.vert.glsl). With one:

- corners (a homography): `uv = q.xy / q.z`, `q = M * vec3(image_uv, 1)`, with M the inverse of the
  homography expressed in the coordinates of that same rectangle (`corner_matrix`). q is affine in
  the pixel, so it is made per vertex and interpolated exactly, and divided per fragment; corners
  equal to the rectangle give M = identity and the output without them, bit for bit.
- a mesh: `uv` read per pixel (texelFetch, no filtering) from a map of the eye's region made on the
  CPU when the settings are made (`mesh_map`): each pixel centre's mesh coordinate found by Newton's
  method from the mesh corners' homography; pixels where it does not come within 1e-3 px of the
  pixel centre, or falls outside the mesh, are background.

Outside [0, 1]^2 the picture is the background. Points are in region pixels, y down, pixel edges at
whole numbers (pixel centres at +0.5).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from presenter.rig.geometry import Mesh, Point

__all__ = [
    "OUTSIDE_UV",
    "MeshMap",
    "corner_matrix",
    "homography",
    "map_point",
    "mesh_map",
    "mesh_points",
    "picture_positions",
]

OUTSIDE_UV = -1.0  # what a mesh map holds where no image is
_UNIT_SQUARE = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
_NEWTON_STEPS = 30
_CONVERGED_PX = 1e-3


def homography(source: Sequence[Point], target: Sequence[Point]) -> np.ndarray:
    """The 3x3 projective map taking the four `source` points onto `target` (H[2, 2] = 1)."""
    rows: list[list[float]] = []
    values: list[float] = []
    for (x, y), (u, v) in zip(source, target, strict=True):
        rows.append([x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y])
        rows.append([0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y])
        values.extend((u, v))
    h = np.linalg.solve(np.asarray(rows), np.asarray(values))
    return np.append(h, 1.0).reshape(3, 3)


def map_point(matrix: np.ndarray, point: Point) -> Point:
    x, y, w = matrix @ np.array([point[0], point[1], 1.0])
    return float(x / w), float(y / w)


def _flip(mirror: tuple[bool, bool]) -> np.ndarray:
    """The affine map of a unit square flipped per mirrored axis (its own inverse)."""
    fx, fy = mirror
    return np.array([[-1.0 if fx else 1.0, 0.0, 1.0 if fx else 0.0], [0.0, -1.0 if fy else 1.0, 1.0 if fy else 0.0],
                     [0.0, 0.0, 1.0]])  # fmt: skip


def corner_matrix(corners_px: Sequence[Point], rect_px: tuple[float, float, float, float],
                  mirror: tuple[bool, bool]) -> np.ndarray:  # fmt: skip
    """M (see the module docstring): the buffer pass' image coordinate -> the image coordinate shown
    there, for `corners_px` (region pixels) and the unwarped rectangle `rect_px` (x, y of its
    top-left in region pixels, width, height) the vertex shader's `image_uv` is of, mirrored as
    `mirror` flips it."""
    x, y, width, height = rect_px
    square = [((cx - x) / width, (cy - y) / height) for cx, cy in corners_px]  # the corners in the rectangle's units
    forward = homography(_UNIT_SQUARE, square)
    flip = _flip(mirror)
    matrix: np.ndarray = flip @ np.linalg.inv(forward) @ flip
    normalised: np.ndarray = matrix / matrix[2, 2]
    return normalised


def _catmull_rom(t: np.ndarray) -> np.ndarray:
    """The four Catmull-Rom weights at `t` in [0, 1], shape t.shape + (4,)."""
    t2, t3 = t * t, t * t * t
    weights: np.ndarray = 0.5 * np.stack(
        [-t3 + 2 * t2 - t, 3 * t3 - 5 * t2 + 2, -3 * t3 + 4 * t2 + t, t3 - t2], axis=-1
    )
    return weights


def mesh_points(mesh: Mesh, uv: np.ndarray) -> np.ndarray:
    """Where the picture's points `uv` (..., 2) land in region pixels (..., 2): the mesh interpolated
    bilinearly per cell or by Catmull-Rom (the end nodes extended in a straight line); outside the
    grid the edge cells carry on (an extrapolation)."""
    nodes = np.asarray(mesh.points_px, dtype=float).reshape(mesh.rows, mesh.cols, 2)
    gx, gy = uv[..., 0] * (mesh.cols - 1), uv[..., 1] * (mesh.rows - 1)
    col = np.clip(np.floor(gx), 0, mesh.cols - 2).astype(int)
    row = np.clip(np.floor(gy), 0, mesh.rows - 2).astype(int)
    a, b = (gx - col)[..., None], (gy - row)[..., None]
    if mesh.interpolation == "bilinear":
        bilinear: np.ndarray = ((1 - a) * (1 - b) * nodes[row, col] + a * (1 - b) * nodes[row, col + 1]
                + (1 - a) * b * nodes[row + 1, col] + a * b * nodes[row + 1, col + 1])  # fmt: skip
        return bilinear
    padded = np.pad(nodes, ((1, 1), (1, 1), (0, 0)), mode="reflect", reflect_type="odd")  # 2 * end - next
    wx, wy = _catmull_rom(a[..., 0]), _catmull_rom(b[..., 0])
    out = np.zeros(uv.shape, dtype=float)
    for j in range(4):
        for i in range(4):
            out += (wy[..., j] * wx[..., i])[..., None] * padded[row + j, col + i]
    return out


def picture_positions(
    corners_px: Sequence[Point] | None, mesh: Mesh | None, size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """For a picture of `size` (width, height) filling its region: where each of its pixel centres
    lands in the region under the geometry (region pixels, y down), as two (height, width) float32
    arrays x and y: what undoes the warp of a read-back region (cv2.remap, pixel centres whole)."""
    width, height = size
    ys, xs = np.mgrid[0:height, 0:width].astype(float)
    uv = np.stack([(xs + 0.5) / width, (ys + 0.5) / height], axis=-1)
    if mesh is not None:
        points = mesh_points(mesh, uv)
    else:
        matrix = homography(_UNIT_SQUARE, corners_px or _UNIT_SQUARE)
        projected = np.concatenate([uv, np.ones((height, width, 1))], axis=-1) @ matrix.T
        points = projected[..., :2] / projected[..., 2:]
    return points[..., 0].astype(np.float32), points[..., 1].astype(np.float32)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MeshMap:
    """A mesh's image coordinate per pixel of its region: `uv` (height, width, 2) float32, top row
    first, OUTSIDE_UV where no image is; `drawn` the pixels holding some image (x, y, width, height
    in region pixels, y down; width 0 if none)."""

    uv: np.ndarray
    drawn: tuple[int, int, int, int]


@functools.lru_cache(maxsize=8)
def mesh_map(mesh: Mesh, region_size: tuple[int, int], mirror: tuple[bool, bool]) -> MeshMap:
    """The map of `mesh` over a region of `region_size` (made once per mesh, region and mirror)."""
    width, height = region_size
    ys, xs = np.mgrid[0:height, 0:width].astype(float)
    target = np.stack([xs + 0.5, ys + 0.5], axis=-1).reshape(-1, 2)
    corners = [mesh.node(0, 0), mesh.node(0, mesh.cols - 1), mesh.node(mesh.rows - 1, mesh.cols - 1),
               mesh.node(mesh.rows - 1, 0)]  # fmt: skip
    start = np.linalg.inv(homography(_UNIT_SQUARE, corners))
    guess = np.c_[target, np.ones(len(target))] @ start.T
    uv = guess[:, :2] / guess[:, 2:]
    active = np.arange(len(target))
    step = 1e-5
    for _ in range(_NEWTON_STEPS):
        at = uv[active]
        error = mesh_points(mesh, at) - target[active]
        still = np.hypot(error[:, 0], error[:, 1]) > _CONVERGED_PX * 1e-2
        active, at, error = active[still], at[still], error[still]
        if len(active) == 0:
            break
        du = (mesh_points(mesh, at + (step, 0.0)) - mesh_points(mesh, at)) / step
        dv = (mesh_points(mesh, at + (0.0, step)) - mesh_points(mesh, at)) / step
        det = du[:, 0] * dv[:, 1] - dv[:, 0] * du[:, 1]
        det = np.where(np.abs(det) < 1e-12, 1e-12, det)
        delta_u = (dv[:, 1] * error[:, 0] - dv[:, 0] * error[:, 1]) / det
        delta_v = (du[:, 0] * error[:, 1] - du[:, 1] * error[:, 0]) / det
        uv[active] = np.clip(at - np.c_[delta_u, delta_v], -0.5, 1.5)
    residual = np.hypot(*(mesh_points(mesh, uv) - target).T)
    shown = (residual <= _CONVERGED_PX) & np.all((uv >= 0.0) & (uv <= 1.0), axis=1)
    image_uv = uv @ _flip(mirror)[:2, :2].T + _flip(mirror)[:2, 2]
    result = np.where(shown[:, None], image_uv, OUTSIDE_UV).astype(np.float32).reshape(height, width, 2)
    rows, cols = np.nonzero(shown.reshape(height, width))
    drawn = (0, 0, 0, 0)
    if len(rows):
        drawn = (int(cols.min()), int(rows.min()), int(cols.max() - cols.min() + 1), int(rows.max() - rows.min() + 1))
    result.setflags(write=False)
    return MeshMap(uv=result, drawn=drawn)
