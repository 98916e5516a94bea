"""Keys in the project (set, delete, move, warp, retarget), snaps, goals and live IK."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from authoring import project as projects
from authoring.errors import AnimationError, ProjectError
from authoring.model.library import load_model
from authoring.model.model import Pose
from authoring.model.rotations import quaternion_from_axis_angle
from authoring.workbench import actions, posing
from authoring.workbench.animation_section import ROOT, AnimationSection, key_times, section_of, with_section
from tests.authoring.workbench.synthetic import FRAMES, OBJECT, SIZE, cameras, feature_xyz

MODEL = load_model("hand-right")


def _project() -> projects.Project:
    return projects.Project(source=projects.SourceMovie(movie="m.mkv", fps=25.0, frame_count=FRAMES, image_size=SIZE))


def _posed(offset: float) -> Pose:
    dofs = MODEL.dofs.rest().copy()
    dofs[0] += offset
    return Pose(position_m=np.array([offset, 0.0, 0.0]), quaternion_wxyz=quaternion_from_axis_angle([0, 0, 1], offset),
                dofs_rad=dofs)  # fmt: skip


def test_keys_are_set_at_frames_and_survive_the_project_file(tmp_path: Path) -> None:
    project = posing.set_key(_project(), MODEL, 0, _posed(0.0))
    project = posing.set_key(project, MODEL, 4, _posed(0.2))
    projects.save(project, tmp_path / "p.json")
    loaded = projects.load(tmp_path / "p.json")
    times = key_times(section_of(loaded).animation)
    assert times[ROOT] == (0.0, 0.16) and times[MODEL.dofs.names[0]] == (0.0, 0.16)
    pose = posing.pose_at(loaded, MODEL, 4)
    assert pose.dofs_rad[0] == pytest.approx(_posed(0.2).dofs_rad[0]) and pose.position_m[0] == pytest.approx(0.2)
    assert posing.pose_at(_project(), MODEL, 3).dofs_rad.tolist() == MODEL.dofs.rest().tolist()  # no keys: rest


def test_keys_are_deleted_and_moved_per_track_or_all_together() -> None:
    project = posing.set_key(posing.set_key(_project(), MODEL, 0, _posed(0.0)), MODEL, 4, _posed(0.2))
    name = MODEL.dofs.names[0]
    one = posing.delete_key(project, 4, name)
    assert key_times(section_of(one).animation)[name] == (0.0,) and key_times(section_of(one).animation)[ROOT] == (
        0.0,
        0.16,
    )
    moved = posing.move_key(project, 4, 5, ROOT)
    times = key_times(section_of(moved).animation)
    assert times[ROOT] == (0.0, 0.2) and times[name] == (0.0, 0.16)
    np.testing.assert_allclose(section_of(moved).animation.root.positions_m[1], [0.2, 0, 0])  # type: ignore[union-attr]
    everything = posing.move_key(project, 4, 2)
    assert set(key_times(section_of(everything).animation).values()) == {(0.0, 0.08)}
    gone = posing.delete_key(posing.delete_key(project, 4), 0)
    assert section_of(gone).animation is None
    with pytest.raises(AnimationError, match="no key at that time"):
        posing.delete_key(project, 3)
    with pytest.raises(AnimationError, match="has no such track"):
        posing.delete_key(project, 4, "nope")
    with pytest.raises(AnimationError, match="no keys yet"):
        posing.delete_key(_project(), 0)


def test_warp_and_retarget_act_on_the_project_keys() -> None:
    project = posing.set_key(posing.set_key(_project(), MODEL, 0, _posed(0.0)), MODEL, 4, _posed(0.2))
    warped, report = posing.warp_keys(project, 2.0)
    assert report.new_frames == 2 * (FRAMES - 1) + 1
    assert key_times(section_of(warped).animation)[ROOT][-1] == pytest.approx(0.32)
    left, report = posing.retarget_keys(project, "hand-left", "p.json", rename_prefix=("r_", "l_"))
    assert section_of(left).model == "hand-left" and not report.missing and not report.extra
    assert posing.model_of(left, "p.json").name == "hand-left"


def test_the_section_refuses_what_it_does_not_know() -> None:
    bad = projects.Project(animation={"keyframes": []})
    with pytest.raises(ProjectError, match="unknown key 'keyframes'"):
        section_of(bad)
    with pytest.raises(ProjectError, match="snaps = "):
        section_of(projects.Project(animation={"snaps": {"tip": 3}}))
    assert with_section(_project(), AnimationSection()).animation == {}
    with pytest.raises(ProjectError, match="set the source first"):
        posing.set_key(projects.Project(), MODEL, 0, _posed(0.0))


def _tracked() -> projects.Project:
    project = _project()
    for e, eye in enumerate(("left", "right")):
        for xyz in OBJECT[:8]:
            project = actions.add_match(project, eye, xyz, cameras()[e].project(xyz)[0])
        project = actions.calibrate_eye(project, eye)[0]
    for f in (0, 2, 4):
        for e, eye in enumerate(("left", "right")):
            project = actions.mark(project, "tip", f, eye, tuple(cameras()[e].project(feature_xyz(f))[0]))
    return project


def test_a_snapped_tip_is_driven_to_its_feature_by_the_fast_solver() -> None:
    project = posing.snap(_tracked(), MODEL, "r_index_distal_tip", "tip")
    assert json.loads(json.dumps(project.animation))["snaps"] == {"r_index_distal_tip": "tip"}
    goals = posing.goals_at(project, 2)
    np.testing.assert_allclose(goals["r_index_distal_tip"], feature_xyz(2), atol=1e-6)
    # a wrist placed so the goal is within reach: the solver brings the tip onto it
    from authoring.model.fk import Kinematics

    kin = Kinematics(MODEL, nodes="tips")
    rest = Pose(dofs_rad=MODEL.dofs.rest())
    tip = kin.tips(rest.dofs_rad, rest.world_from_model()).reshape(-1, 3)[MODEL.tips.index("r_index_distal_tip")]
    start = Pose(position_m=feature_xyz(2) - tip + np.array([0.0, 0.0, 0.01]), dofs_rad=MODEL.dofs.rest())
    solved, result = posing.solve_pose(MODEL, start, goals)
    assert result is not None and result.residual_m["r_index_distal_tip"] < 0.004
    assert posing.solve_pose(MODEL, start, {}) == (start, None)
    released = posing.snap(project, MODEL, "r_index_distal_tip", None)
    assert posing.goals_at(released, 2) == {}
    with pytest.raises(ProjectError, match="no such feature"):
        posing.snap(project, MODEL, "r_index_distal_tip", "elbow")
    with pytest.raises(ProjectError, match="not a tip of model"):
        posing.snap(project, MODEL, "r_wrist", "tip")


def test_one_dof_is_keyed_alone_and_a_track_interpolates_as_chosen() -> None:
    project = posing.set_key(_project(), MODEL, 0, _posed(0.0))
    project = posing.set_key(project, MODEL, 4, _posed(0.0))
    first = MODEL.dofs.names[0]
    project = posing.key_channel(project, MODEL, 2, _posed(0.3), first)
    times = key_times(section_of(project).animation)
    assert times[first] == (0.0, 0.08, 0.16)  # the DOF alone has a key at frame 2
    assert all(times[name] == (0.0, 0.16) for name in times if name != first)  # the root and the others do not
    assert posing.pose_at(project, MODEL, 2).dofs_rad[0] == pytest.approx(MODEL.dofs.rest()[0] + 0.3)
    rooted = posing.key_channel(project, MODEL, 3, _posed(0.1), ROOT)
    np.testing.assert_allclose(posing.pose_at(rooted, MODEL, 3).position_m, [0.1, 0.0, 0.0])
    with pytest.raises(AnimationError, match="not a DOF of model"):
        posing.key_channel(project, MODEL, 2, _posed(0.3), "l_index_flexion1")
    # tension 1 flattens the tangents: between the keys the curve stays nearer the keys' values
    kb = {b: posing.interpolate(project, first, "kochanek-bartels", tension=b) for b in (0.0, 1.0)}
    held = posing.interpolate(project, first, "step")
    at = {name: posing.pose_at(p, MODEL, 1).dofs_rad[0] for name, p in {**kb, "step": held}.items()}
    assert at["step"] == pytest.approx(MODEL.dofs.rest()[0])  # a step holds the key before
    assert abs(at[1.0] - at[0.0]) > 1e-4 and section_of(kb[1.0]).animation.dofs[first].tension == 1.0  # type: ignore[union-attr]
    with pytest.raises(AnimationError, match="tension"):
        posing.interpolate(project, first, "kochanek-bartels", tension=2.0)


def test_the_projects_locks_and_ik_parameters_steer_the_solver(tmp_path: Path) -> None:
    from authoring.cli import main

    path = tmp_path / "p.json"
    projects.save(posing.set_key(_project(), MODEL, 0, _posed(0.0)), path)
    wrist = MODEL.dofs.names[0]
    assert main(["keyframes", "ik", str(path), "--lock", wrist, "--prior-weight", "0.5", "--length-mm", "20"]) == 0
    project = projects.load(path)
    assert section_of(project).locks == (wrist,) and section_of(project).ik == {"prior_weight": 0.5, "length_m": 0.02}
    tip = MODEL.tips[1]
    goal = {tip: np.array([0.05, 0.12, 0.03])}
    start = posing.pose_at(project, MODEL, 0)
    free, _ = posing.solve_pose(MODEL, start, goal)
    held, result = posing.solve_in(project, MODEL, start, goal)
    assert result is not None and held.dofs_rad[0] == start.dofs_rad[0] and free.dofs_rad[0] != start.dofs_rad[0]
    assert main(["keyframes", "ik", str(path), "--unlock", wrist]) == 0
    assert section_of(projects.load(path)).locks == ()
    with pytest.raises(ProjectError, match="not a DOF"):
        posing.lock(project, MODEL, "l_wrist_flexion", True)


def test_keys_move_and_scale_together_and_never_onto_one_another() -> None:
    project = _project()
    for frame in (0, 2, 3):
        project = posing.set_key(project, MODEL, frame, _posed(0.1 * frame))
    moved = posing.move_keys(project, {2: 3, 3: 4})  # 2 -> 3 while 3 -> 4: no key lost on the way
    assert key_times(section_of(moved).animation)[ROOT] == (0.0, 0.12, 0.16)
    assert posing.pose_at(moved, MODEL, 4).position_m[0] == pytest.approx(0.3)
    scaled = posing.scale_keys(project, [0, 2, 3], 0.5)  # 2 -> 1, 3 -> 2 (round half to even: 1.5 -> 2)
    assert key_times(section_of(scaled).animation)[ROOT] == (0.0, 0.04, 0.08)
    with pytest.raises(AnimationError, match="land on one frame"):
        posing.move_keys(project, {2: 0})
