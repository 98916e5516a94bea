"""Editing: retargeting by DOF name, time warps (monotone, frame-exact) and motion warps."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from authoring.animation.retarget import prefix_rename, retarget
from authoring.animation.tracks import Animation, Track
from authoring.animation.warp import motion_warp, scale_time, warp_time
from authoring.errors import AnimationError
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from tests.authoring.animation.samples import grasp


def test_retarget_to_the_gripper_keeps_names_and_clamps_with_a_report() -> None:
    grip = load_model("gripper")
    out, report = retarget(grasp(), grip)
    assert report.missing == () and report.extra == () and set(report.mapped) == set(grip.dofs.names)
    clamped = {c.dof: c for c in report.clamped}
    assert "r_index_flexion3" in clamped  # the fist flexes the DIP 72 deg, the gripper stops at 60
    c = clamped["r_thumb_flexion3"]
    assert c.keys == 1 and c.first_s == c.last_s == pytest.approx(0.4) and c.max_excess_rad > 0
    lo, hi = grip.dofs.limits()
    for j, name in enumerate(grip.dofs.names):
        assert np.all(out.dofs[name].values_rad >= lo[j]) and np.all(out.dofs[name].values_rad <= hi[j])
    Kinematics(grip).tips(out.frames(grip).dofs_rad)  # the same animation drives the gripper


def test_retarget_reports_missing_and_extra_and_renames() -> None:
    anim = grasp()
    tracks = dict(anim.dofs)
    tracks["r_elbow_flexion"] = Track(times_s=np.array([0.0]), values_rad=np.array([0.1]))
    del tracks["r_wrist_pivot"]
    odd = Animation(model="hand-right", fps=anim.fps, frame_count=anim.frame_count, dofs=tracks, root=anim.root)
    _, report = retarget(odd, load_model("hand-right"))
    assert report.missing == ("r_wrist_pivot",) and report.extra == ("r_elbow_flexion",)
    left = load_model("hand-left")
    out, report = retarget(anim, left, rename=prefix_rename(tuple(anim.dofs), "r_", "l_"))
    assert report.missing == () and report.extra == ()
    right = load_model("hand-right")
    np.testing.assert_allclose(out.frames(left).dofs_rad, anim.frames(right).dofs_rad)


@given(factor=st.floats(0.3, 3.0), frames=st.integers(4, 120))
def test_scale_time_is_frame_exact(factor: float, frames: int) -> None:
    anim = grasp(frames=frames)
    out, report = scale_time(anim, factor)
    assert out.frame_count == report.new_frames
    # the nearest whole number of frame intervals (a tie such as 67 * 1.5 may go either way in floats)
    assert abs((out.frame_count - 1) - (frames - 1) * factor) <= 0.5 + 1e-9
    assert out.fps == anim.fps
    assert max(float(t.times_s[-1]) for t in out.dofs.values()) == pytest.approx(
        out.duration_s, abs=1e-12
    )  # the last key lands on the last frame
    hand = load_model("hand-right")
    t_new = out.frame_times()
    np.testing.assert_allclose(
        out.sample(hand, t_new).dofs_rad, anim.sample(hand, t_new / report.scale).dofs_rad, atol=1e-9
    )


def test_scale_time_refuses_what_cannot_be_shown() -> None:
    with pytest.raises(AnimationError, match="time scale 0.5: the animation would last less than one frame"):
        scale_time(grasp(frames=2), 0.5)
    with pytest.raises(AnimationError, match="time scale -1.0: expected a positive factor"):
        scale_time(grasp(), -1.0)


def test_warp_curve_is_monotone_and_frame_exact() -> None:
    anim = grasp()
    hand = load_model("hand-right")
    out, report = warp_time(anim, [(0.0, 0.0), (0.8, 0.2), (1.5, 0.9), (1.73, 1.0)])
    assert report.new_frames == round(1.73 * 50) + 1 == out.frame_count
    assert out.duration_s == pytest.approx((out.frame_count - 1) / 50)
    assert 0 <= report.min_speed < report.max_speed  # monotone: never runs backwards
    j = hand.dofs.index("r_index_flexion1")
    values = out.frames(hand).dofs_rad[:, j]
    assert values[0] == pytest.approx(anim.frames(hand).dofs_rad[0, j])
    assert values[-1] == pytest.approx(anim.frames(hand).dofs_rad[-1, j])
    peak_new = out.frame_times()[np.argmax(values)]
    assert peak_new > 0.4 * 1.0 + 0.3  # the fist (old 0.4 s) comes later: the first part is slowed down
    root = out.frames(hand).positions_m[:, 0]
    assert np.all(np.diff(root) >= -1e-12)  # the root, moving one way, never runs backwards


def test_warp_with_a_flat_part_holds_the_pose() -> None:
    hand = load_model("hand-right")
    out, report = warp_time(grasp(), [(0.0, 0.0), (0.2, 0.4), (0.6, 0.4), (1.0, 1.0)], curve="linear")
    assert report.min_speed == 0.0
    held = out.sample(hand, [0.3, 0.4, 0.5]).dofs_rad
    np.testing.assert_allclose(held, np.repeat(held[:1], 3, axis=0), atol=1e-12)


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ([(0.0, 0.0), (0.5, 0.6), (1.0, 0.3)], "must not decrease"),
        ([(0.1, 0.0), (1.0, 1.0)], "first point's new time is 0.1 s; it must be 0"),
        ([(0.0, 0.0), (1.0, 1.5)], r"must lie within the animation, \[0, 1\] s"),
        ([(0.0, 0.0), (0.0, 1.0)], "must increase strictly"),
        ([(0.0, 0.0)], "at least two"),
    ],
)
def test_bad_warp_curves_are_refused(points: list[tuple[float, float]], message: str) -> None:
    with pytest.raises(AnimationError, match=message):
        warp_time(grasp(), points)


def test_motion_warp_passes_through_the_offsets_and_fades_smoothly() -> None:
    hand = load_model("hand-right")
    anim = grasp()
    name = "r_index_flexion1"
    j = hand.dofs.index(name)
    out, report = motion_warp(anim, [name], [(0.2, 0.0), (0.5, -0.3), (0.8, 0.0)], model=hand)
    t = anim.frame_times()
    delta = out.frames(hand).dofs_rad[:, j] - anim.frames(hand).dofs_rad[:, j]
    at = {round(x, 6): d for x, d in zip(t, delta, strict=True)}
    assert (
        at[0.2] == pytest.approx(0.0, abs=1e-12)
        and at[0.5] == pytest.approx(-0.3)
        and at[0.8] == pytest.approx(0.0, abs=1e-12)
    )
    assert np.all(np.abs(delta[t < 0.2]) < 1e-12) and np.all(np.abs(delta[t > 0.8]) < 1e-12)
    assert np.max(np.abs(np.diff(delta))) < 0.03  # smooth: no jump between frames
    other = hand.dofs.index("r_index_flexion2")
    np.testing.assert_allclose(out.frames(hand).dofs_rad[:, other], anim.frames(hand).dofs_rad[:, other])
    assert report.clamped_frames == {name: 0}


def test_motion_warp_clamps_to_limits_and_reports() -> None:
    hand = load_model("hand-right")
    out, report = motion_warp(grasp(), ["r_index_flexion2"], [(0.4, 1.0)], model=hand)
    assert report.clamped_frames["r_index_flexion2"] > 0
    assert np.max(out.dofs["r_index_flexion2"].values_rad) == pytest.approx(
        hand.dofs.dofs[hand.dofs.index("r_index_flexion2")].max_rad
    )
    with pytest.raises(AnimationError, match="dof 'r_elbow' is not in model 'hand-right'"):
        motion_warp(grasp(), ["r_elbow"], [(0.4, 1.0)], model=hand)
    with pytest.raises(AnimationError, match="two offsets at the same time"):
        motion_warp(grasp(), ["r_index_flexion2"], [(0.4, 1.0), (0.4, 0.0)])
