"""`presenter serve --lsl`: trial markers on a Lab Streaming Layer outlet, read back with a StreamInlet,
each stamped with its flip time on the LSL clock: the event's presenter time plus the one offset the
presenter measured when the outlet opened (and logged), whatever the machine's load made it."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

from presenter.core import FrameMissed as CoreMissed
from presenter.core import TrialOnset as CoreOnset
from presenter.service.lsl import marker
from protocol import StimulusLoaded, TrialEnd, TrialOnset
from tests.e2e.served import ServedPresenter
from tests.facilities import require_module
from tests.presenter.service.catalog_files import SMALL_RIG, write_catalog

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def pylsl() -> ModuleType:
    return require_module("pylsl", "the lsl extra: presenter serve --lsl")


def test_onsets_and_ends_reach_an_inlet_at_their_flip_times(
    tmp_path: Path, pylsl: ModuleType, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MIRRORSTIM_LOG_LEVEL", "INFO")  # the offset's log line
    catalog = write_catalog(tmp_path / "catalog", broken=False)
    rig = tmp_path / f"lsl-{os.getpid()}.toml"  # the stream is named after the rig: this run's own
    rig.write_text(SMALL_RIG.replace('kind = "virtual"', 'kind = "paced"'), encoding="utf-8")
    served = ServedPresenter.start(rig, catalog, tmp_path / "logs", "--lsl")
    inlet = None
    try:
        source = f"mirrorstim-lsl-{os.getpid()}-{socket.gethostname()}"
        found = pylsl.resolve_byprop("source_id", source, timeout=30)
        assert len(found) == 1 and found[0].type() == "Markers" and found[0].name() == f"mirrorstim-lsl-{os.getpid()}"
        inlet = pylsl.StreamInlet(found[0])
        inlet.open_stream(timeout=30)
        with served.connect("lsl-test") as client:
            assert client.load("tp30").state == "loading"
            assert client.wait_event(StimulusLoaded, timeout_s=60).ok
            client.arm("tp30", trial_id="t1")
            client.play("t1")
            onset = client.wait_event(TrialOnset, timeout_s=30)
            end = client.wait_event(TrialEnd, timeout_s=60)
            client.shutdown()
        markers = {}
        while "trial.end" not in markers:
            sample, stamp = inlet.pull_sample(timeout=30)
            assert sample is not None, f"markers so far: {markers}"
            body = json.loads(sample[0])
            markers[body["event"]] = (body, stamp)
        body, stamp = markers["trial.onset"]
        assert (body["trial_id"], body["stimulus"], body["vsync"]) == ("t1", "tp30", onset.vsync)
        onset_offset = stamp - onset.t_flip
        body, stamp = markers["trial.end"]
        assert (body["reason"], body["frames_shown"], body["missed_refreshes"]) == (
            "completed", end.frames_shown, end.missed_refreshes)  # fmt: skip
        end_offset = stamp - end.t_end
        status, _, err = served.finish()
        assert status == 0, err
        logged = re.search(r"LSL clock = presenter clock ([+-]\d+\.\d{6}) s", err)
        assert logged is not None, err
        # Both stamps are their events' presenter times moved by the logged offset (printed to 1 us).
        assert onset_offset == pytest.approx(float(logged[1]), abs=1e-6)
        assert end_offset == pytest.approx(float(logged[1]), abs=1e-6)
        # The session's NWB file keeps that offset, so the lab can put its times on the LSL clock.
        pynwb = require_module("pynwb", "it reads the NWB file back")
        log = served.log_path
        out = tmp_path / "lsl.nwb"
        report = subprocess.run([sys.executable, "-m", "presenter", "report", str(log.parent), "--out", str(tmp_path),
                                 "--nwb", str(out)], capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
        assert report.returncode == 0, report.stderr
        origin = json.loads(log.with_suffix(".json").read_text(encoding="utf-8"))["t_origin_s"]["Value"]
        with pynwb.NWBHDF5IO(str(out), "r") as io:
            offsets = io.read().processing["clock"]["clock_offsets"].to_dataframe()
        lsl = offsets[offsets["clock"] == "lsl"]
        assert len(lsl) == 1 and lsl["controller"].iloc[0] == "n/a"
        # a time of the file plus the row's offset is the LSL clock: the onset's marker stamp
        assert float(onset.t_flip) - origin + float(lsl["offset"].iloc[0]) == pytest.approx(
            onset_offset + onset.t_flip, abs=1e-5
        )
    finally:
        if inlet is not None:
            inlet.close_stream()
        served.kill()


def test_markers_are_compact_json_of_the_events_that_have_one() -> None:
    onset = CoreOnset(trial_id=7, stimulus_id="grasp", t_received=1.0, at=None, target_vsync=60, t_target=2.0,
                      vsync=61, t_flip=2.0167, late_refreshes=1)  # fmt: skip
    text, t = marker(onset) or ("", 0.0)
    assert json.loads(text) == {
        "event": "trial.onset",
        "trial_id": 7,
        "stimulus": "grasp",
        "vsync": 61,
        "target_vsync": 60,
    }
    assert t == 2.0167 and " " not in text
    missed = CoreMissed(trial_id="a", stimulus_id="grasp", vsync=70, t_flip=3.0, missed_vsyncs=(68, 69),
                        frames_hit=(4, 5), positions_hit=(4, 5))  # fmt: skip
    assert json.loads(marker(missed)[0])["frames"] == [4, 5]  # type: ignore[index]


def test_without_pylsl_the_flag_is_one_line_naming_the_extra(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import builtins

    from presenter.service.errors import ServiceError
    from presenter.service.lsl import LslMarkers

    real_import = builtins.__import__

    def no_pylsl(name: str, *args, **kwargs):  # type: ignore[no-untyped-def]
        if name == "pylsl":
            raise ImportError("No module named 'pylsl'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pylsl)
    with pytest.raises(ServiceError, match=r"--lsl: .* pip install 'mirrorstim\[lsl\]'"):
        LslMarkers.open(rig="x", now=lambda: 0.0)
