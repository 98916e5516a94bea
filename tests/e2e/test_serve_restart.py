"""A presenter restarted while a controller waits (its requests time out only while no presenter is there); SIGTERM, SIGINT and shutdown end it cleanly (exit 0, log
closed), also after the launcher closed its stdout; one killed right after a trial.end has that trial logged."""

from __future__ import annotations

import csv
import re
import signal
from pathlib import Path

import pytest

from protocol import RequestTimeoutError, Status, StimulusLoaded, TrialEnd
from tests.e2e.served import ServedPresenter, handshake
from tests.presenter.service.catalog_files import write_catalog, write_rig

pytestmark = pytest.mark.slow


def test_the_client_times_out_clearly_and_reconnects_to_the_restarted_presenter(tmp_path: Path) -> None:
    rig, catalog = write_rig(tmp_path), write_catalog(tmp_path / "catalog", broken=False)
    first = ServedPresenter.start(rig, catalog, tmp_path / "logs-1")
    second = client = None
    try:
        client = first.connect("patient", timeout_s=60.0)  # a loaded machine's live replies never time out
        for _ in range(3):  # the old presenter's log events get to seq 3 or more
            handshake(client, "patient")
        assert client.status().state == "idle"
        first.signal(signal.SIGTERM)
        status, out, err = first.finish()
        assert status == 0, err
        assert "presenter serve: stopped after" in out
        assert first.log_path.read_text(encoding="utf-8").startswith("onset\tduration\ttrial_type")
        with pytest.raises(RequestTimeoutError) as lost:  # nobody is there to answer, however fast the machine
            client.request(Status(), timeout_s=1.0)
        message = str(lost.value)
        assert f"no reply from the presenter at {first.commands} to 'status'" in message
        assert "within 1 s" in message and "the next request will try again" in message
        second = ServedPresenter.start(rig, catalog, tmp_path / "logs-2", commands=first.commands, events=first.events)
        assert client.status().state == "idle"  # the same client, reconnected
        handshake(client, "patient")  # the event subscription reconnected too
        restarted = [gap for gap in client.gaps if gap.restarted]
        assert restarted and restarted[0].topic == "log"  # seq went back: numbered afresh by the new presenter
        second.signal(signal.SIGINT)
        status, out, err = second.finish()
        assert status == 0, err
        assert re.search(r"stopped after \d+ refreshes", out)
    finally:
        if client is not None:
            client.close()
        first.kill()
        if second is not None:
            second.kill()


@pytest.mark.parametrize("how", ["shutdown", "SIGTERM"])
def test_a_stdout_closed_by_the_launcher_does_not_change_the_exit_status(tmp_path: Path, how: str) -> None:
    served = ServedPresenter.start(
        write_rig(tmp_path), write_catalog(tmp_path / "catalog", broken=False), tmp_path / "logs"
    )
    try:
        assert served.process.stdout is not None
        served.process.stdout.close()  # the launcher read the ready line and went away
        if how == "shutdown":
            with served.connect("closer") as client:
                client.shutdown()
        else:
            served.signal(signal.SIGTERM)
        status, _, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err
    assert "Traceback" not in err and "BrokenPipeError" not in err
    assert served.log_path.is_file()


def test_a_presenter_killed_right_after_a_trial_end_has_that_trial_in_its_log(tmp_path: Path) -> None:
    served = ServedPresenter.start(
        write_rig(tmp_path), write_catalog(tmp_path / "catalog", broken=False), tmp_path / "logs"
    )
    try:
        with served.connect("witness") as client:
            client.load("tp60")
            client.wait_event(StimulusLoaded, timeout_s=30, match=lambda e: e.stimulus == "tp60")
            for trial in range(5):
                client.arm("tp60", f"k{trial}", end_frame=0)
                client.play()
                client.wait_event(TrialEnd, timeout_s=30, match=lambda e, t=trial: e.trial_id == f"k{t}")
            served.process.kill()  # at once: no shutdown, no flush, no goodbye
            served.finish()
    finally:
        served.kill()
    with served.log_path.open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    assert [row["trial_id"] for row in rows] == [f"k{trial}" for trial in range(5)]
