"""Zoom and pan, the orthographic views, overlays (epipolar lines, residuals, marks) and wrist drags."""

from __future__ import annotations

import numpy as np
import pytest

from authoring import project as projects
from authoring.geometry.camera import Camera
from authoring.geometry.epipolar import epipolar_distance
from authoring.model.model import Pose
from authoring.workbench import actions, gizmo, overlays
from authoring.workbench.labels import GAP_PX, overlap, place_labels
from authoring.workbench.target import CalibrationObject
from authoring.workbench.views import ImageView, OrthoFrame, Rect
from tests.authoring.workbench.synthetic import NAMES, OBJECT, SIZE, cameras, feature_xyz

PANEL = Rect(x=10.0, y=40.0, w=400.0, h=250.0)


def test_image_and_window_coordinates_are_inverse_and_zoom_keeps_the_cursor_point() -> None:
    view = ImageView(zoom=1.0, pan_px=(0.0, 0.0))
    uv = np.array([[0.0, 0.0], [319.0, 239.0], [100.25, 50.5]])
    np.testing.assert_allclose(view.to_image(PANEL, SIZE, view.to_window(PANEL, SIZE, uv)), uv, atol=1e-12)
    # fitted and centred: the scale fits the height, the image's outer corners meet the panel's top and bottom
    assert view.scale(PANEL, SIZE) == pytest.approx(250 / 240)
    assert view.origin(PANEL, SIZE)[1] == pytest.approx(PANEL.y)
    cursor = (200.0, 100.0)
    under = view.to_image(PANEL, SIZE, cursor)[0]
    zoomed = view.zoom_at(PANEL, SIZE, cursor, 4.0)
    assert zoomed.zoom == 4.0
    np.testing.assert_allclose(zoomed.to_image(PANEL, SIZE, cursor)[0], under, atol=1e-9)
    assert view.zoom_at(PANEL, SIZE, cursor, 1e6).zoom == 64.0  # clamped
    moved = view.panned(5, -3)
    np.testing.assert_allclose(moved.to_window(PANEL, SIZE, uv) - view.to_window(PANEL, SIZE, uv), [[5, -3]] * 3)


def test_the_orthographic_views_look_from_the_front_side_and_top() -> None:
    frame = OrthoFrame.around([[-0.1, 0, 0], [0.1, 0.05, 0.02]])
    panel = Rect(x=0.0, y=0.0, w=200.0, h=200.0)
    up, right, near = [0.0, 0.05, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.05]
    front = frame.project("front", panel, [up, right])
    assert front[0][1] < 100 and front[1][0] > 100  # y up, x right
    side = frame.project("side", panel, [near])
    assert side[0][0] > frame.project("side", panel, [[0, 0, 0]])[0][0]  # z right
    top = frame.project("top", panel, [near])
    assert top[0][1] > frame.project("top", panel, [[0, 0, 0]])[0][1]  # z (towards the cameras) down
    assert np.all((front >= 0) & (front <= 200))
    assert OrthoFrame.around(np.zeros((0, 3))).half_m == 0.1


@pytest.mark.parametrize("k1", [0.0, -0.2])
def test_the_epipolar_curve_passes_through_the_true_match(k1: float) -> None:
    left, right = cameras()
    if k1:
        right = Camera(image_size=right.image_size, fov_deg=right.fov_deg, principal_point=right.principal_point,
                       euler_deg=right.euler_deg, position=right.position, k1=k1)  # fmt: skip
    xyz = feature_xyz(2)
    uv_left = tuple(left.project(xyz)[0])
    curve = overlays.epipolar_curve(left, right, uv_left)
    match = right.project(xyz)[0]
    assert len(curve) == overlays.EPIPOLAR_SAMPLES
    assert np.min(np.linalg.norm(curve - match, axis=1)) < 2.0  # sampled: a point within a sample step
    # every sample lies on the epipolar line (in undistorted pixels)
    assert np.max(epipolar_distance(left, right, np.repeat([uv_left], len(curve), axis=0), curve)) < 1e-6


def test_overlays_show_matches_residuals_marks_and_a_pending_click() -> None:
    project = projects.Project(source=projects.SourceMovie(image_size=SIZE))
    for e, eye in enumerate(("left", "right")):
        for xyz in OBJECT[:8]:
            project = actions.add_match(project, eye, xyz, cameras()[e].project(xyz)[0] + np.array([0.5, 0.0]))
    target = CalibrationObject(names=NAMES, xyz=OBJECT, source="OBJECT.json")
    before = overlays.calibration_shapes(project, "left", target)
    assert [s.kind for s in before].count("circle") == 8 and not [s for s in before if s.kind == "line"]
    assert [s.text for s in before if s.kind == "text"] == list(NAMES[:8])
    project = actions.calibrate_eye(actions.calibrate_eye(project, "left")[0], "right")[0]
    after = overlays.calibration_shapes(project, "left", target, residual_scale=10.0)
    lines = [s for s in after if s.kind == "line"]
    assert len(lines) == 8 and len([s for s in after if s.kind == "cross"]) == len(OBJECT)
    residuals = np.asarray(project.cameras["left"]["residuals_uv_px"])
    np.testing.assert_allclose(np.subtract(lines[0].points[1], lines[0].points[0]), 10 * residuals[0])
    project = actions.mark(project, "tip", 3, "left", (100.0, 80.0))
    shapes = overlays.feature_shapes(project, "right", 3, {}, pending=("left", (100.0, 80.0)))
    assert [s.kind for s in shapes] == ["polyline"] and shapes[0].color == overlays.COLORS["epipolar"]
    marked = overlays.feature_shapes(project, "left", 3, {}, pending=("left", (100.0, 80.0)))
    assert [s.kind for s in marked] == ["circle", "text", "cross"] and marked[1].text == "tip"


def test_drags_move_the_wrist_in_the_camera_frame() -> None:
    camera = cameras()[0]
    pose = Pose(position_m=np.array([0.0, 0.0, 0.0]), dofs_rad=np.zeros(0))
    before = camera.project(pose.position_m)[0]
    moved = gizmo.drag_root(camera, pose, (10.0, -4.0), "move")
    np.testing.assert_allclose(camera.project(moved.position_m)[0] - before, [10.0, -4.0], atol=0.05)
    assert camera.depth(moved.position_m)[0] == pytest.approx(camera.depth(pose.position_m)[0])
    deeper = gizmo.drag_root(camera, pose, (0.0, -20.0), "depth")
    assert camera.depth(deeper.position_m)[0] > camera.depth(pose.position_m)[0]
    np.testing.assert_allclose(camera.project(deeper.position_m)[0], before, atol=1e-6)  # along the viewing ray
    turned = gizmo.drag_root(camera, pose, (90.0, 0.0), "rotate")
    angle = 2 * np.degrees(np.arccos(abs(turned.quaternion_wxyz[0])))
    assert angle == pytest.approx(45.0) and np.allclose(turned.position_m, 0)
    stepped = gizmo.apply_six_dof(camera, pose, [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.5, speed_m_s=0.1)
    np.testing.assert_allclose(stepped.position_m, camera.R.T @ [0.05, 0, 0], atol=1e-12)
    goal = gizmo.point_at_depth(camera, (100.0, 50.0), 0.55)
    np.testing.assert_allclose(camera.project(goal)[0], [100.0, 50.0], atol=1e-9)
    assert camera.depth(goal)[0] == pytest.approx(0.55)


def test_labels_of_points_close_together_are_placed_apart_and_inside_the_view() -> None:
    rng = np.random.default_rng(3)
    anchors = [(200.0 + float(dx), 150.0 + float(dy)) for dx, dy in rng.uniform(-2, 2, size=(12, 2))]
    sizes = [(float(w), 13.0) for w in rng.uniform(20, 90, size=12)]
    view = Rect(x=10.0, y=20.0, w=400.0, h=300.0)
    boxes = place_labels(anchors, sizes, view)
    for i, (a, (w, h)) in enumerate(zip(boxes, sizes, strict=True)):
        assert (a[2] - a[0], a[3] - a[1]) == pytest.approx((w, h))
        assert view.x <= a[0] and view.y <= a[1] and a[2] <= view.x + view.w and a[3] <= view.y + view.h
        assert not any(overlap(a, b) for b in boxes[:i])
    assert boxes[0] == (anchors[0][0] + GAP_PX, anchors[0][1] - GAP_PX - 13.0, anchors[0][0] + GAP_PX + sizes[0][0],
                        anchors[0][1] - GAP_PX)  # the first where labels usually are: up-right  # fmt: skip
    # at a view's corner the labels go where there is room: down and left of a point at the top right
    corner = place_labels([(405.0, 22.0)] * 3, [(50.0, 13.0)] * 3, view)
    assert all(view.x <= b[0] and view.y <= b[1] and b[2] <= 410.0 for b in corner)
