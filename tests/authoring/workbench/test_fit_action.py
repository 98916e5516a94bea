"""The workbench's hand fit as plain functions on a tiny take: what a fit needs is refused in one line
when missing; a fit brings keys and per-frame residuals into the project (a frame where the fit
stopped is marked), kept through save and load; keys outside the frames fitted stay; a re-fit around
a corrected frame replaces the keys and residuals of its neighbours."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from authoring import project as projects
from authoring.animation.tracks import Animation, Track
from authoring.errors import ProjectError
from authoring.workbench import fit_action, posing
from authoring.workbench.animation_section import key_times, section_of, with_section
from authoring.workbench.fit_record import FitRecord, record_from_json, record_to_json
from tests.authoring.tracking import handscene
from tests.authoring.workbench import handtake


@pytest.fixture(scope="module")
def stopped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A take of 3 frames whose last shows no hand: the fit stops there."""
    return handtake.write(tmp_path_factory.mktemp("fit-stopped"), hand_missing_at=2)


def test_what_the_fit_needs_is_refused_in_one_line_naming_it(stopped: Path) -> None:
    project, model = projects.load(stopped), handscene.hand()
    cases = {
        "no source movie": dataclasses.replace(project, source=None),
        "the right camera is not calibrated": dataclasses.replace(project, cameras={"left": project.cameras["left"]}),
        "no pose to start from: pose the hand at frame 0": with_section(project, dataclasses.replace(section_of(project), animation=None)),
        "no plate": project,
    }  # fmt: skip
    for missing, case in cases.items():
        with pytest.raises(ProjectError) as caught:
            fit_action.fit_inputs(case, stopped, model, range(3), None if missing == "no plate" else "plate")
        message = str(caught.value)
        assert message.startswith(f"Fit hand: {missing}") and "\n" not in message, message
    with pytest.raises(ProjectError, match=r"frames 1\.\.5: expected FROM <= TO within 0\.\.2"):
        fit_action.fit_inputs(project, stopped, model, range(1, 6), "plate")


def test_a_fit_brings_keys_and_residuals_into_the_project_and_marks_where_it_stopped(stopped: Path) -> None:
    project, model = projects.load(stopped), handscene.hand()
    inputs = fit_action.fit_inputs(project, stopped, model, range(3), "plate")
    seen: list[tuple[int, int]] = []
    track = fit_action.fit_range(inputs, lambda done, total: seen.append((done, total)))
    assert track.error is not None and track.error.startswith("frame 2 left eye: the camera does not see the hand")
    assert [f.frame for f in track.fits] == [0, 1] and seen[-1] == (2, 5)
    fitted = fit_action.apply_fit(project, inputs, track)
    record = section_of(fitted).fit
    assert record is not None and record.plate == "plate" and sorted(record.residuals) == [0, 1]
    assert list(record.failed) == [2] and 2 in record.unsure()
    assert set(record.unsure()) == {f for f, r in record.residuals.items() if r > record.unsure_px} | {2}
    times = key_times(section_of(fitted).animation)
    assert set(times) == {*model.dofs.names, "root"} and all(
        max(t) == pytest.approx(1 / handtake.FPS) for t in times.values()
    )
    pose = posing.pose_at(fitted, model, 1)
    assert np.linalg.norm(handtake.tips(pose) - handtake.tips(handtake.truth(1)), axis=1).max() < 0.008
    projects.save(fitted, stopped.with_name("saved.json"))
    assert section_of(projects.load(stopped.with_name("saved.json"))).fit == record


def test_a_refit_around_a_corrected_frame_replaces_its_neighbours(tmp_path: Path) -> None:
    path = handtake.write(tmp_path, frames=3)
    model = handscene.hand()
    before = FitRecord(plate="plate", residuals={0: 9.0, 1: 9.0, 2: 9.0}, failed={1: "frame 1: it diverged"})
    project = with_section(projects.load(path), dataclasses.replace(section_of(projects.load(path)), fit=before))
    inputs = fit_action.fit_inputs(project, path, model, range(3), None, what="Re-fit neighbours", roots=False)
    assert inputs.plate == "plate" and all(k.root is None for k in inputs.keyframes)
    corrected = handtake.truth(1)
    track = fit_action.refit_around(inputs, 1, corrected)
    assert track.error is None and [f.frame for f in track.fits] == [0, 1, 2]
    refitted = fit_action.apply_fit(project, inputs, track)
    record = section_of(refitted).fit
    assert record is not None and not record.failed and all(r < 9.0 for r in record.residuals.values())
    for frame in (1, 2):
        pose = posing.pose_at(refitted, model, frame)
        assert np.linalg.norm(handtake.tips(pose) - handtake.tips(handtake.truth(frame)), axis=1).max() < 0.008


def test_keys_outside_the_frames_fitted_stay_and_a_track_keeps_its_interpolation() -> None:
    old = Animation(model="m", fps=10.0, frame_count=20, dofs={
        "a": Track(times_s=np.array([0.0, 0.5, 1.0, 1.5]), values_rad=np.array([0.0, 1.0, 2.0, 3.0]), interpolation="linear"),
        "b": Track(times_s=np.array([0.6]), values_rad=np.array([5.0]))})  # fmt: skip
    new = Animation(model="m", fps=10.0, frame_count=12, dofs={
        "a": Track(times_s=np.array([0.4, 1.1]), values_rad=np.array([7.0, 8.0])),
        "c": Track(times_s=np.array([0.4]), values_rad=np.array([1.0]))})  # fmt: skip
    merged = fit_action.merge_keys(old, new, 4, 11)
    a = merged.dofs["a"]
    assert a.times_s.tolist() == [0.0, 0.4, 1.1, 1.5] and a.values_rad.tolist() == [0.0, 7.0, 8.0, 3.0]
    assert a.interpolation == "linear" and "b" not in merged.dofs and merged.dofs["c"].values_rad.tolist() == [1.0]
    assert merged.frame_count == 20


def test_the_fit_record_is_checked_where_it_is_read() -> None:
    record = FitRecord(plate="p", unsure_px=1.5, residuals={3: 2.0, 4: 1.0}, failed={5: "frame 5: lost"})
    assert record_from_json(record_to_json(record)) == record and record.unsure() == (3, 5)
    for bad, key in (({"plate": 3}, "plate"), ({"unsure_px": -1}, "unsure_px"), ({"residuals": [{"frame": -1, "residual_px": 1}]}, "residuals"),
                     ({"failed": [{"frame": 1}]}, "failed"), ({"residual": []}, "unknown key 'residual'")):  # fmt: skip
        with pytest.raises(ProjectError, match=f"project animation fit: {key}"):
            record_from_json(bad)


def test_the_neighbours_stay_inside_the_take_and_the_unsure_level_is_checked(stopped: Path) -> None:
    project = projects.load(stopped)  # 3 frames
    assert fit_action.neighbours(project, 1, 3) == range(3) and fit_action.neighbours(project, 2, 0) == range(2, 3)
    with pytest.raises(ProjectError, match=r"^Re-fit neighbours: k = -1: expected"):
        fit_action.neighbours(project, 1, -1)
    with pytest.raises(ProjectError, match=r"^unsure px = 0: expected a number of pixels > 0"):
        fit_action.with_unsure_px(project, 0.0)
    record = section_of(fit_action.with_unsure_px(project, 1.25)).fit
    assert record == FitRecord(unsure_px=1.25)


def _stop_after(fits: int) -> tuple[fit_action.Progress, fit_action.ShouldStop]:
    """A progress callback and a `should_stop` that answers True once `fits` frames are fitted."""
    done = [0]

    def progress(count: int, total: int) -> None:
        done[0] = count

    return progress, lambda: done[0] >= fits


def test_a_fit_stopped_after_its_first_frame_keeps_that_frame_and_the_record_of_the_others(tmp_path: Path) -> None:
    path = handtake.write(tmp_path, frames=3)
    model = handscene.hand()
    before = FitRecord(plate="plate", residuals={0: 9.0, 1: 9.0, 2: 9.0}, failed={2: "frame 2: it diverged"})
    project = with_section(projects.load(path), dataclasses.replace(section_of(projects.load(path)), fit=before))
    inputs = fit_action.fit_inputs(project, path, model, range(3), None)
    track = fit_action.fit_range(inputs, *_stop_after(1))
    assert track.stopped and track.error is None and [f.frame for f in track.fits] == [0]
    stopped = section_of(fit_action.apply_fit(project, inputs, track))
    assert stopped.fit is not None and stopped.fit.residuals[0] == pytest.approx(track.fits[0].residual_px, abs=1e-3)
    assert {f: stopped.fit.residuals[f] for f in (1, 2)} == {1: 9.0, 2: 9.0} and stopped.fit.failed == before.failed
    assert all(max(t) == 0.0 for t in key_times(stopped.animation).values())  # keys at frame 0 alone, as before
    assert stopped.animation != section_of(project).animation
    pose = posing.pose_at(fit_action.apply_fit(project, inputs, track), model, 0)
    assert np.linalg.norm(handtake.tips(pose) - handtake.tips(handtake.truth(0)), axis=1).max() < 0.008


def test_a_refit_stopped_after_the_corrected_frame_keeps_that_frame_alone(tmp_path: Path) -> None:
    path = handtake.write(tmp_path, frames=3)
    project = projects.load(path)
    inputs = fit_action.fit_inputs(project, path, handscene.hand(), range(3), "plate", what="Re-fit neighbours",
                                   roots=False)  # fmt: skip
    track = fit_action.refit_around(inputs, 1, handtake.truth(1), *_stop_after(1))
    assert track.stopped and track.error is None and [f.frame for f in track.fits] == [1]
    record = section_of(fit_action.apply_fit(project, inputs, track)).fit
    assert record is not None and list(record.residuals) == [1] and not record.failed
    assert fit_action.refit_around(inputs, 1, handtake.truth(1), should_stop=lambda: True).fits == ()


def test_several_corrections_are_refitted_in_turn_and_a_stop_keeps_those_done(tmp_path: Path) -> None:
    path = handtake.write(tmp_path, frames=3)
    project, model = projects.load(path), handscene.hand()
    corrections = [
        fit_action.Correction(inputs=fit_action.fit_inputs(project, path, model, fit_action.neighbours(project, f, 0),
                                                           "plate", what="Re-fit neighbours", roots=False),
                              frame=f, pose=handtake.truth(f))
        for f in (0, 2)
    ]  # fmt: skip
    seen: list[tuple[int, int]] = []
    fits = fit_action.refit_corrections(corrections, lambda done, total: seen.append((done, total)))
    assert [[f.frame for f in track.fits] for _, track in fits] == [[0], [2]] and seen[-1] == (2, 2)
    both = fit_action.apply_fits(project, fits)
    record = section_of(both).fit
    assert record is not None and sorted(record.residuals) == [0, 2]
    for frame in (0, 2):
        pose = posing.pose_at(both, model, frame)
        assert np.linalg.norm(handtake.tips(pose) - handtake.tips(handtake.truth(frame)), axis=1).max() < 0.008
    first = fit_action.refit_corrections(corrections, *_stop_after(1))  # stopped before the second's frame
    assert [(len(track.fits), track.stopped) for _, track in first] == [(1, False), (0, True)]
    record = section_of(fit_action.apply_fits(project, first)).fit
    assert record is not None and list(record.residuals) == [0]
