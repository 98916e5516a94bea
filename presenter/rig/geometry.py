"""An eye's geometry in a rig: `corners_px` (a homography) or `mesh` (a grid of control points), read
and checked; the compositor draws them (`presenter.gpu.warp`).

    [eyes.left]
    corners_px = [[12.0, 4.5], [1010.0, 0.0], [1024.0, 768.0], [0.0, 760.0]]   # TL, TR, BR, BL
    # or
    mesh = "left-mesh.json"                                                      # beside the rig file

Both are in the pixels of the eye's REGION of its buffer (all of it for one eye per buffer, its half
in side-by-side, top-bottom and spanning dual-projector): origin at the region's top-left corner, x
right, y down, pixel edges at whole numbers. They say where the picture's corners (or grid nodes)
land: the picture as the eye's `mirror_h` / `mirror_v` leave it (without mirrors the image's own
top-left, top-right, bottom-right, bottom-left; with `mirror_h` the picture's top-left shows the
image's top-right). The corners or nodes replace `offset_px` and `scale` (which must stay at their
defaults), and the combined modes (row-, column-interleaved, checkerboard, anaglyph: one screen for
both eyes) take no geometry.

A mesh file is JSON, written by any tool:

    {"rows": 3, "cols": 4, "interpolation": "bilinear",
     "points_px": [[x, y], ...]}          # rows * cols nodes, row-major, top row first

the picture's (u, v) = (i / (cols - 1), j / (rows - 1)) landing at `points_px[j * cols + i]`, and
between nodes `bilinear` (per cell) or `spline` (Catmull-Rom through the nodes).

Refused, in one line naming the rig file, the key and the rule: four corners that are not a convex
quadrilateral going clockwise as seen on the buffer (top-left, top-right, bottom-right, bottom-left:
a self-intersecting, non-convex, reversed or degenerate quad folds the image), a corner outside
+-16384 px (and, once the region is known, further than the region's own size outside it); a mesh
file that is not such an object, with a node missing (`null`) or the wrong count, a folded cell (a
cell whose four nodes break the corners' rule), more than `MAX_MESH_NODES` nodes or a side of fewer
than 2.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from presenter.errors import RigError
from protocol.errors import ErrorCode, ValidationError
from protocol.schema import Float, Maybe, Text, TupleOf, load_json

__all__ = [
    "CORNERS_PX",
    "MAX_MESH_BYTES",
    "MAX_MESH_NODES",
    "MESH_FILE",
    "Interpolation",
    "Mesh",
    "Point",
    "check_eye_geometry",
    "check_mode_geometry",
    "outside_region",
    "quad_fold",
    "read_mesh",
    "region_size",
]

Point = tuple[float, float]
Interpolation = Literal["bilinear", "spline"]
INTERPOLATIONS: tuple[Interpolation, ...] = get_args(Interpolation)

_MAX_PX = 16384.0
MAX_MESH_NODES = 129 * 129  # a 128 x 128-cell grid: far finer than any projector's warp needs
MAX_MESH_BYTES = 4_000_000
_CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")
QUAD_RULE = "a convex quadrilateral, clockwise on the buffer, of at least 1 px^2 (no fold of the image)"

CORNERS_PX = Maybe(
    TupleOf(
        TupleOf(Float(-_MAX_PX, _MAX_PX), 2, min_items=2), 4, min_items=4,
        rule=f"four [x, y] (top-left, top-right, bottom-right, bottom-left) in the eye region's pixels, "
        f"each within +-{_MAX_PX:g}",
    ),
    says_null=False,
)  # fmt: skip
MESH_FILE = Maybe(Text(1, 4096, rule="a mesh file (JSON), relative to the rig file"), says_null=False)


def quad_fold(points: Sequence[Point]) -> str | None:
    """Why four points (top-left, top-right, bottom-right, bottom-left; y down) fold the image, or
    None: each turn must be clockwise as seen on the buffer (a positive cross product in y-down
    pixels) and the quad at least 1 px^2; that rules out self-intersecting, non-convex, reversed and
    degenerate quads."""
    turns = []
    for index in range(4):
        (x0, y0), (x1, y1), (x2, y2) = points[index - 1], points[index], points[(index + 1) % 4]
        turns.append((x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1))
    area = 0.5 * sum(points[i][0] * points[(i + 1) % 4][1] - points[(i + 1) % 4][0] * points[i][1] for i in range(4))
    if area < 0 and all(turn < 0 for turn in turns):
        return "they go counter-clockwise (a mirror is mirror_h / mirror_v, not the corners' order)"
    bad = [_CORNER_NAMES[i] for i, turn in enumerate(turns) if turn <= 0]
    if bad:
        return f"it folds at the {', '.join(bad)} corner"
    if area < 1.0:
        return f"its area is {area:g} px^2"
    return None


def _refuse(key: str, allowed: str) -> None:
    raise ValidationError(f"field '{key}': expected {allowed}", code=ErrorCode.OUT_OF_RANGE, field=key, allowed=allowed)


def check_eye_geometry(
    corners_px: tuple[Point, ...] | None, mesh: str | None, *, offset_px: Point, scale: float
) -> None:
    """The rules of one eye's table that involve its geometry keys (ValidationError naming the key)."""
    if corners_px is None and mesh is None:
        return
    key = "corners_px" if corners_px is not None else "mesh"
    if corners_px is not None and mesh is not None:
        _refuse("mesh", "no mesh where corners_px is set (one geometry per eye)")
    if offset_px != (0.0, 0.0) or scale != 1.0:
        _refuse(key, f"no {key} with offset_px or scale set ({key} places the image itself: move its corners)")
    if corners_px is not None:
        fold = quad_fold(corners_px)
        if fold is not None:
            _refuse("corners_px", f"{QUAD_RULE}: {fold}")


COMBINED_MODES = ("row-interleaved", "column-interleaved", "checkerboard", "anaglyph")


def region_size(mode: str, dual_projector: str, size_px: tuple[int, int] | None) -> tuple[int, int] | None:
    """The size of each eye's region of a buffer of `size_px` in `mode` (as presenter.gpu.screen_regions
    lays them out; the right eye's half of an odd size is one pixel more), None where the size is not
    known before a window opens (fullscreen at the monitor's mode)."""
    if size_px is None:
        return None
    width, height = size_px
    if mode == "side-by-side" or (mode == "dual-projector" and dual_projector == "spanning"):
        return width - width // 2, height
    if mode == "top-bottom":
        return width, height - height // 2
    return width, height


def outside_region(points: Sequence[Point], size: tuple[int, int]) -> str | None:
    """The first point further outside a region of `size` than its own width or height, as the rule
    it breaks, or None."""
    width, height = size
    for x, y in points:
        if not (-width <= x <= 2.0 * width and -height <= y <= 2.0 * height):
            return (f"points within the eye region's own size outside it (x in [{-width}, {2 * width}], y in "
                    f"[{-height}, {2 * height}] for its {width}x{height} px), not [{x:g}, {y:g}]")  # fmt: skip
    return None


def check_mode_geometry(mode: str, dual_projector: str, size_px: tuple[int, int] | None,
                        eyes: Sequence[tuple[str, tuple[Point, ...] | None, str | None]]) -> None:  # fmt: skip
    """The rules of the geometry keys that involve the output (ValidationError naming the eye's key):
    no geometry in the combined modes, corners within reach of the eye's region. `eyes`: (name,
    corners_px, mesh) per eye."""
    size = region_size(mode, dual_projector, size_px)
    for name, corners_px, mesh in eyes:
        key = "corners_px" if corners_px is not None else "mesh" if mesh is not None else None
        if key is not None and mode in COMBINED_MODES:
            _refuse(f"eyes.{name}.{key}", f"no {key} for [output] mode = {mode!r} (both eyes share the screen's "
                    "pixels), or a mode with a region per eye")  # fmt: skip
        far = None if corners_px is None or size is None else outside_region(corners_px, size)
        if far is not None:
            _refuse(f"eyes.{name}.corners_px", far)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Mesh:
    """A mesh file's grid (see the module docstring); compared by identity (caches key on it)."""

    source: str
    rows: int
    cols: int
    interpolation: Interpolation
    points_px: tuple[Point, ...]  # rows * cols, row-major

    def node(self, row: int, col: int) -> Point:
        return self.points_px[row * self.cols + col]


def read_mesh(path: str | os.PathLike[str], where: str) -> Mesh:
    """Read and check a mesh file; RigError starting with `where` (the rig file and key) and naming
    the file and the rule. Read once per file version (the rig check and the compositor both ask)."""
    stat = _stat(Path(path), where)
    return _read_mesh(str(path), where, stat)


def _stat(path: Path, where: str) -> tuple[int, int]:
    try:
        info = path.stat()
    except OSError as exc:
        raise RigError(f"{where}: mesh file '{path}': {exc.strerror}") from exc
    return info.st_mtime_ns, info.st_size


@functools.lru_cache(maxsize=8)
def _read_mesh(path: str, where: str, _version: tuple[int, int]) -> Mesh:
    def refuse(rule: str) -> RigError:
        return RigError(f"{where}: mesh file '{path}': {rule}")

    data = load_json(Path(path), f"{where}: mesh file", error=RigError, max_bytes=MAX_MESH_BYTES)
    if not isinstance(data, dict) or set(data) - {"rows", "cols", "interpolation", "points_px"}:
        raise refuse('expected an object with keys "rows", "cols", "points_px" and "interpolation" only')
    rows, cols = data.get("rows"), data.get("cols")
    if not (type(rows) is int and type(cols) is int and rows >= 2 and cols >= 2 and rows * cols <= MAX_MESH_NODES):
        raise refuse(f"rows = {rows!r}, cols = {cols!r}: expected whole numbers >= 2, rows * cols <= {MAX_MESH_NODES}")
    interpolation = data.get("interpolation", "bilinear")
    if interpolation not in INTERPOLATIONS:
        raise refuse(f"interpolation = {interpolation!r}: expected one of {', '.join(INTERPOLATIONS)}")
    points = data.get("points_px")
    if not isinstance(points, list) or len(points) != rows * cols:
        count = len(points) if isinstance(points, list) else "no list"
        raise refuse(f"points_px has {count} nodes: expected rows * cols = {rows * cols} [x, y] pairs")
    nodes = []
    for index, point in enumerate(points):
        if not (isinstance(point, list) and len(point) == 2 and all(_finite(v) for v in point)):
            node = f"row {index // cols}, column {index % cols}"
            raise refuse(f"points_px[{index}] ({node}) = {point!r}: expected [x, y] within +-{_MAX_PX:g} (no holes)")
        nodes.append((float(point[0]), float(point[1])))
    mesh = Mesh(source=path, rows=rows, cols=cols, interpolation=interpolation, points_px=tuple(nodes))
    for row in range(rows - 1):
        for col in range(cols - 1):
            cell = (mesh.node(row, col), mesh.node(row, col + 1), mesh.node(row + 1, col + 1), mesh.node(row + 1, col))
            fold = quad_fold(cell)
            if fold is not None:
                raise refuse(f"the cell at row {row}, column {col}: expected {QUAD_RULE}: {fold}")
    return mesh


def _finite(value: object) -> bool:
    return type(value) in (int, float) and math.isfinite(value) and abs(value) <= _MAX_PX  # type: ignore[arg-type]
