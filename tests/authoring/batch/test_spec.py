"""The batch spec: its grid, the variants' ids (readable, stable under reordering and additions), the
inputs hash, and bad specs refused with one message naming the file, the entry and the key."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from authoring.batch.spec import load_batch_spec
from authoring.batch.variant import inputs_sha256, variant_parameters
from authoring.commands.batch import share_cpus
from authoring.errors import BatchError

HEAD = 'schema_version = 1\nscene = "scene/SCENE.toml"\nid = "grasp"\n'
TIMES = "[[time]]\nscale = 1.0\n[[time]]\nscale = 1.5\n"
MOTIONS = (
    '[[motion]]\nname = "none"\n'
    '[[motion]]\nname = "wide"\ndofs = ["r_index_flexion1"]\noffsets_deg = [[0.1, 0.0], [0.2, -10.0], [0.3, 0.0]]\n'
)
MATERIALS = '[[material]]\nname = "scene"\n[[material]]\nname = "blue"\nbase_rgb = [0.2, 0.3, 0.9]\n'


def _spec(tmp_path: Path, text: str, name: str = "variants.toml") -> Path:
    path = tmp_path / name
    path.write_text(HEAD + text, encoding="utf-8")
    return path


def test_the_grid_is_every_combination_with_ids_in_axis_order(tmp_path: Path) -> None:
    # axes written in another order than time, motion, model, material: the ids keep that order
    spec = load_batch_spec(_spec(tmp_path, MATERIALS + MOTIONS + TIMES))
    ids = [v.id for v in spec.variants]
    assert len(ids) == 8 and len(set(ids)) == 8
    assert "grasp-x1.5-wide-blue" in ids and "grasp-x1-none-scene" in ids
    wide = next(v for v in spec.variants if v.id == "grasp-x1.5-wide-blue")
    assert wide.time is not None and wide.time.scale == 1.5
    assert wide.motion is not None and wide.motion.dofs == ("r_index_flexion1",)
    assert wide.material is not None and wide.material.material is not None
    assert wide.material.material.base_rgb == (0.2, 0.3, 0.9)
    assert spec.scene == tmp_path / "scene" / "SCENE.toml"


def test_ids_are_stable_under_reordering_and_added_entries(tmp_path: Path) -> None:
    first = {v.id for v in load_batch_spec(_spec(tmp_path, TIMES + MOTIONS, "a.toml")).variants}
    reordered = "[[time]]\nscale = 1.5\n[[time]]\nscale = 1.0\n" + MOTIONS.split("[[motion]]")[0]
    reordered += "[[motion]]" + MOTIONS.split("[[motion]]")[2] + "[[motion]]" + MOTIONS.split("[[motion]]")[1]
    second = {v.id for v in load_batch_spec(_spec(tmp_path, reordered, "b.toml")).variants}
    assert first == second
    grown = {
        v.id for v in load_batch_spec(_spec(tmp_path, TIMES + "[[time]]\nscale = 2\n" + MOTIONS, "c.toml")).variants
    }
    assert first < grown and grown - first == {"grasp-x2-none", "grasp-x2-wide"}


def test_the_id_prefix_defaults_to_the_file_name(tmp_path: Path) -> None:
    path = tmp_path / "reach.batch.toml"
    path.write_text('schema_version = 1\nscene = "s.toml"\n' + TIMES, encoding="utf-8")
    assert [v.id for v in load_batch_spec(path).variants] == ["reach-x1", "reach-x1.5"]


def test_parameters_and_inputs_hash(tmp_path: Path) -> None:
    spec = load_batch_spec(_spec(tmp_path, TIMES + MOTIONS))
    variant = next(v for v in spec.variants if v.id == "grasp-x1.5-wide")
    params = variant_parameters(variant)
    assert params["time"] == "x1.5" and params["time_scale"] == 1.5 and params["motion"] == "wide"
    assert params["motion_dofs"] == "r_index_flexion1" and params["motion_offsets_deg"] == "0.1:0,0.2:-10,0.3:0"
    anim = tmp_path / "a.json"
    anim.write_text("one", encoding="utf-8")
    files = [("scene", anim)]
    digest = inputs_sha256(variant, files, {})
    assert digest == inputs_sha256(variant, files, {})
    assert digest != inputs_sha256(spec.variants[0], files, {})
    assert digest != inputs_sha256(variant, files, {"speed": 2})
    anim.write_text("two", encoding="utf-8")
    assert digest != inputs_sha256(variant, files, {})


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "no variants: declare at least one of"),
        ("[[time]]\nscale = 0\n", "[time #1] scale = 0: expected a duration factor from 0.01 to 100"),
        ("[[time]]\nname = 'late'\n", "[time #1]: expected exactly one of scale"),
        ("[[time]]\nscale = 2\ncolour = 1\n", "[time #1]: unknown key"),
        ("[[time]]\nname = 'a b'\nscale = 2\n", "[time #1] name = 'a b': expected a name of 1 to 32"),
        ("[[time]]\nscale = 2\n[[time]]\nscale = 2.0\n", "#1 and #2 are both named 'x2'"),
        ("[[motion]]\nname = 'm'\ndofs = ['a']\n", "[motion #1]: expected both dofs and offsets_deg"),
        ("[[motion]]\nname = 'm'\ndofs = ['a']\noffsets_deg = [[1, 'x']]\n", "[motion #1] offsets_deg = "),
        (
            "[[material]]\nname = 'm'\nroughness = 2\n",
            "[material #1] roughness = 2: expected a finite number in [0, 1]",
        ),
        ("[[model]]\nmodel = 'hand-right'\nrename_prefix = 'r_'\n", "[model #1] rename_prefix = 'r_': expected"),
        ("time = 3\n", "time = 3: expected one or more [[time]] tables"),
    ],
)
def test_bad_specs_are_refused_naming_the_entry_and_key(tmp_path: Path, text: str, message: str) -> None:
    path = _spec(tmp_path, text)
    with pytest.raises(BatchError) as caught:
        load_batch_spec(path)
    assert message in str(caught.value) and str(path) in str(caught.value)


def test_an_unreadable_spec_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(BatchError, match="missing.toml"):
        load_batch_spec(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = [", encoding="utf-8")
    with pytest.raises(BatchError, match="not valid TOML"):
        load_batch_spec(bad)


def test_pool_workers_share_llvmpipes_threads_unless_the_user_chose(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    share_cpus(1)
    assert os.environ["LP_NUM_THREADS"] == "1"
    monkeypatch.setenv("LP_NUM_THREADS", "4")
    share_cpus(1)
    assert os.environ["LP_NUM_THREADS"] == "4"


def test_files_are_absolute_so_workers_elsewhere_find_them(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "specs").mkdir()
    (tmp_path / "specs" / "v.toml").write_text(HEAD + '[[model]]\nmodel = "models/other.dofs.toml"\n', encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    spec = load_batch_spec("specs/v.toml")
    (variant,) = spec.variants
    assert variant.model is not None and variant.model.model == str(tmp_path / "specs" / "models" / "other.dofs.toml")
    assert spec.scene == tmp_path / "specs" / "scene" / "SCENE.toml" and variant.id == "grasp-other"
