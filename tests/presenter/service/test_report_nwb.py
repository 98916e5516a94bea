"""`presenter report --nwb` on session logs made here: what a session without a catalog or a subject
still holds (trials, flips' missed refreshes, photodiode transitions), flips regular to the
nanosecond (one trial on a steady display) as a start and a rate, and bad calls as one line."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from presenter.cli import main
from presenter.core import StimulusInfo, VirtualClock
from presenter.service.eventlog import EventLog
from tests.facilities import require_module
from tests.presenter.core.driver import make_core, refresh, run_until_end
from tests.presenter.service.test_report import session


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle, delimiter="\t"))


def test_a_session_without_catalog_keeps_its_trials_missed_refreshes_and_photodiode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pynwb = require_module("pynwb", "it reads the NWB file back")
    session(tmp_path, late=True)
    out = tmp_path / "out" / "ses-r.nwb"
    assert main(["report", str(tmp_path), "--nwb", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"NWB file {out}" in printed and "no catalog folder" in printed  # no movies: said, not refused
    events, flips = rows(tmp_path / "ses-r_events.tsv"), rows(tmp_path / "ses-r_flips.tsv")
    with pynwb.NWBHDF5IO(str(out), "r") as io:
        nwb = io.read()
        trials = nwb.trials.to_dataframe()
        assert list(trials["trial_id"]) == [row["trial_id"] for row in events]
        assert np.allclose(trials["start_time"], [float(row["onset"]) for row in events], atol=1e-6)
        assert list(trials["start_mode"]) == ["now"] * 3 and list(trials["controller"]) == ["n/a"] * 3
        missed = nwb.processing["display"]["missed_refreshes"].to_dataframe()
        late = [row for row in flips if row["missed"] != "0"]
        assert len(late) >= 2 and list(missed["refreshes"]) == [int(row["missed"]) for row in late]
        assert np.allclose(missed["timestamp"], [float(row["onset"]) for row in late], atol=1e-6)
        lit = nwb.processing["display"]["photodiode"].to_dataframe()
        levels = [row["photodiode"] == "1" for row in flips]
        changes = [k for k, level in enumerate(levels) if level != (levels[k - 1] if k else False)]
        assert list(lit["is_lit"]) == [levels[k] for k in changes]
        assert "fixation_dims" not in nwb.processing["display"].data_interfaces  # never dimmed: no empty table
        assert len(nwb.stimulus) == 2 and not nwb.stimulus_template  # frames per eye, no movie to point at
        assert nwb.subject is None


def test_nwb_calls_that_cannot_work_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    session(tmp_path, late=False)
    assert main(["report", str(tmp_path), "--subject", "M1"]) == 1
    assert capsys.readouterr().err.strip().endswith("give --nwb OUT.nwb too")
    for made in tmp_path.glob("ses-r_*"):  # a second session, of another name
        made.rename(tmp_path / made.name.replace("ses-r", "ses-s"))
    session(tmp_path, late=False)
    assert main(["report", str(tmp_path), "--nwb", str(tmp_path / "x.nwb")]) == 1
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1
        and "name one with --session (of ses-r, ses-s)" in err
        and not (tmp_path / "x.nwb").exists()
    )


def test_one_trial_on_a_steady_display_is_a_start_and_a_rate_which_nwbinspector_takes(tmp_path: Path) -> None:
    pynwb = require_module("pynwb", "it reads the NWB file back")
    nwbinspector = require_module("nwbinspector", "it checks the NWB file")
    # 50 Hz: a refresh is 0.02 s, exact in the logs' six decimals (at 60 Hz they round it unevenly)
    core = make_core(StimulusInfo(stimulus_id="tp", frame_count=4, fps=25.0), refresh_hz=50.0)
    clock = VirtualClock(50.0, t0_s=10.0)
    refresh(core, clock)
    core.arm("tp", trial_id="only", loops=3)
    core.play(t_received=clock.now(), next_vsync=clock.next_vsync())
    _, end = run_until_end(core, clock)  # every flip a refresh apart, to the nanosecond
    log = EventLog.open(tmp_path, t_origin=10.0, rig="small", refresh_hz=50.0, session="ses-one")
    log.trial(end, stim_file="tp.mkv")
    log.close()
    out = tmp_path / "ses-one.nwb"
    assert main(["report", str(tmp_path), "--nwb", str(out), "--subject", "M1", "--species", "Macaca mulatta",
                 "--sex", "F", "--age", "P5Y"]) == 0  # fmt: skip
    flips = rows(tmp_path / "ses-one_flips.tsv")
    with pynwb.NWBHDF5IO(str(out), "r") as io:
        series = io.read().stimulus["frames_tp_left"]
        assert series.timestamps is None and series.rate == pytest.approx(50.0)
        assert np.allclose(series.get_timestamps(), [float(row["onset"]) for row in flips], atol=1e-9)
    checks = {m.check_function_name for m in nwbinspector.inspect_nwbfile(nwbfile_path=str(out))}
    assert "check_regular_timestamps" not in checks
