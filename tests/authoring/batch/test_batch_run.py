"""Batches rendered for real (llvmpipe): resume by inputs hash, failure isolation, the process pool
behind `authoring batch`, and the same batch code on a dask.distributed LocalCluster.

Scenes are the render example at 192x72 and 6 frames, so each variant renders in well under a second.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring.batch import load_batch_spec, plan_batch, run_batch
from authoring.cli import main
from authoring.media import open_movie
from protocol.stimulus import read_catalog, read_entry_manifest
from tests.authoring.batch.conftest import SPEC
from tests.facilities import require_module

pytestmark = pytest.mark.gl


@pytest.fixture
def threads() -> Iterator[cf.Executor]:
    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        yield pool


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, Any], str]:
    status = main(["batch", *argv, "--json"])
    out, err = capsys.readouterr()
    return status, json.loads(out) if out.strip().startswith("{") else {}, err


def test_the_pool_renders_every_variant_and_a_second_run_renders_nothing(
    gl_ctx: Any, batch: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    catalog = tmp_path / "stimuli"
    capsys.readouterr()
    status, summary, err = _run(capsys, str(batch), "--catalog", str(catalog), "--workers", "2")
    assert status == 0, err
    ids = {"grasp-x1-scene", "grasp-x1-red", "grasp-x2-scene", "grasp-x2-red"}
    assert set(summary["rendered"]) == ids and summary["skipped"] == [] and summary["failed"] == []
    listed = read_catalog(catalog)
    assert set(listed.ids) == ids
    manifest = read_entry_manifest(catalog, listed.lookup("grasp-x2-red"))  # type: ignore[arg-type]
    assert manifest.frame_count == 11  # 6 frames played twice as long: 11 frames at the same fps
    assert manifest.provenance["variant.time_scale"] == 2.0 and manifest.provenance["variant.material"] == "red"
    assert len(str(manifest.provenance["batch.inputs_sha256"])) == 64
    assert manifest.provenance["scene"] == "SCENE.toml"  # the user's real scene, hashed as it is
    assert sorted(p.name for p in (tmp_path / "scene").iterdir()) == [
        "SCENE.toml", "ball.pose.json", "grasp.anim.json", "left.cam.json", "right.cam.json",
    ]  # nothing written next to the user's files  # fmt: skip
    red, scene = (list(open_movie(i, catalog=catalog).pairs(5, 6))[0][0] for i in ("grasp-x1-red", "grasp-x1-scene"))
    assert int(np.count_nonzero((red[..., 0] > 200) & (red[..., 1] < 60))) > 50  # the unlit red hand
    assert int(np.count_nonzero((scene[..., 0] > 200) & (scene[..., 1] < 60))) == 0
    assert main(["catalog", "verify", str(catalog)]) == 0
    capsys.readouterr()
    # resumed: every manifest matches its inputs hash, so nothing renders
    status, summary, err = _run(capsys, str(batch), "--catalog", str(catalog), "--workers", "2")
    assert status == 0, err
    assert summary["rendered"] == [] and set(summary["skipped"]) == ids


def test_a_changed_input_renders_only_the_variants_it_touches(
    gl_ctx: Any, batch: Path, tmp_path: Path, threads: cf.Executor
) -> None:
    catalog = tmp_path / "stimuli"
    first = run_batch(plan_batch(load_batch_spec(batch), catalog), threads)
    assert len(first.rendered) == 4
    batch.write_text(SPEC.replace("[0.9, 0.1, 0.1]", "[0.1, 0.9, 0.1]"), encoding="utf-8")
    plan = plan_batch(load_batch_spec(batch), catalog)
    assert {p.id: p.state for p in plan.variants} == {
        "grasp-x1-scene": "up to date", "grasp-x1-red": "stale", "grasp-x2-scene": "up to date", "grasp-x2-red": "stale",
    }  # fmt: skip
    assert [o.id for o in run_batch(plan, threads).rendered] == ["grasp-x1-red", "grasp-x2-red"]
    animation = tmp_path / "scene" / "grasp.anim.json"
    animation.write_text(animation.read_text(encoding="utf-8").replace('"fps": 50.0', '"fps": 25.0'), encoding="utf-8")
    assert {p.state for p in plan_batch(load_batch_spec(batch), catalog).variants} == {"stale"}
    # a stimulus whose media went missing is rendered again too
    (catalog / "grasp-x1-scene.mkv").unlink()
    assert plan_batch(load_batch_spec(batch), catalog).variants[0].state == "stale"


def test_a_failing_variant_is_reported_and_the_others_are_rendered(
    gl_ctx: Any, batch: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    broken = tmp_path / "broken.dofs.toml"
    broken.write_text("this is not a DOF table", encoding="utf-8")
    batch.write_text(SPEC + '[[model]]\nmodel = "hand-right"\n[[model]]\nname = "broken"\nmodel = "broken.dofs.toml"\n')
    catalog = tmp_path / "stimuli"
    capsys.readouterr()
    status, summary, err = _run(capsys, str(batch), "--catalog", str(catalog), "--workers", "2")
    assert status == 1
    failed = {item["id"]: item["error"] for item in summary["failed"]}
    assert set(failed) == {f"grasp-x{t}-broken-{m}" for t in (1, 2) for m in ("scene", "red")}
    assert all("broken.dofs.toml" in error for error in failed.values())
    assert len(summary["rendered"]) == 4 and all("-hand-right-" in i for i in summary["rendered"])
    lines = [line for line in err.splitlines() if line.startswith("authoring batch: variant ")]
    assert len(lines) == 4 and all("failed:" in line and "broken.dofs.toml" in line for line in lines)
    assert "Traceback" not in err
    assert set(read_catalog(catalog).ids) == set(summary["rendered"])
    # the next run tries only the failed ones again
    status, summary, _ = _run(capsys, str(batch), "--catalog", str(catalog), "--workers", "1")
    assert status == 1 and summary["rendered"] == [] and len(summary["skipped"]) == 4 and len(summary["failed"]) == 4


def test_dry_run_lists_ids_and_state_and_renders_nothing(
    gl_ctx: Any, batch: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], threads: cf.Executor
) -> None:
    catalog = tmp_path / "stimuli"
    spec = load_batch_spec(batch)
    plan = plan_batch(spec, catalog)
    run_batch(type(plan)(spec=spec, catalog=catalog, variants=plan.variants[:1]), threads)
    capsys.readouterr()
    assert main(["batch", str(batch), "--catalog", str(catalog), "--dry-run"]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines() == [
        "grasp-x1-scene  up to date  time=x1 material=scene",
        "grasp-x1-red  new  time=x1 material=red",
        "grasp-x2-scene  new  time=x2 material=scene",
        "grasp-x2-red  new  time=x2 material=red",
    ]
    assert "4 variants: 1 up to date, 3 to render" in err
    assert read_catalog(catalog).ids == ("grasp-x1-scene",)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--workers", "0"], "--workers 0: expected 1 to 256"),
        (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "give one of them"),
        (["--scheduler", "nonsense"], "--scheduler nonsense: cannot connect (missing port number"),
    ],
)
def test_bad_options_are_one_line(
    gl_ctx: Any, batch: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    status, _, err = _run(capsys, str(batch), "--catalog", str(tmp_path / "c"), *argv)
    assert status == 1 and message in err and len(err.strip().splitlines()) == 1


def test_the_same_batch_runs_on_a_dask_local_cluster(
    gl_ctx: Any, batch: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    distributed = require_module("distributed", "the cluster extra: authoring batch --scheduler")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        catalog = tmp_path / "stimuli"
        capsys.readouterr()
        status, summary, err = _run(
            capsys, str(batch), "--catalog", str(catalog), "--scheduler", cluster.scheduler_address
        )
        assert status == 0, err
        assert len(summary["rendered"]) == 4 and summary["failed"] == []
        assert len(read_catalog(catalog).ids) == 4
        workers = {str(read_entry_manifest(catalog, e).provenance["renderer"]) for e in read_catalog(catalog).entries}  # type: ignore[arg-type]
        assert len(workers) == 1 and "llvmpipe" in workers.pop()
        status, summary, _ = _run(
            capsys, str(batch), "--catalog", str(catalog), "--scheduler", cluster.scheduler_address
        )
        assert status == 0 and summary["rendered"] == [] and len(summary["skipped"]) == 4
    finally:
        cluster.close()
