"""What is drawn over the eye images in each mode, as plain shapes in image pixels.

The GUI maps the shapes' points through the view's zoom and pan and draws them; computing them here,
from the project and the library's geometry, keeps the drawing testable without a window:

- calibration: each match (circle and the object point's name), its residual vector (predicted minus
  clicked, scaled for visibility) once the eye is calibrated, and every object point projected
  through the calibrated camera (small crosses: where the next clicks belong);
- features: each feature's trajectory (its 3D spline reprojected) with the current frame's sample,
  the marks of the current frame (manual, propagated, untrusted), and the epipolar line in this view
  of a click waiting for its match in the other view (`epipolar_lines`; with lens distortion the
  line is sampled and redistorted, so it follows the image);
- pose: the model's tips projected, the goals of the snapped tips, and a line from each tip to its goal.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from authoring.geometry import projection as pj
from authoring.geometry.camera import Camera
from authoring.geometry.epipolar import epipolar_lines
from authoring.project import Project
from authoring.tracking.features import Trajectory
from authoring.tracking.marks import Eye
from authoring.workbench.target import CalibrationObject

__all__ = ["COLORS", "Shape", "calibration_shapes", "epipolar_curve", "feature_shapes", "pose_shapes"]

Array = NDArray[np.float64]
Color = tuple[float, float, float, float]
ShapeKind = Literal["line", "polyline", "circle", "dot", "cross", "text"]
COLORS: dict[str, Color] = {
    "match": (0.2, 1.0, 0.3, 1.0), "residual": (1.0, 0.25, 0.2, 1.0), "projected": (0.3, 0.8, 1.0, 0.9),
    "manual": (0.2, 1.0, 0.3, 1.0), "lk": (1.0, 0.8, 0.2, 1.0), "untrusted": (1.0, 0.2, 0.2, 1.0),
    "epipolar": (1.0, 0.3, 1.0, 0.9), "trajectory": (0.3, 0.8, 1.0, 0.8), "selected": (1.0, 1.0, 0.3, 1.0),
    "tip": (1.0, 0.6, 0.1, 1.0), "goal": (0.2, 1.0, 1.0, 1.0),
}  # fmt: skip
EPIPOLAR_SAMPLES = 64


@dataclass(frozen=True, slots=True, kw_only=True)
class Shape:
    """One thing to draw: `points` in image pixels (window pixels in the orthographic views); a text's
    point is the one it labels (the GUI places it beside, clear of the other labels: `labels`)."""

    kind: ShapeKind
    points: tuple[tuple[float, float], ...]
    color: Color
    size: float = 4.0
    text: str = ""


def _pts(array: Array) -> tuple[tuple[float, float], ...]:
    return tuple((float(u), float(v)) for u, v in np.asarray(array, dtype=np.float64).reshape(-1, 2))


def calibration_shapes(
    project: Project, eye: Eye, target: CalibrationObject | None, *, residual_scale: float = 10.0
) -> list[Shape]:
    """Matches, residual vectors and projected object points of `eye` (see the module docstring)."""
    shapes: list[Shape] = []
    corr = project.correspondences.get(eye)
    camera = project.camera(eye)
    if camera is not None and target is not None:
        for uv in camera.project(target.xyz):
            shapes.append(Shape(kind="cross", points=_pts(uv), color=COLORS["projected"], size=3.0))
    if corr is None:
        return shapes
    record = project.cameras.get(eye, {})
    residuals = np.asarray(record.get("residuals_uv_px", []), dtype=np.float64).reshape(-1, 2)
    current = camera is not None and len(residuals) == len(corr.uv)
    for i, (xyz, uv) in enumerate(zip(corr.xyz, corr.uv, strict=True)):
        index = None if target is None else target.index_of(xyz)
        label = str(i + 1) if index is None else target.names[index]  # type: ignore[union-attr]
        shapes.append(Shape(kind="circle", points=_pts(uv), color=COLORS["match"], size=5.0))
        shapes.append(Shape(kind="text", points=_pts(uv), color=COLORS["match"], text=label))
        if current:
            end = uv + residual_scale * residuals[i]
            shapes.append(Shape(kind="line", points=_pts(np.stack([uv, end])), color=COLORS["residual"], size=2.0))
    return shapes


def epipolar_curve(source: Camera, target: Camera, uv: tuple[float, float]) -> Array:
    """The epipolar line in `target` of pixel `uv` in `source`, as (K, 2) image pixels across the
    target image (distortion applied, so it overlays the recorded image); empty if it misses it."""
    a, b, c = epipolar_lines(source, target, np.array([uv]))[0]
    width, height = target.image_size
    # where the undistorted line crosses the image rectangle, then sampled between the crossings
    corners = []
    if abs(b) > 1e-12:
        for u in (-0.5, width - 0.5):
            corners.append((u, -(a * u + c) / b))
    if abs(a) > 1e-12:
        for v in (-0.5, height - 0.5):
            corners.append((-(b * v + c) / a, v))
    inside = [
        p for p in corners if -0.5 - 1e-6 <= p[0] <= width - 0.5 + 1e-6 and -0.5 - 1e-6 <= p[1] <= height - 0.5 + 1e-6
    ]
    if len(inside) < 2:
        return np.zeros((0, 2))
    start, end = (
        np.array(inside[0]),
        np.array(max(inside, key=lambda p: np.hypot(p[0] - inside[0][0], p[1] - inside[0][1]))),
    )
    line: NDArray[np.float64] = start + np.linspace(0.0, 1.0, EPIPOLAR_SAMPLES)[:, None] * (end - start)
    if not target.has_distortion:
        return line
    pp = np.asarray(target.principal_point)
    normalised = (line - pp) / target.focal_xy_px
    rays = np.column_stack([normalised, np.ones(len(normalised))])
    return np.asarray(
        pj.project_camera_points(rays, target.focal_px, pp, target.distortion, target.pixel_aspect), dtype=np.float64
    )


def feature_shapes(
    project: Project, eye: Eye, frame: int, trajectories: Mapping[str, Trajectory | str], *,
    selected: str | None = None, pending: tuple[Eye, tuple[float, float]] | None = None,
) -> list[Shape]:  # fmt: skip
    """Trajectories, the frame's marks and a pending click's epipolar line in `eye`."""
    shapes: list[Shape] = []
    for name, traj in trajectories.items():
        if isinstance(traj, str):
            continue
        curve = traj.uv_left if eye == "left" else traj.uv_right
        color = COLORS["selected"] if name == selected else COLORS["trajectory"]
        shapes.append(Shape(kind="polyline", points=_pts(curve), color=color, size=1.5))
        here = np.flatnonzero(np.isclose(traj.frames, frame))
        if here.size:
            shapes.append(Shape(kind="dot", points=_pts(curve[here[0]]), color=color, size=3.0))
    for m in project.marks.marks:
        if m.frame != frame or m.eye != eye:
            continue
        kind = "untrusted" if not m.trusted else m.source
        shapes.append(Shape(kind="circle", points=_pts(np.array(m.uv)), color=COLORS[kind], size=6.0))
        shapes.append(Shape(kind="text", points=_pts(np.array(m.uv)), color=COLORS[kind], text=m.feature))
    if pending is not None:
        source_eye, uv = pending
        if source_eye == eye:
            shapes.append(Shape(kind="cross", points=_pts(np.array(uv)), color=COLORS["epipolar"], size=6.0))
        else:
            source, target = project.camera(source_eye), project.camera(eye)
            if source is not None and target is not None:
                curve = epipolar_curve(source, target, uv)
                if len(curve):
                    shapes.append(Shape(kind="polyline", points=_pts(curve), color=COLORS["epipolar"], size=1.5))
    return shapes


def pose_shapes(camera: Camera, tips_xyz: Mapping[str, Array], goals: Mapping[str, Array]) -> list[Shape]:
    """The model's tips (crosses), the snapped tips' goals (circles) and tip-to-goal lines in one eye."""
    shapes: list[Shape] = []
    for tip, xyz in tips_xyz.items():
        uv = camera.project(xyz)[0]
        shapes.append(Shape(kind="cross", points=_pts(uv), color=COLORS["tip"], size=5.0))
        if tip in goals:
            goal = camera.project(goals[tip])[0]
            shapes.append(Shape(kind="circle", points=_pts(goal), color=COLORS["goal"], size=6.0))
            shapes.append(Shape(kind="line", points=_pts(np.stack([uv, goal])), color=COLORS["goal"], size=1.5))
    return shapes
