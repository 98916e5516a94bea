"""Marks in both eyes -> 3D points -> a sampled trajectory reprojected into both views."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.errors import TrackingError
from authoring.tracking.features import feature_points, sample_trajectory
from authoring.tracking.marks import Mark, MarkSet
from tests.authoring.geometry.synthetic import rig
from tests.authoring.tracking.movie import trajectory

MARKED = (0, 8, 20, 26, 40)


def _marks(frames: tuple[int, ...] = MARKED, noise_px: float = 0.0, right_missing: tuple[int, ...] = ()) -> MarkSet:
    left, right = rig(0)
    rng = np.random.default_rng(0)
    out = []
    for f in frames:
        xyz = trajectory(np.array([float(f)]))
        for eye, cam in (("left", left), ("right", right)):
            if eye == "right" and f in right_missing:
                continue
            uv = cam.project(xyz)[0] + rng.normal(0, noise_px, 2)
            out.append(Mark(feature="index_tip", frame=f, eye=eye, uv=(uv[0], uv[1])))  # type: ignore[arg-type]
    return MarkSet(marks=tuple(out))


def test_frames_marked_in_both_eyes_become_3d_points() -> None:
    left, right = rig(0)
    pts = feature_points(_marks(right_missing=(20,)), "index_tip", left, right)
    assert pts.frames.tolist() == [0, 8, 26, 40]
    np.testing.assert_allclose(pts.xyz, trajectory(pts.frames.astype(float)), atol=1e-9)
    assert pts.reprojection_px.max() < 1e-6


def test_noisy_marks_give_millimetre_points() -> None:
    left, right = rig(0)
    pts = feature_points(_marks(noise_px=0.5), "index_tip", left, right)
    err = np.linalg.norm(pts.xyz - trajectory(pts.frames.astype(float)), axis=1)
    # Two views, three unknowns: one degree of freedom left, so residuals well below the click noise.
    assert np.all(err < 0.015) and 0.01 < np.median(pts.reprojection_px) < 0.5


def test_the_trajectory_passes_through_the_marks_and_reprojects() -> None:
    left, right = rig(0)
    pts = feature_points(_marks(), "index_tip", left, right)
    frames = np.arange(0.0, 45.0, 0.5)
    traj = sample_trajectory(pts, frames, left, right)
    at_marks = np.isin(frames, MARKED)
    assert traj.is_mark.tolist() == at_marks.tolist()
    np.testing.assert_allclose(traj.xyz[at_marks], trajectory(frames[at_marks]), atol=1e-9)
    np.testing.assert_allclose(traj.uv_left, left.project(traj.xyz))
    np.testing.assert_allclose(traj.uv_right, right.project(traj.xyz))
    # A smooth motion sampled every 6-14 frames: the spline stays within a few mm of it in between.
    assert np.max(np.linalg.norm(traj.xyz - trajectory(frames), axis=1)[frames <= 40]) < 0.004
    assert traj.extrapolated.tolist() == (frames > 40).tolist()


def test_untrusted_marks_are_left_out_unless_asked() -> None:
    left, right = rig(0)
    marks = _marks()
    flagged = Mark(feature="index_tip", frame=20, eye="right", uv=(10.0, 10.0), source="lk", trusted=False, note="fb")
    marks = marks.with_marks([flagged])
    assert 20 not in feature_points(marks, "index_tip", left, right).frames
    with_all = feature_points(marks, "index_tip", left, right, include_untrusted=True)
    assert 20 in with_all.frames


def test_refusals() -> None:
    left, right = rig(0)
    with pytest.raises(TrackingError, match="feature 'thumb_tip': no trusted marks"):
        feature_points(_marks(), "thumb_tip", left, right)
    with pytest.raises(TrackingError, match=r"marked at frames \[0, 8\] but never in both eyes of one frame"):
        feature_points(_marks((0, 8), right_missing=(0, 8)), "index_tip", left, right)
    pts = feature_points(_marks(), "index_tip", left, right)
    with pytest.raises(TrackingError, match="expected one or more finite frames"):
        sample_trajectory(pts, [], left, right)


def test_marks_that_meet_behind_the_cameras_are_refused() -> None:
    left, right = rig(0)
    behind = np.array([[0.0, 0.05, 2.0]])  # the cameras sit at z ~ 0.8 looking towards -z
    marks = MarkSet(
        marks=tuple(
            Mark(feature="index_tip", frame=3, eye=eye, uv=tuple(cam.project(behind)[0]))  # type: ignore[arg-type]
            for eye, cam in (("left", left), ("right", right))
        )
    )
    with pytest.raises(TrackingError, match="feature 'index_tip' frame 3: the marks triangulate behind a camera"):
        feature_points(marks, "index_tip", left, right)
