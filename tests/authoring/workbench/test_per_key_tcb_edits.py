"""The workbench's key edits keep each key's own tension, continuity and bias with it: keying, deleting,
moving and scaling keys (per DOF and all at once), the curve view's drags, the fit's merge, a project
exported and imported again; `authoring keyframes interpolate --frame` setting chosen keys' values."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from authoring import project as projects
from authoring.animation.tracks import Animation, Track
from authoring.cli import main
from authoring.model.library import load_model
from authoring.model.model import Pose
from authoring.workbench import curve_edits, exchange, fit_action, posing
from authoring.workbench.animation_section import section_of, with_section
from tests.authoring.workbench.synthetic import FRAMES, SIZE

MODEL = load_model("hand-right")
DOF = "r_wrist_flexion"
FPS = 25.0
FRAMES_KEYED = (0, 4, 8, 12, 16)


def _project(seed: int = 0) -> projects.Project:
    """Every DOF keyed at `FRAMES_KEYED`; `DOF`'s keys have distinct values (none the rest value 0) and parameters of their own."""
    project = projects.Project(source=projects.SourceMovie(movie="m.mkv", fps=FPS, frame_count=FRAMES, image_size=SIZE))
    for frame in FRAMES_KEYED:
        project = posing.set_key(project, MODEL, frame, Pose(dofs_rad=MODEL.dofs.rest()))
    rng = np.random.default_rng(seed)
    track = curve_edits.track_of(project, DOF)
    track = replace(track, values_rad=np.linspace(-0.45, 0.55, 5)[rng.permutation(5)], interpolation="kochanek-bartels",
                    tension=rng.uniform(-1, 1, 5), continuity=rng.uniform(-1, 1, 5), bias=rng.uniform(-1, 1, 5))  # fmt: skip
    anim = section_of(project).animation
    assert anim is not None
    return with_section(project, replace(section_of(project), animation=replace(anim, dofs={**anim.dofs, DOF: track})))


def _by_value(project: projects.Project) -> dict[float, tuple[float, float, float]]:
    track = curve_edits.track_of(project, DOF)
    return {round(float(v), 9): track.key_tcb(i) for i, v in enumerate(track.values_rad)}


def _frame_of(project: projects.Project, value: float) -> int:
    track = curve_edits.track_of(project, DOF)
    return round(float(track.times_s[np.argmin(np.abs(track.values_rad - value))]) * FPS)


@pytest.mark.parametrize("seed", range(3))
def test_keying_deleting_moving_and_scaling_keys_keep_each_keys_parameters(seed: int) -> None:
    project = _project(seed)
    before = _by_value(project)
    # a key of every DOF (replacing one), a key of the DOF alone at a new frame
    rekeyed = posing.set_key(project, MODEL, 8, Pose(dofs_rad=MODEL.dofs.rest()))
    track = curve_edits.track_of(rekeyed, DOF)
    assert track.key_tcb(2) == curve_edits.track_of(project, DOF).key_tcb(2)
    added = posing.key_channel(project, MODEL, 6, Pose(dofs_rad=MODEL.dofs.rest()), DOF)
    assert {v: p for v, p in _by_value(added).items() if v in before} == before
    # deleted: the others keep theirs; moved one at a time, several at once, of one DOF and of all
    gone = posing.delete_key(project, 4)
    assert _by_value(gone) == {v: p for v, p in before.items() if _frame_of(project, v) != 4}
    assert _by_value(posing.move_key(project, 4, 14, DOF)) == before
    assert _by_value(posing.move_key(project, 0, 20)) == before
    assert _by_value(posing.move_keys(project, {0: 9, 16: 2})) == before
    assert _by_value(posing.move_keys(project, {4: 17, 8: 18}, DOF)) == before
    scaled = posing.scale_keys(project, FRAMES_KEYED, 1.5, DOF)
    assert _by_value(scaled) == before and curve_edits.track_of(scaled, DOF).times_s[-1] == pytest.approx(24 / FPS)
    # the curve view's drags: in value (with time), offsets and scales in value
    dragged = curve_edits.drag_keys(project, DOF, [4, 8], 3, 0.0)
    assert _by_value(dragged) == before
    assert _by_value(curve_edits.offset_values(project, DOF, [4, 12], 0.0)) == before
    warped, _ = posing.warp_keys(project, 2.0)
    assert _by_value(warped) == before


def test_the_fits_keys_replace_a_range_and_the_keys_outside_keep_their_parameters() -> None:
    project = _project(4)
    anim = section_of(project).animation
    assert anim is not None
    old = anim.dofs[DOF]
    fitted = Animation(model="hand-right", fps=FPS, frame_count=FRAMES, dofs={
        DOF: Track(times_s=np.array([5.0, 6.0, 7.0]) / FPS, values_rad=np.array([2.0, 2.1, 2.2]))})  # fmt: skip
    merged = fit_action.merge_keys(anim, fitted, 3, 9).dofs[DOF]
    np.testing.assert_allclose(merged.times_s * FPS, [0, 5, 6, 7, 12, 16])
    for i, k in ((0, 0), (4, 3), (5, 4)):
        assert merged.key_tcb(i) == old.key_tcb(k)
    # the fitted keys lie between frame 0's key and frame 12's: they get those neighbours' mean
    for i in (1, 2, 3):
        np.testing.assert_allclose(merged.key_tcb(i), (np.array(old.key_tcb(0)) + old.key_tcb(3)) / 2)


def test_a_project_exported_and_imported_keeps_each_keys_parameters(tmp_path: Path) -> None:
    project = _project(5)
    path = tmp_path / "p.project.json"
    projects.save(project, path)
    written = exchange.export_file(project, path, "animation", tmp_path / "anim.json")
    back = exchange.import_file(projects.Project(source=project.source), path, "animation", written)
    assert _by_value(back) == _by_value(project)
    assert _by_value(projects.load(path)) == _by_value(project)


def test_the_command_sets_chosen_keys_values_alone_and_refuses_them_without_kochanek_bartels(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    project = _project(6)
    path = str(tmp_path / "p.project.json")
    projects.save(project, path)
    before = curve_edits.track_of(project, DOF)
    capsys.readouterr()
    args = ["keyframes", "interpolate", path, "--dof", DOF, "--kind", "kochanek-bartels"]
    assert main([*args, "--frame", "4", "--frame", "12", "--bias", "0.25", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    bias = before.per_key("bias")
    bias[[1, 3]] = 0.25
    assert printed["bias"] == bias.tolist() and printed["tension"] == before.per_key("tension").tolist()
    after = curve_edits.track_of(projects.load(path), DOF)
    np.testing.assert_array_equal(after.per_key("bias"), bias)
    assert main([*args, "--tension", "0.5", "--json"]) == 0  # without --frame: every key's, as before
    assert json.loads(capsys.readouterr().out)["tension"] == 0.5
    assert (
        main(["keyframes", "interpolate", path, "--dof", DOF, "--kind", "linear", "--frame", "4", "--bias", "0.1"]) == 1
    )
    err = capsys.readouterr().err.strip()
    assert "per-key values need --kind kochanek-bartels" in err and "\n" not in err
    assert main([*args, "--frame", "5", "--bias", "0.1"]) == 1  # not a keyed frame
    assert "expected keyed frames" in capsys.readouterr().err
