"""The root's curves in the curve view: its position's axes as tracks of metres shown in millimetres
(fitted, zoomed and gridded in that unit), its orientation as unwrapped Euler angles, and the
edits of a root axis's keys (in value: that axis alone; in time: the whole root key)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from authoring import project as projects
from authoring.animation.tracks import RootTrack
from authoring.errors import AnimationError
from authoring.model.library import load_model
from authoring.model.model import Pose
from authoring.workbench import curve_edits, posing
from authoring.workbench.animation_section import ROOT, section_of
from authoring.workbench.curve_view import (
    DEGREES,
    MILLIMETRES,
    MIN_SHOWN,
    CurveFrame,
    Pick,
    keys_in_box,
    pan,
    pick,
    zoom,
)
from authoring.workbench.root_curves import axis_track, euler_curves, euler_rad, owner, unit_of
from authoring.workbench.views import Rect
from tests.authoring.workbench.synthetic import FRAMES, SIZE

MODEL = load_model("hand-right")
FPS = 25.0
RECT = Rect(x=100.0, y=50.0, w=600.0, h=300.0)
POSITIONS = {0: [0.01, 0.02, 0.3], 4: [0.03, 0.05, 0.32], 8: [0.02, -0.01, 0.31]}  # frame: metres
EULER_DEG = {0: [10.0, 20.0, 30.0], 4: [-15.0, 5.0, 80.0], 8: [5.0, -10.0, 140.0]}  # frame: scipy 'xyz' degrees


def _quaternion(frame: int) -> np.ndarray:
    x, y, z, w = Rotation.from_euler("xyz", EULER_DEG[frame], degrees=True).as_quat()
    return np.array([w, x, y, z])


def _project() -> projects.Project:
    """Every DOF and the root keyed at the frames of POSITIONS; the DOFs at rest."""
    project = projects.Project(source=projects.SourceMovie(movie="m.mkv", fps=FPS, frame_count=FRAMES, image_size=SIZE))
    for frame, position in POSITIONS.items():
        pose = Pose(position_m=np.array(position), quaternion_wxyz=_quaternion(frame), dofs_rad=MODEL.dofs.rest())
        project = posing.set_key(project, MODEL, frame, pose)
    return project


def _root(project: projects.Project) -> RootTrack:
    anim = section_of(project).animation
    assert anim is not None and anim.root is not None
    return anim.root


def test_a_root_axis_is_a_track_of_its_metres_shown_in_millimetres() -> None:
    root = _root(_project())
    track = axis_track(root, "root y")
    np.testing.assert_allclose(track.times_s * FPS, list(POSITIONS))
    np.testing.assert_allclose(track.values_rad, [p[1] for p in POSITIONS.values()])
    assert track.interpolation == root.position_interpolation
    assert (unit_of("root z"), unit_of("root orientation"), unit_of("r_wrist_flexion")) == (
        MILLIMETRES,
        DEGREES,
        DEGREES,
    )
    assert (owner("root x"), owner("root orientation"), owner("r_wrist_flexion")) == (ROOT, ROOT, "r_wrist_flexion")
    np.testing.assert_allclose(curve_edits.track_of(_project(), "root y").values_rad, track.values_rad)


def test_a_view_of_millimetres_fits_zooms_and_pans_in_its_unit() -> None:
    track = axis_track(_root(_project()), "root y")
    frame = CurveFrame.around(track, fps=FPS, frame_count=FRAMES, rect=RECT, unit=MILLIMETRES)
    assert frame.unit == MILLIMETRES and frame.low < -0.01 and frame.high > 0.05  # the metres, with a margin
    x, y = frame.to_window([4], [0.05])[0]
    assert pick(frame, track, (x, y)) == Pick(kind="key", frame=4)
    assert pick(frame, track, (x + 20.0, y), radius_px=30.0) == Pick(kind="key", frame=4)  # no handles to pick
    assert keys_in_box(frame, track, (x - 5, y - 5, x + 5, y + 5)) == (4,)
    flat = CurveFrame.around(axis_track(_root(_project()), "root x").take([0]), fps=FPS, frame_count=2, rect=RECT,
                             unit=MILLIMETRES)  # fmt: skip
    assert (flat.high - flat.low) * 1000.0 == pytest.approx(5.0 * (1 + 2 * 0.12))  # a flat curve: 5 mm and margins
    deepest = frame
    for _ in range(60):
        deepest = CurveFrame.of(zoom(deepest, (x, y), 5, values=True), fps=FPS, rect=RECT)
    assert (deepest.high - deepest.low) * 1000.0 == pytest.approx(MIN_SHOWN)  # 0.01 mm across at the most
    assert deepest.unit == MILLIMETRES and pan(frame, (x, y), (x, y + 30.0)).unit == MILLIMETRES


def test_the_orientation_is_drawn_as_its_euler_angles_and_unwrapped() -> None:
    root = _root(_project())
    np.testing.assert_allclose(np.degrees(euler_rad(root, np.array(list(EULER_DEG)) / FPS)), list(EULER_DEG.values()),
                               atol=1e-6)  # fmt: skip
    frames, angles = euler_curves(root, fps=FPS, last_frame=10, first_frame=-2.3)
    assert frames[0] == -3.0 and frames[-1] == 10.0 and set(range(-3, 11)) <= set(frames.tolist())
    inside = frames >= 0
    again = euler_rad(root, frames[inside] / FPS)
    np.testing.assert_allclose(angles[inside], again, atol=1e-9)  # before frame 0 it holds: unwrapped alike
    turning = RootTrack(times_s=np.array([0.0, 1.0]), positions_m=np.zeros((2, 3)),
                        quaternions_wxyz=[[1.0, 0.0, 0.0, 0.0], [math.cos(1.5), 0.0, 0.0, math.sin(1.5)]],
                        orientation_interpolation="slerp")  # fmt: skip  # 172 degrees about z, past 180 it must not jump
    spun = RootTrack(times_s=np.array([0.0, 1.0, 2.0]), positions_m=np.zeros((3, 3)),
                     quaternions_wxyz=[turning.quaternions_wxyz[0], turning.quaternions_wxyz[1],
                                       [math.cos(3.0), 0.0, 0.0, math.sin(3.0)]],
                     orientation_interpolation="slerp")  # fmt: skip  # on to 344 degrees
    _, z = euler_curves(spun, fps=10.0, last_frame=20)
    assert np.degrees(z[-1, 2]) == pytest.approx(math.degrees(6.0)) and np.all(np.diff(z[:, 2]) > 0)
    assert np.max(np.abs(np.diff(z[:, 2]))) < math.radians(10.0)


def test_a_root_axiss_keys_move_in_that_axis_alone_and_in_time_as_whole_root_keys() -> None:
    project = _project()
    before = _root(project)
    moved = _root(curve_edits.offset_values(project, "root y", [4, 8], 0.002))
    expected = before.positions_m.copy()
    expected[1:, 1] += 0.002
    np.testing.assert_allclose(moved.positions_m, expected)
    np.testing.assert_array_equal(moved.quaternions_wxyz, before.quaternions_wxyz)
    scaled = _root(curve_edits.scale_values(project, "root x", [0, 4], 0.0))
    np.testing.assert_allclose(scaled.positions_m[:2, 0], [0.02, 0.02])
    np.testing.assert_allclose(scaled.positions_m[2], before.positions_m[2])
    dragged = curve_edits.drag_keys(project, "root z", [4], 2, -0.01)
    root = _root(dragged)
    np.testing.assert_allclose(root.times_s * FPS, [0, 6, 8])
    np.testing.assert_allclose(root.positions_m[1], [0.03, 0.05, 0.31])  # z alone changed in value
    np.testing.assert_allclose(root.quaternions_wxyz[1], before.quaternions_wxyz[1])  # the orientation went with it
    anim = section_of(dragged).animation
    assert anim is not None and anim.dofs["r_wrist_flexion"].times_s.tolist() == [0.0, 4 / FPS, 8 / FPS]  # DOFs stay
    with pytest.raises(AnimationError, match="land on"):
        curve_edits.drag_keys(project, "root y", [4], 4, 0.0)


def test_a_drag_on_a_root_key_moves_it_by_the_millimetres_under_the_pointer() -> None:
    project = _project()
    track = curve_edits.track_of(project, "root y")
    frame = CurveFrame.around(track, fps=FPS, frame_count=FRAMES, rect=RECT, unit=MILLIMETRES)
    start = tuple(frame.to_window([4], [0.05])[0])
    end = tuple(frame.to_window([5], [0.05 + 0.0075])[0])
    moved = _root(curve_edits.drag_edit(project, "root y", frame, Pick(kind="key", frame=4), (), start, end, "tension"))
    np.testing.assert_allclose(moved.times_s * FPS, [0, 5, 8])
    np.testing.assert_allclose(moved.positions_m[1], [0.03, 0.0575, 0.32], atol=1e-12)


def test_the_root_positions_handles_have_no_parameters_to_set() -> None:
    project = _project()
    with pytest.raises(AnimationError, match="root's position has no tension"):
        curve_edits.set_tangent(project, "root x", 4, "out", 0.1, "tension")
    with pytest.raises(AnimationError, match="root's position has no tension"):
        curve_edits.set_parameters(project, "root x", [4], bias=0.5)
    with pytest.raises(AnimationError, match="no such DOF track"):
        curve_edits.track_of(project, "root orientation")  # drawn to look at, not edited
