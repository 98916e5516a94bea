"""The curve view and the window's warps under Xvfb: a key dragged in value and time, a handle dragged
to a tangent (that key's tension; on a track of per-key values the other keys keep theirs), two
selected keys' bias typed at once, keys box-selected and scaled and moved in value, the project's
animation warped by a curve and motion-warped, each undone and redone; the wheel zooms the view
about the pointer (ctrl: in value), a middle drag pans it, home and *Frame all* fit the curves again,
none of it an undo step, and a key dragged at the zoom lands on the value under the pointer; the
layout each screenshot writes holds the project as the window had it."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from authoring import project as projects
from authoring.animation.interpolate import key_tangents
from authoring.animation.tracks import Animation, Track
from authoring.animation.warp import motion_warp, warp_time
from authoring.model.library import load_model
from authoring.workbench.animation_section import section_of, with_section
from tests.authoring.workbench.scripted import assert_apart_and_inside, cli_project, launch, layout

pytestmark = pytest.mark.window

POSE = {"root": {"position": [0.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "dofs": {}}
DOF = "r_wrist_flexion"
FPS = 25.0
KEYS = {0: 0.0, 2: 0.4, 4: 0.1}  # frame: radians, the DOF's keys before the session
OTHER = "r_wrist_pivot"  # a second DOF that moves (the others hold their frame-0 key)
MOVED_DEG = 20.0  # key 2 dragged to frame 3 at this value
SLOPE = -2.5  # radians a second: key 3's out handle dragged along this tangent
UNDO: list[dict[str, Any]] = [{"key": "z", "keys": ["left_ctrl"]}]
REDO: list[dict[str, Any]] = [{"key": "y", "keys": ["left_ctrl"]}]
WARP = "0:0,0.3:0.2"
OFFSETS = "0:0,0.1:0.2,0.2:0"  # the motion warp's field as the window starts


def _shot(name: str) -> dict[str, Any]:
    return {"screenshot": f"{name}.png"}


def _typed(field: str, text: str) -> list[dict[str, Any]]:
    return [{"click": field}, {"key": "a", "keys": ["left_ctrl"]}, {"text": text}, {"key": "enter"}]


def _keyed_project(folder: Path, take: Path) -> None:
    """The command line's project, its DOF keyed at KEYS (the other DOFs and the root at frame 0)."""
    path = cli_project(folder, take, [], POSE)
    project = projects.load(path)
    section = section_of(project)
    assert section.animation is not None
    track = Track(times_s=np.array(list(KEYS)) / FPS, values_rad=np.array(list(KEYS.values())))
    other = Track(times_s=np.array([0.0, 5 / FPS]), values_rad=np.array([0.2, -0.1]))
    anim = section.animation
    keyed = Animation(model=anim.model, fps=anim.fps, frame_count=anim.frame_count,
                      dofs={**anim.dofs, DOF: track, OTHER: other}, root=anim.root)  # fmt: skip
    projects.save(with_section(project, replace(section, animation=keyed)), path)


@pytest.fixture(scope="module")
def curves(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("curves")
    _keyed_project(folder, take)
    handle_to = math.degrees(math.radians(MOVED_DEG) + SLOPE / FPS)  # one frame after key 3, along SLOPE
    steps = [
        {"frames": 2}, {"key": "f3"}, {"click": "Curves"}, _shot("all"),  # the track "all": every DOF that moves
        {"click": "track"}, {"click": f"track {DOF}"}, _shot("shown"),
        {"drag_curve": {"from": "curve key 2", "to": [3, MOVED_DEG]}}, _shot("moved"), *UNDO, _shot("moved-undone"), *REDO,
        {"drag_curve": {"from": "curve out 3", "to": [4, handle_to]}}, _shot("handle"), *UNDO, _shot("handle-undone"),
        *REDO,
        {"click": "handle sets"}, {"click": "handle sets continuity"},
        {"drag_curve": {"from": "curve in 3", "to": [2, MOVED_DEG]}}, _shot("continuity"),  # a flat in handle
        {"drag_curve": {"from": "curve in 0", "to": [-0.3, 0.0]}}, _shot("refused"),  # the first key: no slope before it
        *UNDO, {"click": "handle sets"}, {"click": "handle sets tension"},
        {"drag_curve": {"from": [2.5, 21.0], "to": [4.6, -1.0]}},  # a box over keys 3 and 4
        *_typed("value scale", "0.5"), {"click": "Scale values x"}, _shot("scaled"), *UNDO, _shot("scaled-undone"), *REDO,
        {"click": "Offset values"}, _shot("offset"), *UNDO, _shot("offset-undone"), *REDO,
        {"click": "curve key 0"}, {"frames": 2}, _shot("curves"),  # the docs' picture: key 0 selected alone
        *_typed("warp curve", WARP), {"click": "Warp by curve"}, _shot("warped"), *UNDO, _shot("warped-undone"), *REDO,
        {"click": "Motion warp"}, _shot("motion"), *UNDO, _shot("motion-undone"), *REDO,
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, [], "grasp.project.json")
    return folder


def _anim(folder: Path, shot: str) -> Animation:
    anim = section_of(projects.from_json(layout(folder, shot)["project"])).animation
    assert anim is not None
    return anim


def _track(folder: Path, shot: str) -> Track:
    return _anim(folder, shot).dofs[DOF]


def test_the_track_all_shows_every_dof_that_moves_named_and_not_to_edit(curves: Path) -> None:
    shot = layout(curves, "all")
    assert_apart_and_inside(shot["labels"]["curves"], shot["panels"]["curves"])
    names = {label["text"] for label in shot["labels"]["curves"]}
    assert {DOF, OTHER} <= names and "r_thumb_flexion1" not in names  # a DOF holding its one key is left out
    assert not any(w.startswith("curve key") for w in shot["widgets"]) and "curve view" in shot["widgets"]


def test_a_key_dragged_on_the_curve_moves_in_value_and_time_and_undoes(curves: Path) -> None:
    np.testing.assert_allclose(_track(curves, "shown").values_rad, list(KEYS.values()))
    moved = _track(curves, "moved")
    np.testing.assert_allclose(moved.times_s * FPS, [0, 3, 4], atol=1e-9)
    np.testing.assert_allclose(moved.values_rad, [0.0, math.radians(MOVED_DEG), 0.1], atol=1e-9)
    assert _anim(curves, "moved").root.times_s.tolist() == [0.0]  # type: ignore[union-attr]  # the DOF's keys alone
    undone = _track(curves, "moved-undone")
    np.testing.assert_allclose(undone.times_s * FPS, [0, 2, 4], atol=1e-9)
    assert layout(curves, "moved")["status"].startswith(f"moved {DOF}'s keys at frames [2]")


def test_a_dragged_handle_sets_the_tension_that_gives_its_key_that_tangent(curves: Path) -> None:
    before, after = _track(curves, "moved"), _track(curves, "handle")
    inc0, out0 = key_tangents(before.times_s, before.values_rad, "catmull-rom")
    assert after.interpolation == "kochanek-bartels" and after.continuity == after.bias == 0.0
    np.testing.assert_allclose(after.per_key("tension"), [0.0, 1 - SLOPE / out0[1], 0.0], atol=1e-6)  # key 3's alone
    inc, out = key_tangents(after.times_s, after.values_rad, after.interpolation, tension=after.tension)
    assert out[1] == pytest.approx(SLOPE, rel=1e-6)
    np.testing.assert_allclose([inc[[0, 2]], out[[0, 2]]], [inc0[[0, 2]], out0[[0, 2]]])  # the others' handles stay
    assert _track(curves, "handle-undone").interpolation == "catmull-rom"


def test_continuity_turns_a_keys_in_handle_apart_from_its_out_handle(curves: Path) -> None:
    tensed, parted = _track(curves, "handle"), _track(curves, "continuity")
    np.testing.assert_array_equal(parted.per_key("tension"), tensed.per_key("tension"))
    continuity = parted.per_key("continuity")
    assert parted.bias == 0.0 and -1.0 < continuity[1] < 0.0 and continuity[0] == continuity[2] == 0.0
    inc, out = key_tangents(parted.times_s, parted.values_rad, parted.interpolation, tension=parted.tension,
                            continuity=parted.continuity)  # fmt: skip
    assert inc[1] == pytest.approx(0.0, abs=1e-6) and out[1] != pytest.approx(0.0)
    refused = layout(curves, "refused")
    assert "does not depend on continuity" in refused["status"]
    assert refused["project"] == layout(curves, "continuity")["project"]  # nothing changed


def test_keys_boxed_on_the_curve_are_scaled_and_moved_in_value(curves: Path) -> None:
    v3, v4 = math.radians(MOVED_DEG), 0.1
    mean = (v3 + v4) / 2
    np.testing.assert_allclose(
        _track(curves, "scaled").values_rad, [0.0, mean + (v3 - mean) / 2, mean + (v4 - mean) / 2]
    )
    np.testing.assert_allclose(_track(curves, "scaled-undone").values_rad, [0.0, v3, v4])
    offset = _track(curves, "offset").values_rad - _track(curves, "scaled").values_rad
    np.testing.assert_allclose(offset, [0.0, math.radians(5.0), math.radians(5.0)])  # the field's 5 degrees
    np.testing.assert_allclose(_track(curves, "offset-undone").values_rad, _track(curves, "scaled").values_rad)
    assert layout(curves, "curves")["project"] == layout(curves, "offset")["project"]  # redone


def test_the_window_warps_the_animation_by_a_curve_and_motion_warps_the_track_shown(curves: Path) -> None:
    before = _anim(curves, "offset")
    expected, _ = warp_time(before, [(0.0, 0.0), (0.3, 0.2)])
    warped = _anim(curves, "warped")
    assert warped.frame_count == expected.frame_count == 9  # 0.3 s at 25 fps: 7.5 frames, rounded to 8, +1
    np.testing.assert_allclose(warped.dofs[DOF].values_rad, expected.dofs[DOF].values_rad)
    assert _anim(curves, "warped-undone").frame_count == before.frame_count
    points = [(0.0, 0.0), (0.1, 0.2), (0.2, 0.0)]
    expected, _ = motion_warp(warped, [DOF], points, model=load_model("hand-right"))
    np.testing.assert_allclose(_anim(curves, "motion").dofs[DOF].values_rad, expected.dofs[DOF].values_rad)
    np.testing.assert_allclose(_anim(curves, "motion-undone").dofs[DOF].values_rad, warped.dofs[DOF].values_rad)
    final = section_of(projects.load(curves / "grasp.project.json")).animation
    assert final is not None
    np.testing.assert_allclose(final.dofs[DOF].values_rad, expected.dofs[DOF].values_rad)  # redone, saved


def test_the_curve_views_labels_are_apart_and_its_widgets_listed(curves: Path) -> None:
    shot = layout(curves, "curves")
    assert_apart_and_inside(shot["labels"]["curves"], shot["panels"]["curves"])
    assert {"curve key 0", "curve in 3", "curve out 3", "handle sets", "Warp by curve", "Motion warp"} <= set(
        shot["widgets"]
    )
    picture = cv2.cvtColor(cv2.imread(str(curves / "shots" / "curves.png")), cv2.COLOR_BGR2RGB)
    x0, y0, x1, y1 = (round(v) for v in shot["panels"]["curves"])
    inside = picture[y0:y1, x0:x1].astype(int)
    curve = np.all(np.abs(inside - [102, 217, 255]) < 30, axis=2)  # the curve's colour, drawn where the layout says
    assert curve.sum() > 200


PER_KEY = {"tension": [0.2, -0.3, 0.4, 0.1, 0.0], "continuity": [0.1, 0.2, -0.2, 0.0, 0.3],
           "bias": [-0.4, 0.0, 0.3, 0.2, 0.1]}  # fmt: skip  # the keys' own, before the session
PER_KEY_VALUES = [0.0, 0.4, 0.1, 0.35, -0.1]  # radians at frames 0..4


def _per_key_track() -> Track:
    return Track(times_s=np.arange(5) / FPS, values_rad=np.array(PER_KEY_VALUES), interpolation="kochanek-bartels",
                 **PER_KEY)  # type: ignore[arg-type]  # fmt: skip


def _handle_target() -> tuple[float, float]:
    """Where key 2's out handle is dragged: one frame on, along 0.6 times its tangent."""
    track = _per_key_track()
    _, out = key_tangents(track.times_s, track.values_rad, track.interpolation, **PER_KEY)  # type: ignore[arg-type]
    return 3.0, math.degrees(PER_KEY_VALUES[2] + 0.6 * out[2] / FPS)


@pytest.fixture(scope="module")
def per_key(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A track whose keys have their own tension, continuity and bias: a handle dragged, then two keys'
    bias typed at once, each undone and redone."""
    folder = tmp_path_factory.mktemp("curves-per-key")
    path = cli_project(folder, take, [], POSE)
    project = projects.load(path)
    section = section_of(project)
    assert section.animation is not None
    anim = replace(section.animation, dofs={**section.animation.dofs, DOF: _per_key_track()})
    projects.save(with_section(project, replace(section, animation=anim)), path)
    steps = [
        {"frames": 2}, {"key": "f3"}, {"click": "Curves"}, {"click": "track"}, {"click": f"track {DOF}"},
        _shot("before"),
        {"drag_curve": {"from": "curve out 2", "to": list(_handle_target())}}, _shot("handle"), *UNDO,
        _shot("handle-undone"), *REDO, _shot("handle-redone"),
        {"click": "curve key 1"}, {"click": "curve key 3", "keys": ["left_shift"]}, *_typed("key bias", "0.75"),
        _shot("typed"), *UNDO, _shot("typed-undone"), *REDO, _shot("typed-redone"),
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, [], "grasp.project.json")
    return folder


def _per_key_json(folder: Path, shot: str) -> dict[str, Any]:
    """The DOF's track as the layout file's project JSON holds it."""
    return layout(folder, shot)["project"]["animation"]["keys"]["dofs"][DOF]  # type: ignore[no-any-return]


def test_a_handle_dragged_sets_its_keys_tension_alone_and_undoes(per_key: Path) -> None:
    before, after = _per_key_json(per_key, "before"), _per_key_json(per_key, "handle")
    assert before["tension"] == PER_KEY["tension"] and before["bias"] == PER_KEY["bias"]
    tension = after["tension"]
    assert tension[:2] + tension[3:] == PER_KEY["tension"][:2] + PER_KEY["tension"][3:]  # the other keys' as they were
    assert tension[2] == pytest.approx(1 - 0.6 * (1 - PER_KEY["tension"][2]), abs=1e-6)
    assert (after["continuity"], after["bias"]) == (PER_KEY["continuity"], PER_KEY["bias"])
    track = _track(per_key, "handle")
    _, out = key_tangents(track.times_s, track.values_rad, track.interpolation, tension=track.tension,
                          continuity=track.continuity, bias=track.bias)  # fmt: skip
    _, out0 = key_tangents(track.times_s, track.values_rad, track.interpolation, **PER_KEY)  # type: ignore[arg-type]
    assert out[2] == pytest.approx(0.6 * out0[2], rel=1e-6)
    assert _per_key_json(per_key, "handle-undone") == before and _per_key_json(per_key, "handle-redone") == after


def test_two_selected_keys_get_the_bias_typed_and_the_others_keep_theirs(per_key: Path) -> None:
    handled, typed = _per_key_json(per_key, "handle-redone"), _per_key_json(per_key, "typed")
    bias = PER_KEY["bias"]
    assert typed["bias"] == [bias[0], 0.75, bias[2], 0.75, bias[4]]  # 0.75: exact in imgui's float32
    assert (typed["tension"], typed["continuity"]) == (handled["tension"], handled["continuity"])
    assert _per_key_json(per_key, "typed-undone") == handled and _per_key_json(per_key, "typed-redone") == typed
    assert layout(per_key, "typed")["status"] == f"{DOF}: bias 0.75 at the keys at frames [1, 3]"
    assert {"key tension", "key continuity", "key bias"} <= set(layout(per_key, "typed")["widgets"])


@pytest.fixture(scope="module")
def zoomed(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("curves-zoom")
    _keyed_project(folder, take)
    steps = [
        {"frames": 2}, {"key": "f3"}, {"click": "Curves"}, {"click": "track"}, {"click": f"track {DOF}"},
        _shot("fitted"),
        {"scroll_curve": {"at": [2, 0.0]}, "dy": 1}, _shot("zoomed"),  # in frames, about frame 2
        {"scroll_curve": {"at": [2, 14.0]}, "dy": 1, "keys": ["left_ctrl"]}, _shot("taller"),  # in value, about 14 deg
        {"drag_curve": {"from": "curve key 2", "to": [3, 15.0]}}, _shot("moved"),
        {"drag_curve": {"from": [2, 10.0], "to": [3, 10.0]}, "button": 2}, _shot("panned"),
        {"key": "right_arrow"}, {"key": "right_arrow"}, {"key": "home"}, _shot("home"),  # home over the view: Frame all
        {"scroll_curve": {"at": [1, 5.0]}, "dy": 3}, {"click": "Frame all"}, _shot("framed"),
        *UNDO, _shot("undone"),
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, [], "grasp.project.json")
    return folder


def _key_xy(folder: Path, shot: str, frame: int) -> np.ndarray:
    x0, y0, x1, y1 = layout(folder, shot)["widgets"][f"curve key {frame}"]
    return np.array([(x0 + x1) / 2, (y0 + y1) / 2])


def test_the_wheel_zooms_about_the_pointer_in_frames_and_with_ctrl_in_value(zoomed: Path) -> None:
    fitted, wide, tall = (np.array([_key_xy(zoomed, s, f) for f in (2, 4)]) for s in ("fitted", "zoomed", "taller"))
    assert wide[0, 0] == pytest.approx(fitted[0, 0], abs=0.01)  # frame 2 stays under the pointer
    assert wide[1, 0] - wide[0, 0] == pytest.approx(1.25 * (fitted[1, 0] - fitted[0, 0]), rel=1e-4)
    np.testing.assert_allclose(wide[:, 1], fitted[:, 1], atol=0.01)  # values as they were
    np.testing.assert_allclose(tall[:, 0], wide[:, 0], atol=0.01)
    assert tall[1, 1] - tall[0, 1] == pytest.approx(1.25 * (wide[1, 1] - wide[0, 1]), rel=1e-4)
    assert "curve key 0" in layout(zoomed, "fitted")["widgets"]
    assert "curve key 0" not in layout(zoomed, "zoomed")["widgets"]  # out of the view: not there to click
    for shot, same in (
        ("zoomed", "fitted"),
        ("taller", "fitted"),
        ("panned", "moved"),
        ("home", "moved"),
        ("framed", "moved"),
    ):
        assert layout(zoomed, shot)["project"] == layout(zoomed, same)["project"], shot  # the view is not the project


def test_a_key_dragged_at_the_zoom_lands_on_the_value_under_the_pointer(zoomed: Path) -> None:
    moved = _track(zoomed, "moved")
    np.testing.assert_allclose(moved.times_s * FPS, [0, 3, 4], atol=1e-9)
    np.testing.assert_allclose(moved.values_rad, [0.0, math.radians(15.0), 0.1], atol=1e-9)
    assert layout(zoomed, "undone")["project"] == layout(zoomed, "fitted")["project"]  # one undo: the drag alone


def test_a_middle_drag_pans_and_home_and_frame_all_fit_the_curves_again(zoomed: Path) -> None:
    before, after = _key_xy(zoomed, "moved", 3), _key_xy(zoomed, "panned", 3)
    per_frame = _key_xy(zoomed, "moved", 4)[0] - before[0]
    np.testing.assert_allclose(after - before, [per_frame, 0.0], atol=0.01)  # one frame right, no value change
    home = layout(zoomed, "home")
    assert home["frame"] == 2 and home["widgets"]["curve key 3"] == layout(zoomed, "framed")["widgets"]["curve key 3"]
    assert abs(_key_xy(zoomed, "home", 4)[0] - _key_xy(zoomed, "home", 3)[0]) < per_frame  # zoomed out again
    assert {"curve key 0", "curve key 3", "curve key 4"} <= set(home["widgets"])  # every key in the view again
