"""`presenter report`: the summary and the picture of a session log, and refusals of logs it cannot read."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from presenter.cli import main
from presenter.core import TrialEnd, VirtualClock
from presenter.service.eventlog import EventLog
from tests.presenter.core.driver import make_core, refresh, run_until_end
from tests.presenter.service.test_eventlog import TP

TAB_RED = np.array([40, 39, 214])  # BGR of matplotlib's tab:red: flips after missed refreshes, late onsets


def session(folder: Path, *, late: bool) -> list[TrialEnd]:
    """Three trials of 4 frames held 2 refreshes; with `late`, the second has a flip 2 refreshes late
    and the third an onset 1 refresh late."""
    core = make_core(TP)
    clock = VirtualClock(60.0, t0_s=10.0)
    ends = []
    log = EventLog.open(folder, t_origin=10.0, rig="small", refresh_hz=60.0, session="ses-r")
    try:
        for trial in range(3):
            refresh(core, clock)
            core.arm("tp", trial_id=f"t{trial}")
            core.play(t_received=clock.now(), next_vsync=clock.next_vsync())
            if late and trial == 1:
                clock.inject_slow(clock.swaps + 3, missed_vsyncs=2)
            if late and trial == 2:
                clock.inject_slow(clock.swaps, missed_vsyncs=1)
            _, end = run_until_end(core, clock)
            log.trial(end, stim_file="tp.mkv")
            ends.append(end)
    finally:
        log.close()
    return ends


def red_pixels(path: Path) -> int:
    image = cv2.imread(str(path))
    assert image is not None and image.shape[0] > 500 and image.shape[1] > 800
    return int(np.count_nonzero(np.all(np.abs(image.astype(int) - TAB_RED) < 12, axis=-1)))


def test_the_summary_counts_what_the_log_holds_and_the_picture_marks_the_misses(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ends = session(tmp_path / "logs", late=True)
    assert main(["report", str(tmp_path / "logs"), "--out", str(tmp_path / "out"), "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["sessions"]
    assert row["session"] == "ses-r" and row["trials"] == 3
    assert row["frames_shown"] == sum(end.frames_shown for end in ends) == 11  # the late flip skipped a frame
    assert row["missed_refreshes"] == sum(end.missed_refreshes for end in ends) == 3
    assert row["late_onsets"] == 1 and row["flips"] == sum(len(end.log.flips) for end in ends)
    median, longest = row["interval_ms"]
    assert median == pytest.approx(1000 / 60, abs=0.01) and longest == pytest.approx(3000 / 60, abs=0.01)
    assert row["report"] == str(tmp_path / "out" / "ses-r_report.png")
    assert red_pixels(Path(row["report"])) > 50


def test_a_clean_session_draws_no_red_and_prints_one_line_per_session(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    session(tmp_path, late=False)
    assert main(["report", str(tmp_path)]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    assert line.startswith(
        "ses-r: 3 trials, 12 frames shown in 24 flips, 0 refreshes missed, 0 late onsets; onset latency"
    )
    assert red_pixels(tmp_path / "ses-r_report.png") == 0
    assert not list(tmp_path.glob("*.partial"))


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda d: (d / "ses-r_events.tsv").write_text("onset\tduration\n1\t2\n", encoding="utf-8"),
         "ses-r_events.tsv': no column trial_type, stim_file"),
        (lambda d: (d / "ses-r_flips.tsv").write_text(
            (d / "ses-r_flips.tsv").read_text(encoding="utf-8").replace("\t0\t1\t0\n", "\tmany\t1\t0\n", 1), encoding="utf-8"),
         "ses-r_flips.tsv' row 2, column missed: 'many' is not a number"),
        (lambda d: (d / "ses-r_events.json").write_text("{", encoding="utf-8"), "ses-r_events.json': cannot be read"),
        (lambda d: [p.unlink() for p in d.iterdir()], "no session in it"),
    ],
)  # fmt: skip
def test_a_log_it_cannot_read_is_one_line_naming_the_file(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    damage,
    message: str,  # type: ignore[no-untyped-def]
) -> None:
    session(tmp_path, late=False)
    damage(tmp_path)
    assert main(["report", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("presenter report: ") and message in err and err.count("\n") == 1
    assert not (tmp_path / "ses-r_report.png").exists()


def test_an_unknown_session_names_the_ones_there(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    session(tmp_path, late=False)
    assert main(["report", str(tmp_path), "--session", "ses-x"]) == 1
    err = capsys.readouterr().err
    assert "--session 'ses-x': no such session" in err and "(it has ses-r)" in err


def test_a_last_row_cut_short_is_left_out_and_said_and_a_bad_row_before_it_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    session(tmp_path, late=False)
    flips = tmp_path / "ses-r_flips.tsv"
    whole = flips.read_text(encoding="utf-8")
    flips.write_text(whole + "t9\t0\t0\t0\t40\t", encoding="utf-8")  # a presenter killed mid-row
    assert main(["report", str(tmp_path), "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["sessions"]
    assert row["flips"] == 24 and row["trials"] == 3
    (note,) = row["notes"]
    assert "ses-r_flips.tsv' row 26 (the last) is cut short (6 of 12 cells)" in note and "left out" in note
    flips.write_text(whole + "t9\t0\t0\t0\t40\t40\t0.1\t0.1\tn/a\t0\t1\t0", encoding="utf-8")  # no line break
    assert main(["report", str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert (
        out[0].startswith("ses-r: 3 trials, 12 frames shown in 24 flips")
        and "(the last) is cut short (no line break at its end)" in out[1]
    )
    lines = whole.splitlines(keepends=True)
    flips.write_text("".join([*lines[:5], "t0\t1\n", *lines[5:]]), encoding="utf-8")
    assert main(["report", str(tmp_path)]) == 1
    assert "ses-r_flips.tsv' row 6: expected 12 cells" in capsys.readouterr().err


def test_the_faults_the_log_recorded_are_said_and_an_empty_session_is_skipped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    session(tmp_path, late=False)
    sidecar = tmp_path / "ses-r_events.json"
    data = json.loads(sidecar.read_text(encoding="utf-8"))
    data["log_faults"] = {"Description": "...", "Value": ["t warning: one", "t error: 3 row(s) were never written"]}
    sidecar.write_text(json.dumps(data), encoding="utf-8")
    (tmp_path / "ses-a_events.tsv").write_bytes(b"")  # what a failed start of an older presenter left
    assert main(["report", str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("ses-r: 3 trials")
    assert out[1].startswith("  ses-r: the session log recorded 2 fault(s) writing it (log_faults in")
    assert out[1].endswith("the last: t error: 3 row(s) were never written")
    assert (
        out[2]
        == f"'{tmp_path / 'ses-a_events.tsv'}' is empty (a presenter start that could not write its log): skipped"
    )
