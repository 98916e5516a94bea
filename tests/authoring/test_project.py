"""The project file: round trip, atomic saving, versions, and every refusal."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring import project as projects
from authoring.errors import ProjectError
from authoring.geometry.calibration import calibrate
from authoring.tracking.marks import Mark, MarkSet
from tests.authoring.geometry.synthetic import IMAGE_SIZE, box_object, clicks, rig


def _full_project() -> projects.Project:
    left, right = rig(0)
    xyz = box_object(12, 0)
    uv = clicks(left, xyz, 0.5, 0)
    cal = calibrate(xyz, uv, IMAGE_SIZE)
    marks = MarkSet(
        marks=(
            Mark(feature="index_tip", frame=3, eye="left", uv=(100.5, 200.25)),
            Mark(feature="index_tip", frame=3, eye="right", uv=(90.0, 201.0)),
            Mark(
                feature="index_tip", frame=4, eye="left", uv=(101.0, 201.0), source="lk", trusted=False, note="fb 2 px"
            ),
        )
    )
    return (
        projects.Project(
            source=projects.SourceMovie(
                movie="take3.mkv", layout="separate", fps=50.0, frame_count=500, image_size=IMAGE_SIZE
            ),
            animation={"keyframes": [{"t": 0.0, "dofs": {"l_index1": 12.5}}], "version": "anything"},
        )
        .with_camera("left", {**cal.camera.to_json(), **cal.report_json()})
        .with_camera("right", right.to_json())
        .with_correspondences("left", projects.Correspondences(image_size=IMAGE_SIZE, xyz=xyz, uv=uv))
        .with_marks(marks)
        .with_spline("index_tip", "makima")
    )


def test_round_trip_keeps_everything(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    original = _full_project()
    projects.save(original, path)
    loaded = projects.load(path)
    assert loaded.source == original.source
    assert loaded.marks == original.marks
    assert loaded.spline_of("index_tip") == "makima" and loaded.spline_of("other") == "pchip"
    assert loaded.animation == original.animation  # opaque, unchanged
    assert loaded.camera("left") == original.camera("left") and loaded.camera("right") == rig(0)[1]
    assert loaded.cameras["left"]["rms_px"] == original.cameras["left"]["rms_px"]
    np.testing.assert_array_equal(loaded.correspondences["left"].uv, original.correspondences["left"].uv)
    assert projects.to_json(loaded) == projects.to_json(original)
    assert json.loads(path.read_text())["schema_version"] == projects.CURRENT_VERSION
    assert loaded.source_path(path) == tmp_path / "take3.mkv"


def test_save_is_atomic_when_the_rename_fails(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "p.json"
    projects.save(projects.Project(), path)
    before = path.read_bytes()

    def crash(src: Any, dst: Any) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(ProjectError, match="saving project .*p.json.*No space left on device"):
        projects.save(_full_project(), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]  # no temporary file left behind


def test_save_replaces_the_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    projects.save(projects.Project(), path)
    projects.save(_full_project(), path)
    assert projects.load(path).marks == _full_project().marks
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]


def test_save_into_a_missing_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ProjectError, match="saving project"):
        projects.save(projects.Project(), tmp_path / "missing" / "p.json")


def test_load_or_new(tmp_path: Path) -> None:
    project, new = projects.load_or_new(tmp_path / "p.json")
    assert new and project == projects.Project()
    projects.save(_full_project(), tmp_path / "p.json")
    assert projects.load_or_new(tmp_path / "p.json")[1] is False


def _write(tmp_path: Path, obj: Any) -> Path:
    path = tmp_path / "p.json"
    path.write_text(json.dumps(obj))
    return path


def _base() -> dict[str, Any]:
    return projects.to_json(_full_project())


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda o: o.update(schema_version=3),
            r"schema_version 3 is newer than this mirrorstim reads \(up to 2\): upgrade",
        ),
        (lambda o: o.update(schema_version="1"), "schema_version = '1': expected an integer"),
        (
            lambda o: o.update(schema_version=0),
            r"schema_version 0 cannot be read: this mirrorstim upgrades versions \[1\] to 2",
        ),
        (
            lambda o: o.update(format="something-else"),
            "format = 'something-else': expected 'mirrorstim-authoring-project'",
        ),
        (lambda o: o.update(keyframes=[]), "unknown key 'keyframes'"),
        (lambda o: o["source"].update(fps=-1), "source: fps = -1: expected a positive number"),
        (lambda o: o["source"].update(size=[1, 2]), "source: unknown key 'size'"),
        (lambda o: o["features"]["index_tip"]["marks"][0].update(colour="red"), "mark 0: unknown key 'colour'"),
        (lambda o: o["features"]["index_tip"]["marks"][0].update(eye="middle"), "eye = 'middle'"),
        (lambda o: o["features"]["index_tip"].update(spline="bezier"), "spline = 'bezier'"),
        (
            lambda o: o["features"]["index_tip"]["marks"].append(o["features"]["index_tip"]["marks"][0]),
            "two marks for feature",
        ),
        (lambda o: o["cameras"].update(middle={}), "cameras: unknown key 'middle'"),
        (lambda o: o["cameras"]["right"].update(fov_deg=200.0), "fov_deg = 200.0"),
        (lambda o: o.update(animation=[]), "animation: expected an object, got list"),
        (lambda o: o["correspondences"]["left"]["points"][0].pop("uv"), "points: expected a list of"),
    ],
)
def test_refusals(tmp_path: Path, change: Any, message: str) -> None:
    obj = _base()
    change(obj)
    with pytest.raises(ProjectError, match=message):
        projects.load(_write(tmp_path, obj))


def test_not_json_and_missing(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    path.write_text("{")
    with pytest.raises(ProjectError, match="not valid JSON"):
        projects.load(path)
    with pytest.raises(ProjectError, match="reading project file"):
        projects.load(tmp_path / "missing.json")


def test_older_versions_are_upgraded_through_migrations(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Simulate the next schema: version 3 renamed nothing but requires a migration from 2.
    seen: list[int] = []

    def two_to_three(obj: dict[str, Any]) -> dict[str, Any]:
        seen.append(obj["schema_version"])
        return {**obj, "animation": {"migrated": True}}

    monkeypatch.setattr(projects, "CURRENT_VERSION", 3)
    monkeypatch.setattr(projects, "MIGRATIONS", {**projects.MIGRATIONS, 2: two_to_three})
    obj = _base()
    obj["schema_version"] = 1
    obj["source"].pop("catalog")  # version 1 had no catalog
    loaded = projects.load(_write(tmp_path, obj))
    assert seen == [2] and loaded.animation == {"migrated": True}
    assert projects.to_json(loaded)["schema_version"] == 3


def test_a_catalog_source_resolves_in_the_project_folder(tmp_path: Path) -> None:
    project = projects.Project(source=projects.SourceMovie(movie="grasp-01", catalog="stimuli"))
    projects.save(project, tmp_path / "p.json")
    loaded = projects.load(tmp_path / "p.json")
    assert loaded.source == project.source
    assert loaded.catalog_path(tmp_path / "p.json") == tmp_path / "stimuli"
    assert loaded.source_path(tmp_path / "p.json") is None  # an id, not a file
