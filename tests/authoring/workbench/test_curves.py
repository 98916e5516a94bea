"""The curve view's geometry and hit-testing, its edits (keys in value and time, values scaled, a
handle's tangent by tension, continuity or bias) and the window's warps of the project's animation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from authoring import project as projects
from authoring.animation.interpolate import key_tangents
from authoring.animation.tracks import Track
from authoring.animation.warp import motion_warp, parse_points, warp_time
from authoring.errors import AnimationError
from authoring.model.library import load_model
from authoring.model.model import Pose
from authoring.workbench import curve_edits, posing, warps
from authoring.workbench.animation_section import section_of, with_section
from authoring.workbench.curve_view import (
    HANDLE_PX,
    MIN_FRAMES,
    ZOOM_PER_NOTCH,
    CurveFrame,
    CurveSpan,
    Pick,
    handles,
    keys_in_box,
    moving_tracks,
    nice_step,
    pan,
    pick,
    zoom,
)
from authoring.workbench.views import Rect
from tests.authoring.workbench.synthetic import FRAMES, SIZE

MODEL = load_model("hand-right")
DOF = "r_wrist_flexion"
FPS = 25.0
RECT = Rect(x=100.0, y=50.0, w=600.0, h=300.0)


def _project(values: dict[int, float]) -> projects.Project:
    """Every DOF keyed at the frames of `values`, DOF's value there as given."""
    project = projects.Project(source=projects.SourceMovie(movie="m.mkv", fps=FPS, frame_count=FRAMES, image_size=SIZE))
    index = MODEL.dofs.names.index(DOF)
    for frame, value in values.items():
        dofs = MODEL.dofs.rest().copy()
        dofs[index] = value
        project = posing.set_key(project, MODEL, frame, Pose(dofs_rad=dofs))
    return project


def _track(project: projects.Project) -> Track:
    return curve_edits.track_of(project, DOF)


def test_the_frame_maps_frames_and_values_to_pixels_and_back() -> None:
    track = _track(_project({0: 0.0, 4: 0.5, 8: -0.2}))
    frame = CurveFrame.around(track, fps=FPS, frame_count=FRAMES, rect=RECT)
    assert frame.last_frame == 8 > FRAMES - 1  # a key past the movie's frames is shown too
    xy = frame.to_window([0, 8], [frame.low, frame.high])
    np.testing.assert_allclose(xy, [[RECT.x, RECT.y + RECT.h], [RECT.x + RECT.w, RECT.y]])  # corners
    assert frame.to_data((float(xy[0, 0]) + 3 * frame.px_per_frame, 200.0))[0] == pytest.approx(3.0)
    assert frame.to_data(tuple(frame.to_window([4], [0.5])[0]))[1] == pytest.approx(0.5)
    curve = frame.curve(track)
    assert RECT.y < curve[:, 1].min() and curve[:, 1].max() < RECT.y + RECT.h  # the margin keeps it inside


def test_a_frame_around_several_tracks_holds_them_all_and_only_moving_ones_are_overviewed() -> None:
    a = Track(times_s=np.array([0.0, 0.2]), values_rad=np.array([0.0, 1.0]))
    b = Track(times_s=np.array([0.0, 0.4]), values_rad=np.array([-0.5, -0.5]))
    frame = CurveFrame.around([a, b], fps=FPS, frame_count=FRAMES, rect=RECT)
    assert frame.low < -0.5 and frame.high > 1.0 and frame.last_frame == 10  # b's last key, past the movie
    assert list(moving_tracks({"a": a, "b": b})) == ["a"]


def test_handles_lie_along_each_keys_tangent_and_are_picked_before_nothing() -> None:
    track = _track(_project({0: 0.0, 4: 0.5, 8: -0.2}))
    frame = CurveFrame.around(track, fps=FPS, frame_count=FRAMES, rect=RECT)
    ends = handles(frame, track)
    inc, out = key_tangents(track.times_s, track.values_rad, track.interpolation)
    keys = frame.to_window([0, 4, 8], track.values_rad)
    for side, tangent in (("in", inc), ("out", out)):
        offset = ends[side] - keys  # type: ignore[index]
        np.testing.assert_allclose(np.hypot(offset[:, 0], offset[:, 1]), HANDLE_PX)
        slope = [
            frame.slope_to((f, v), side, tuple(e))
            for f, v, e in zip([0, 4, 8], track.values_rad, ends[side], strict=True)
        ]  # type: ignore[arg-type, index]
        np.testing.assert_allclose(slope, tangent, atol=1e-9)
        assert (np.sign(offset[:, 0]) == (1 if side == "out" else -1)).all()
    assert (
        pick(frame, track, tuple(keys[1] + 2)) == pick(frame, track, tuple(keys[1]))
        and pick(frame, track, tuple(keys[1])).kind == "key"
    )  # type: ignore[union-attr, arg-type]
    hit = pick(frame, track, tuple(ends["out"][1] + 1))  # type: ignore[arg-type]
    assert hit is not None and (hit.kind, hit.frame) == ("out", 4)
    assert pick(frame, track, (RECT.x + 300.0, RECT.y + 5.0)) is None
    linear = Track(times_s=track.times_s, values_rad=track.values_rad, interpolation="linear")
    assert pick(frame, linear, tuple(ends["out"][1])) is None  # a linear track has no handles  # type: ignore[arg-type]


def test_a_box_selects_the_keys_inside_it() -> None:
    track = _track(_project({0: 0.0, 4: 0.5, 8: -0.2}))
    frame = CurveFrame.around(track, fps=FPS, frame_count=FRAMES, rect=RECT)
    keys = frame.to_window([0, 4, 8], track.values_rad)
    assert keys_in_box(frame, track, (keys[1, 0] + 5, keys[1, 1] + 5, keys[1, 0] - 5, keys[1, 1] - 5)) == (
        4,
    )  # corners reversed
    assert keys_in_box(frame, track, (RECT.x - 1, RECT.y, RECT.x + RECT.w, RECT.y + RECT.h)) == (0, 4, 8)


def test_keys_move_in_value_and_time_and_scale_in_value() -> None:
    project = _project({0: 0.0, 4: 0.5, 8: -0.2})
    moved = _track(curve_edits.drag_keys(project, DOF, [4], 2, 0.1))
    np.testing.assert_allclose(moved.times_s * FPS, [0, 6, 8])
    np.testing.assert_allclose(moved.values_rad, [0.0, 0.6, -0.2])
    root = section_of(curve_edits.drag_keys(project, DOF, [4], 2, 0.1)).animation.root  # type: ignore[union-attr]
    np.testing.assert_allclose(root.times_s * FPS, [0, 4, 8])  # type: ignore[union-attr]  # only the DOF's keys moved
    both = _track(curve_edits.offset_values(project, DOF, [0, 8], -0.1))
    np.testing.assert_allclose(both.values_rad, [-0.1, 0.5, -0.3])
    scaled = _track(curve_edits.scale_values(project, DOF, [4, 8], 2.0))  # about their mean, 0.15
    np.testing.assert_allclose(scaled.values_rad, [0.0, 0.85, -0.55])
    with pytest.raises(AnimationError, match="expected keyed frames"):
        curve_edits.offset_values(project, DOF, [3], 0.1)
    with pytest.raises(AnimationError, match="land on one frame"):
        curve_edits.drag_keys(project, DOF, [4], 4, 0.0)  # onto the key at 8
    with pytest.raises(AnimationError, match="factor >= 0"):
        curve_edits.scale_values(project, DOF, [4, 8], -1.0)


@pytest.mark.parametrize("parameter", ["tension", "continuity", "bias"])
def test_a_dragged_handle_gives_its_key_that_tangent_through_one_parameter(parameter: str) -> None:
    project = _project({0: 0.0, 4: 0.5, 8: 0.1})
    before = _track(project)
    _, out = key_tangents(before.times_s, before.values_rad, before.interpolation)
    wanted = 0.7 * out[1] + (0.3 if parameter == "tension" else -0.5)  # within reach of each parameter
    edited = _track(curve_edits.set_tangent(project, DOF, 4, "out", wanted, parameter))  # type: ignore[arg-type]
    assert edited.interpolation == "kochanek-bartels"
    solved = edited.per_key(parameter)  # the dragged key's alone: the others keep theirs (0)
    assert -1.0 <= solved[1] <= 1.0 and solved[1] != 0.0 and solved[0] == solved[2] == 0.0
    assert all(getattr(edited, p) == 0.0 for p in curve_edits.TANGENT_PARAMETERS if p != parameter)
    inc, out = key_tangents(edited.times_s, edited.values_rad, "kochanek-bartels", tension=edited.tension,
                            continuity=edited.continuity, bias=edited.bias)  # fmt: skip
    assert out[1] == pytest.approx(wanted)
    inc0, out0 = key_tangents(before.times_s, before.values_rad, before.interpolation)
    np.testing.assert_allclose([inc[[0, 2]], out[[0, 2]]], [inc0[[0, 2]], out0[[0, 2]]])  # the other handles stay
    np.testing.assert_allclose(edited.values_rad, before.values_rad)  # the keys stay where they are


def test_a_handle_out_of_reach_clamps_and_one_without_effect_is_refused() -> None:
    project = _project({0: 0.0, 4: 0.5, 8: 1.0})  # a straight line: the slopes each side of key 4 are equal
    steep = _track(curve_edits.set_tangent(project, DOF, 4, "in", 100.0, "tension"))
    np.testing.assert_array_equal(steep.per_key("tension"), [0.0, -1.0, 0.0])
    with pytest.raises(AnimationError, match="does not depend on bias"):
        curve_edits.set_tangent(project, DOF, 4, "out", 1.0, "bias")
    with pytest.raises(AnimationError, match="expected one of tension"):
        curve_edits.set_tangent(project, DOF, 4, "out", 1.0, "speed")  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", range(4))
def test_a_handle_dragged_on_a_track_of_per_key_values_changes_its_key_alone(seed: int) -> None:
    rng = np.random.default_rng(seed)
    project = curve_edits.set_parameters(_project({0: 0.0, 4: 0.5, 8: 0.1, 12: 0.6, 16: -0.2}), DOF, [0, 4, 8, 12, 16],
                                         tension=0.3, continuity=-0.2, bias=0.4)  # fmt: skip
    for frame, value in zip([0, 4, 8, 12, 16], rng.uniform(-0.6, 0.6, (5, 3)), strict=True):
        project = curve_edits.set_parameters(
            project, DOF, [frame], tension=value[0], continuity=value[1], bias=value[2]
        )
    before = _track(project)
    frame = int(rng.choice([4, 8, 12]))
    parameter = str(rng.choice(list(curve_edits.TANGENT_PARAMETERS)))
    i = frame // 4
    inc0, out0 = key_tangents(before.times_s, before.values_rad, "kochanek-bartels", tension=before.tension,
                              continuity=before.continuity, bias=before.bias)  # fmt: skip
    wanted = 0.8 * out0[i]
    edited = _track(curve_edits.set_tangent(project, DOF, frame, "out", wanted, parameter))  # type: ignore[arg-type]
    others = [k for k in range(5) if k != i]
    for name in curve_edits.TANGENT_PARAMETERS:
        np.testing.assert_array_equal(edited.per_key(name)[others], before.per_key(name)[others])
    assert edited.key_tcb(i) != before.key_tcb(i)
    inc, out = key_tangents(edited.times_s, edited.values_rad, "kochanek-bartels", tension=edited.tension,
                            continuity=edited.continuity, bias=edited.bias)  # fmt: skip
    np.testing.assert_allclose([inc[others], out[others]], [inc0[others], out0[others]])
    if abs(edited.per_key(parameter)[i]) < 1.0:  # not clamped
        assert out[i] == pytest.approx(wanted)


def test_typed_parameters_set_the_chosen_keys_alone() -> None:
    project = _project({0: 0.0, 4: 0.5, 8: 0.1, 12: 0.6})
    both = _track(curve_edits.set_parameters(project, DOF, [4, 12], tension=0.5))
    assert both.interpolation == "kochanek-bartels"  # a catmull-rom track is all zero: the others stay so
    np.testing.assert_array_equal(both.per_key("tension"), [0.0, 0.5, 0.0, 0.5])
    assert both.continuity == both.bias == 0.0
    again = _track(curve_edits.set_parameters(with_track(project, both), DOF, [4], bias=-0.3, tension=0.1))
    np.testing.assert_array_equal(again.per_key("tension"), [0.0, 0.1, 0.0, 0.5])
    np.testing.assert_array_equal(again.per_key("bias"), [0.0, -0.3, 0.0, 0.0])
    with pytest.raises(AnimationError, match=r"tension = 1.5: expected a value in \[-1, 1\]"):
        curve_edits.set_parameters(project, DOF, [4], tension=1.5)
    with pytest.raises(AnimationError, match="expected one or more of tension"):
        curve_edits.set_parameters(project, DOF, [4], speed=0.5)
    with pytest.raises(AnimationError, match="expected keyed frames"):
        curve_edits.set_parameters(project, DOF, [5], tension=0.5)


def with_track(project: projects.Project, track: Track) -> projects.Project:
    anim = section_of(project).animation
    assert anim is not None
    return with_section(project, replace(section_of(project), animation=replace(anim, dofs={**anim.dofs, DOF: track})))


def test_the_windows_warps_are_the_commands_warps_on_the_projects_keys() -> None:
    project = _project({0: 0.0, 4: 0.5, 8: 0.1})
    anim = section_of(project).animation
    assert anim is not None
    warped, report = warps.time_warp_keys(project, "0:0,0.5:0.1,1:0.32")
    expected, _ = warp_time(anim, [(0, 0), (0.5, 0.1), (1, 0.32)])
    got = section_of(warped).animation
    assert got is not None and got.frame_count == expected.frame_count == report.new_frames
    np.testing.assert_allclose(got.dofs[DOF].values_rad, expected.dofs[DOF].values_rad)
    linear, _ = warps.time_warp_keys(project, "0:0,1:0.32", linear=True)
    assert section_of(linear).animation.frame_count == expected.frame_count  # type: ignore[union-attr]
    moved, motion = warps.motion_warp_keys(project, [DOF], "0.04:0,0.16:0.2,0.3:0", MODEL)
    expected, _ = motion_warp(anim, [DOF], [(0.04, 0), (0.16, 0.2), (0.3, 0)], model=MODEL)
    np.testing.assert_allclose(section_of(moved).animation.dofs[DOF].values_rad, expected.dofs[DOF].values_rad)  # type: ignore[union-attr]
    assert motion.max_offset_rad == pytest.approx(0.2)
    with pytest.raises(AnimationError, match="warp curve '0:0,x': expected A:B pairs"):
        warps.time_warp_keys(project, "0:0,x")
    with pytest.raises(AnimationError, match="motion warp offsets '': expected A:B pairs"):
        warps.motion_warp_keys(project, [DOF], "", MODEL)
    assert parse_points(" 0:0, 1:2 ,", "curve") == [(0.0, 0.0), (1.0, 2.0)]


def test_a_drag_on_a_key_moves_the_selection_and_on_a_handle_sets_the_tangent() -> None:
    project = _project({0: 0.0, 4: 0.5, 8: 0.1})
    frame = CurveFrame.around(_track(project), fps=FPS, frame_count=FRAMES, rect=RECT)
    start = tuple(frame.to_window([4], [0.5])[0])
    end = tuple(frame.to_window([5.2], [0.6])[0])  # 1.2 frames later: one whole frame
    both = _track(curve_edits.drag_edit(project, DOF, frame, Pick(kind="key", frame=4), (4, 8), start, end, "tension"))  # type: ignore[arg-type]
    np.testing.assert_allclose(both.times_s * FPS, [0, 5, 9])
    np.testing.assert_allclose(both.values_rad, [0.0, 0.6, 0.2])
    alone = _track(curve_edits.drag_edit(project, DOF, frame, Pick(kind="key", frame=4), (0,), start, end, "tension"))  # type: ignore[arg-type]
    np.testing.assert_allclose(alone.values_rad, [0.0, 0.6, 0.1])  # not among the selected: that key alone
    to = tuple(frame.to_window([5], [0.5 - 0.2 / FPS])[0])  # the out handle along -0.2 rad/s
    handle = _track(curve_edits.drag_edit(project, DOF, frame, Pick(kind="out", frame=4), (), start, to, "bias"))  # type: ignore[arg-type]
    _, out = key_tangents(handle.times_s, handle.values_rad, "kochanek-bartels", bias=handle.bias)
    assert handle.per_key("bias")[1] != 0.0 and out[1] == pytest.approx(-0.2)


def test_grid_steps_are_one_two_or_five_times_a_power_of_ten() -> None:
    assert [nice_step(x) for x in (0.013, 0.2, 0.21, 3.0, 7.0, 10.0, 44.0)] == [0.02, 0.2, 0.5, 5.0, 10.0, 10.0, 50.0]
    assert nice_step(0.0) == 1.0


def test_the_wheel_zooms_about_the_pointer_in_frames_or_in_values_and_a_drag_pans() -> None:
    frame = CurveFrame.around(_track(_project({0: 0.0, 4: 0.5, 8: -0.2})), fps=FPS, frame_count=FRAMES, rect=RECT)
    at = (float(frame.to_window([2.0], [0.0])[0, 0]), float(frame.to_window([0.0], [0.3])[0, 1]))
    wider = CurveFrame.of(zoom(frame, at, 2), fps=FPS, rect=RECT)
    assert wider.last_frame - wider.first_frame == pytest.approx(8 / ZOOM_PER_NOTCH**2)
    assert (wider.low, wider.high) == (frame.low, frame.high)  # the values kept
    assert wider.to_data(at) == pytest.approx(frame.to_data(at))  # the pointer's frame and value stay under it
    assert wider.px_per_frame == pytest.approx(frame.px_per_frame * ZOOM_PER_NOTCH**2)
    taller = CurveFrame.of(zoom(frame, at, 1, values=True), fps=FPS, rect=RECT)
    assert taller.high - taller.low == pytest.approx((frame.high - frame.low) / ZOOM_PER_NOTCH)
    assert (taller.first_frame, taller.last_frame) == (0.0, 8.0) and taller.to_data(at) == pytest.approx(
        frame.to_data(at)
    )
    back = CurveFrame.of(zoom(wider, at, -2), fps=FPS, rect=RECT)
    np.testing.assert_allclose([back.first_frame, back.last_frame], [frame.first_frame, frame.last_frame])  # out again
    deepest = CurveFrame.of(zoom(frame, at, 100), fps=FPS, rect=RECT)
    assert deepest.last_frame - deepest.first_frame == pytest.approx(MIN_FRAMES)
    moved = CurveFrame.of(pan(wider, at, (at[0] + 30.0, at[1] - 20.0)), fps=FPS, rect=RECT)
    assert moved.to_data((at[0] + 30.0, at[1] - 20.0)) == pytest.approx(wider.to_data(at))  # dragged along
    assert moved.px_per_frame == pytest.approx(wider.px_per_frame) and moved.px_per_value == pytest.approx(
        wider.px_per_value
    )
    assert CurveFrame.of(frame.span, fps=FPS, rect=RECT) == frame and isinstance(frame.span, CurveSpan)


def test_picks_and_key_drags_follow_the_zoom() -> None:
    project = _project({0: 0.0, 4: 0.5, 8: 0.1})
    track = _track(project)
    whole = CurveFrame.around(track, fps=FPS, frame_count=FRAMES, rect=RECT)
    about = tuple(whole.to_window([2], [0.0])[0])  # zoomed about frame 2, value 0: key 4 moves on the screen
    wide = CurveFrame.of(zoom(whole, about, 3), fps=FPS, rect=RECT)
    frame = CurveFrame.of(zoom(wide, about, 3, values=True), fps=FPS, rect=RECT)
    key4 = tuple(frame.to_window([4], [0.5])[0])
    assert np.hypot(*(np.subtract(key4, whole.to_window([4], [0.5])[0]))) > 50.0
    assert pick(frame, track, key4) == Pick(kind="key", frame=4) and pick(whole, track, key4) is None
    end = tuple(frame.to_window([5.0], [0.55])[0])
    moved = _track(curve_edits.drag_edit(project, DOF, frame, Pick(kind="key", frame=4), (), key4, end, "tension"))
    np.testing.assert_allclose(moved.times_s * FPS, [0, 5, 8])
    np.testing.assert_allclose(moved.values_rad, [0.0, 0.55, 0.1])  # the value under the pointer at the zoom
