"""A served session as NWB: the demo's controller drives a real presenter, `presenter report --nwb`
writes the file, nwbinspector (the field's checker) finds nothing critical and no best-practice
violation, and pynwb reads back the trials, the flips and the clock offsets the session log holds."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from authoring.export import write_stimulus
from protocol.testpattern import make_stereo_frames
from tests.e2e.served import ServedPresenter
from tests.facilities import require_module
from tests.presenter.service.catalog_files import EYE_SIZE

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
SUBJECT = ["--subject", "M1", "--species", "Macaca mulatta", "--sex", "M", "--age", "P6Y"]
LAB = ["--experimenter", "Rossi, Anna", "--institution", "A University"]


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The events.tsv of a session the demo's controller ran (5 trials, a dim, a clock sync), shut down.
    Seed 2 puts the dim in a trial of "long" (1.3 s), which it lands in (0.3 s into the trial)."""
    folder = tmp_path_factory.mktemp("nwb")
    catalog = folder / "catalog"
    left, right = make_stereo_frames(40, *EYE_SIZE)  # 1.3 s: long enough for the dim 0.3 s into a trial
    write_stimulus(catalog, "long", list(left), list(right), fps=30, catalog=catalog)
    presenter = ServedPresenter.paced(folder)  # the test catalog, with "long" in it; the controller sleeps
    try:
        done = subprocess.run([sys.executable, str(ROOT / "examples" / "controller_demo.py"), "--commands",
                               presenter.commands, "--events", presenter.events, "--trials", "5", "--seed", "2", "--stimuli", "long",
                               "tp60", "tp30", "--out", str(folder / "results.json"), "--shutdown"],
                              capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        status, _, err = presenter.finish()
        assert status == 0, err[-2000:]
    finally:
        presenter.kill()
    return presenter.log_path


def write(session: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    argv = [sys.executable, "-m", "presenter", "report", str(session.parent), "--out", str(out.parent),
            "--nwb", str(out), *extra]  # fmt: skip
    return subprocess.run(argv, capture_output=True, text=True, timeout=300, check=False)


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle, delimiter="\t"))


def test_nwbinspector_finds_no_critical_issue_and_no_best_practice_violation(session: Path, tmp_path: Path) -> None:
    nwbinspector = require_module("nwbinspector", "it checks the NWB file")
    out = tmp_path / "session.nwb"
    done = write(session, out, *SUBJECT, *LAB)
    assert done.returncode == 0, done.stderr
    assert f"NWB file {out}" in done.stdout and "Traceback" not in done.stderr
    messages = list(nwbinspector.inspect_nwbfile(nwbfile_path=str(out)))
    serious = [m for m in messages if m.importance.name in ("CRITICAL", "BEST_PRACTICE_VIOLATION", "ERROR")]
    assert serious == [], "\n".join(f"{m.importance.name} {m.check_function_name}: {m.message}" for m in serious)


def test_pynwb_reads_back_the_trials_flips_and_clock_offsets_of_the_session_log(session: Path, tmp_path: Path) -> None:
    pynwb = require_module("pynwb", "it reads the NWB file back")
    out = tmp_path / "session.nwb"
    assert write(session, out, *SUBJECT).returncode == 0
    events = rows(session)
    flips = rows(session.with_name(session.name.replace("_events.tsv", "_flips.tsv")))
    clock = rows(session.with_name(session.name.replace("_events.tsv", "_clock.tsv")))
    sidecar = json.loads(session.with_suffix(".json").read_text(encoding="utf-8"))
    with pynwb.NWBHDF5IO(str(out), "r") as io:
        nwb = io.read()
        trials = nwb.trials.to_dataframe()
        assert len(trials) == len(events) == 5
        assert list(trials["trial_id"]) == [row["trial_id"] for row in events]
        assert np.allclose(trials["start_time"], [float(row["onset"]) for row in events], atol=1e-6)
        ends = [float(row["onset"]) + float(row["duration"]) for row in events]
        assert np.allclose(trials["stop_time"], ends, atol=1e-6)
        assert list(trials["controller"]) == [row["controller"] for row in events]
        assert list(trials["start_mode"]) == [row["start"] for row in events] and {"now", "at"} <= set(
            trials["start_mode"]
        )
        assert list(trials["frames_shown"]) == [int(row["frames_shown"]) for row in events]
        assert list(trials["missed_refreshes"]) == [int(row["missed_refreshes"]) for row in events]
        assert list(trials["fixation_dims"]) == [int(row["fixation_dims"]) for row in events]
        assert sum(trials["fixation_dims"]) >= 1  # the demo dims the spot in one trial
        for stimulus in ("long", "tp60", "tp30"):
            shown = [
                r
                for r in flips
                if events[[e["trial_id"] for e in events].index(r["trial_id"])]["trial_type"] == stimulus
            ]
            for eye in ("left", "right"):
                series = nwb.stimulus[f"frames_{stimulus}_{eye}"]
                assert list(series.data[:]) == [int(r["frame"]) for r in shown]
                assert np.allclose(series.get_timestamps(), [float(r["onset"]) for r in shown], atol=1e-6)
                movie = nwb.stimulus_template[f"movie_{stimulus}_{eye}"]
                assert (out.parent / movie.external_file[0]).resolve() == (
                    session.parent.parent / "catalog" / f"{stimulus}.mkv"
                ).resolve()
                assert "sha256 " in movie.description
        offsets = nwb.processing["clock"]["clock_offsets"].to_dataframe()
        origin = sidecar["t_origin_s"]["Value"]
        assert (offsets["clock"].iloc[0], offsets["offset"].iloc[0]) == ("presenter", pytest.approx(origin))
        synced = offsets[offsets["clock"] == "controller"]
        assert len(synced) == len(clock) >= 1
        assert np.allclose(synced["offset"], [origin + float(r["offset"]) for r in clock], atol=1e-6)
        assert nwb.subject.subject_id == "M1" and nwb.session_id == session.name.removesuffix("_events.tsv")
        assert f"rig {sidecar['rig']['Value']}" in nwb.devices
        assert nwb.was_generated_by[0][0] == "mirrorstim presenter"
