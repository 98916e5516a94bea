"""The session log: events.tsv rows from real trial logs, the BIDS sidecar, tag rows, refusals, text cells
that cannot break rows or run as formulas, and every trial.end published only after its row is on disk."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from presenter.core import Controller, CoreConfig, FrameFlip, PresenterCore, StimulusInfo, TrialEnd, VirtualClock
from presenter.gpu.settings import CompositorSettings
from presenter.service.errors import ServiceError
from presenter.service.eventlog import EventLog
from presenter.service.log_rows import CLOCK_COLUMNS, EVENT_COLUMNS, FLIP_COLUMNS, ClockOffset
from presenter.service.readback import TAG_COLUMNS, TagSample
from presenter.service.server import LoopConfig, Service
from presenter.service.tsv import FORMULA_STARTS, cell, uncell
from protocol import wire as msg
from protocol.testpattern import make_frame
from tests.presenter.core.driver import make_core, refresh, run_until_end
from tests.presenter.service.fakes import FakeOutput, FakeTransport, make_resident, served_catalog

TP = StimulusInfo(stimulus_id="tp", frame_count=4, fps=30.0)


def trial_logs() -> list:  # type: ignore[type-arg]
    """The trial.end of a completed trial (onset on vsync 3) and of one stopped before its onset."""
    core = make_core(TP)
    clock = VirtualClock(60.0, t0_s=10.0)
    refresh(core, clock)
    refresh(core, clock)
    core.arm("tp", trial_id="done", loops=2)
    core.play(t_received=clock.now(), next_vsync=clock.next_vsync())
    _, completed = run_until_end(core, clock)
    core.arm("tp", trial_id=9)
    core.play(t_received=clock.now(), next_vsync=clock.next_vsync(), at=clock.now() + 10.0)
    refresh(core, clock)
    core.stop(t_received=clock.now())
    _, stopped = run_until_end(core, clock)
    return [completed, stopped]


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle, delimiter="\t"))


def test_one_row_per_trial_with_bids_columns_first(tmp_path: Path) -> None:
    completed, stopped = trial_logs()
    log = EventLog.open(tmp_path, t_origin=10.0, rig="small", refresh_hz=60.0, session="ses-x")
    log.trial(completed, stim_file="tp.mkv")
    log.trial(stopped, stim_file="tp.mkv")
    log.close()
    log.close()  # idempotent
    assert [(done.end, done.delayed) for done in log.written()] == [(completed, None), (stopped, None)]
    assert log.pending == 0
    assert log.events_path == tmp_path / "ses-x_events.tsv"
    header = log.events_path.read_text(encoding="utf-8").splitlines()[0].split("\t")
    assert header[:6] == ["onset", "duration", "trial_type", "stim_file", "trial_id", "missed_refreshes"]
    first, second = read_rows(log.events_path)
    assert first["onset"] == f"{3 / 60:.6f}" and first["duration"] == f"{16 / 60:.6f}"  # 8 frames held 2
    assert (first["trial_type"], first["stim_file"], first["trial_id"], first["missed_refreshes"]) == (
        "tp",
        "tp.mkv",
        "done",
        "0",
    )
    assert (first["target_vsync"], first["onset_vsync"], first["end_vsync"], first["frames_shown"]) == (
        "3",
        "3",
        "19",
        "8",
    )
    assert (first["start_frame"], first["end_frame"], first["loops"], first["reason"]) == ("0", "3", "2", "completed")
    assert float(first["t_onset"]) - float(first["t_receipt"]) == pytest.approx(1 / 60, abs=2e-6)  # microseconds
    assert second["onset_vsync"] == "n/a" and second["duration"] == "0.000000" and second["reason"] == "stopped"
    assert float(second["onset"]) == pytest.approx(stopped.log.t_target - 10.0, abs=1e-6)
    sidecar = json.loads((tmp_path / "ses-x_events.json").read_text(encoding="utf-8"))
    assert set(EVENT_COLUMNS) <= set(sidecar) and sidecar["t_origin_s"]["Value"] == 10.0
    assert sidecar["rig"]["Value"] == "small" and "first flip" in sidecar["onset"]["Description"]


def test_every_flip_of_every_trial_is_a_row_of_the_flips_file(tmp_path: Path) -> None:
    completed, stopped = trial_logs()
    core = make_core(TP)
    clock = VirtualClock(60.0, t0_s=10.0)
    refresh(core, clock)
    core.arm("tp", trial_id="late")
    core.play(t_received=clock.now(), next_vsync=clock.next_vsync())
    clock.inject_slow(clock.swaps + 3, missed_vsyncs=2)  # the trial's 4th flip lands 2 refreshes late
    _, late = run_until_end(core, clock)
    log = EventLog.open(tmp_path, t_origin=10.0, rig="small", refresh_hz=60.0, session="ses-f")
    for end in (completed, stopped, late):
        log.trial(end, stim_file="tp.mkv")
    log.close()
    assert log.flips_path == tmp_path / "ses-f_flips.tsv"
    rows = read_rows(log.flips_path)
    assert list(rows[0]) == list(FLIP_COLUMNS)
    done = [r for r in rows if r["trial_id"] == "done"]
    assert len(done) == 16 and not [r for r in rows if r["trial_id"] == "9"]  # stopped before its onset: no flip
    assert [int(r["position"]) for r in done] == [k // 2 for k in range(16)]
    assert [int(r["frame"]) for r in done] == [k // 2 % 4 for k in range(16)]
    assert [int(r["loop"]) for r in done] == [k // 8 for k in range(16)]
    assert [int(r["vsync"]) for r in done] == list(range(3, 19)) and {r["missed"] for r in done} == {"0"}
    assert done[0]["interval"] == "n/a" and {r["interval"] for r in done[1:]} == {f"{1 / 60:.6f}"}
    assert float(done[0]["onset"]) == pytest.approx(3 / 60, abs=1e-6) and done[0]["photodiode"] == "1"
    late_rows = [r for r in rows if r["trial_id"] == "late"]
    assert [int(r["missed"]) for r in late_rows].count(2) == 1 and sum(int(r["missed"]) for r in late_rows) == 2
    assert sum(int(r["missed"]) for r in late_rows) == late.missed_refreshes
    (gap,) = [r for r in late_rows if r["missed"] == "2"]
    assert gap["interval"] == f"{3 / 60:.6f}" and int(gap["vsync"]) > int(gap["planned_vsync"])
    sidecar = json.loads((tmp_path / "ses-f_flips.json").read_text(encoding="utf-8"))
    assert set(FLIP_COLUMNS) <= set(sidecar) and sidecar["refresh_hz"]["Value"] == 60.0


def test_tag_rows_say_what_each_eye_showed(tmp_path: Path) -> None:
    settings = CompositorSettings(mode="side-by-side", size_px=(640, 240))
    screen = np.zeros((240, 640, 3), np.uint8)
    screen[:, :320] = make_frame(eye="left", index=5, width=320, height=240)
    screen[:, 320:] = make_frame(eye="left", index=5, width=320, height=240)  # the right eye got the left's
    log = EventLog.open(tmp_path, t_origin=0.0, rig="small", refresh_hz=60.0, tags=True, session="ses-t")
    log.tag_sample(TagSample(vsync=12, trial_id="t", frame=5, images={"screen": screen}, settings=settings))
    log.close()
    assert log.tags_path is not None
    rows = read_rows(log.tags_path)
    assert list(rows[0]) == list(TAG_COLUMNS)
    assert [(r["display_eye"], r["tag_eye"], r["tag_index"], r["ok"]) for r in rows] == [
        ("left", "left", "5", "true"), ("right", "left", "5", "false")]  # fmt: skip


def test_a_session_is_never_overwritten_nor_refused_and_an_unwritable_folder_is_named(tmp_path: Path) -> None:
    first = EventLog.open(tmp_path, t_origin=0.0, rig="r", refresh_hz=60.0, session="ses-1")
    first.close()
    again = [
        EventLog.open(tmp_path, t_origin=0.0, rig="r", refresh_hz=60.0, session="ses-1", tags=True) for _ in range(2)
    ]
    for log in again:
        log.close()
    assert [log.session for log in (first, *again)] == ["ses-1", "ses-1_run-2", "ses-1_run-3"]
    assert again[1].paths == (tmp_path / "ses-1_run-3_events.tsv", tmp_path / "ses-1_run-3_events.json",
                              tmp_path / "ses-1_run-3_tags.tsv")  # fmt: skip
    assert all(path.is_file() for log in (first, *again) for path in log.paths)
    # Two in the same second (the default name is the wall-clock second): the second gets a new run.
    now = [EventLog.open(tmp_path / "now", t_origin=0.0, rig="r", refresh_hz=60.0) for _ in range(2)]
    for log in now:
        log.close()
    assert now[0].session != now[1].session
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    with pytest.raises(ServiceError, match=r"--log-dir '.*file': cannot write the session log"):
        EventLog.open(blocker, t_origin=0.0, rig="r", refresh_hz=60.0)


def test_ids_that_would_break_rows_or_run_as_formulas_are_escaped_and_quoted(tmp_path: Path) -> None:
    completed, _ = trial_logs()
    ids = ['=HYPERLINK("http://x","y")', "line\u2028sep\tand\ttabs\nnewline", "\u202eevil\ufeffbom", "-3", "plain"]
    log = EventLog.open(tmp_path, t_origin=10.0, rig="small", refresh_hz=60.0, session="ses-e")
    for trial_id in ids:
        log.trial(
            dataclasses.replace(completed, log=dataclasses.replace(completed.log, trial_id=trial_id)),
            stim_file="a\tb.mkv",
        )
    log.close()
    text = log.events_path.read_text(encoding="utf-8")
    assert len(text.splitlines()) == 1 + len(ids) == len(text.split("\n")) - 1  # no line break but the rows'
    assert all(char.isprintable() or char in "\t\n" for char in text)
    rows = read_rows(log.events_path)
    assert all(len(row) == len(EVENT_COLUMNS) and None not in row for row in rows)  # no stray tab
    cells = [row["trial_id"] for row in rows]
    assert cells == ["'=HYPERLINK(\"http://x\",\"y\")", "line\\u2028sep\\tand\\ttabs\\nnewline",
                     "\\u202eevil\\ufeffbom", "'-3", "plain"]  # fmt: skip
    assert [uncell(value) for value in cells] == ids and rows[0]["stim_file"] == "a\\tb.mkv"


@given(st.text(max_size=30))
def test_every_text_cell_is_one_safe_cell_and_reads_back_exactly(text: str) -> None:
    written = cell(text)
    assert written.isprintable() and "\t" not in written
    assert not written.startswith(FORMULA_STARTS)
    assert uncell(written) == text


def test_cells_of_numbers_and_missing_values() -> None:
    assert [cell(v) for v in (None, True, 0.5, 3, "a\tb\nc")] == ["n/a", "true", "0.500000", "3", "a\\tb\\nc"]


def logged_service(log: EventLog, transport: FakeTransport) -> Service:
    """A service on the virtual clock with the test pattern `tp` (4 frames at 30 fps) resident."""
    core = PresenterCore(CoreConfig(refresh_hz=60.0))
    make_resident(core, "tp", 4, 30.0)
    return Service(core=core, clock=VirtualClock(60.0), output=FakeOutput(), transport=transport,
                   catalog=served_catalog(("tp", 4, 30.0)), event_log=log, rig_name="test",
                   config=LoopConfig(lockstep=True))  # fmt: skip


class RecordingTransport(FakeTransport):
    """Notes, for every published trial.end, whether its row was on disk and fsynced by then."""

    def __init__(self, log_path: list[Path], order: list[str]) -> None:
        super().__init__()
        self.log_path = log_path
        self.order = order
        self.on_disk: list[bool] = []

    def publish(self, topic: bytes, body: bytes) -> None:
        super().publish(topic, body)
        if topic == b"trial.end":
            self.order.append("publish")
            trial_id = self.events[-1].trial_id  # type: ignore[attr-defined]
            self.on_disk.append(any(row["trial_id"] == str(trial_id) for row in read_rows(self.log_path[0])))


def test_a_trial_end_is_published_only_after_its_row_is_written_and_fsynced(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    order: list[str] = []
    real_fsync = os.fsync

    def fsync(fd: int) -> None:
        real_fsync(fd)
        if os.readlink(f"/proc/self/fd/{fd}").endswith("_events.tsv"):  # the flips file has its own
            order.append("fsync")

    monkeypatch.setattr(os, "fsync", fsync)
    log = EventLog.open(tmp_path, t_origin=0.0, rig="small", refresh_hz=60.0, session="ses-f")
    order.clear()  # the header's fsync
    transport = RecordingTransport([log.events_path], order)
    service = logged_service(log, transport)
    try:
        for trial in range(3):
            transport.send(msg.Arm(stimulus="tp", trial_id=trial, end_frame=1), request_id=2 * trial + 1)
            transport.send(msg.Play(trial_id=trial), request_id=2 * trial + 2)
            for _ in range(10_000):  # refreshes until the writer thread has the row on disk
                service.refresh()
                if len(transport.of(msg.TrialEnd)) > trial:
                    break
    finally:
        service.close()
    assert [end.trial_id for end in transport.of(msg.TrialEnd)] == [0, 1, 2]
    assert transport.on_disk == [True, True, True]
    assert order == ["fsync", "publish"] * 3
    assert log.flips_path is not None
    assert [row["trial_id"] for row in read_rows(log.flips_path)] == [str(k) for k in range(3) for _ in range(4)]


def test_each_trial_names_its_controller_start_and_dims_and_the_clock_file_has_the_offsets(tmp_path: Path) -> None:
    core = make_core(TP)
    clock = VirtualClock(60.0, t0_s=10.0)
    refresh(core, clock)
    core.set_fixation(core.fixation.changed(visible=True))
    core.arm("tp", trial_id="a", loops=3, by=Controller(key=b"\x01", name="task"))
    at = clock.now() + 0.1
    core.play(t_received=clock.now(), next_vsync=clock.next_vsync(), at=at, by=Controller(key=b"\x01", name="task"))
    dims = []
    for k in range(60):  # dimmed for refreshes 10-14 and 20-24 of the loop: two dims
        core.set_fixation(core.fixation.changed(dimmed=k in range(10, 15) or k in range(20, 25)))
        step = refresh(core, clock)
        dims.extend(step.of(FrameFlip))
        if step.of(TrialEnd):
            (end,) = step.of(TrialEnd)
            break
    log = EventLog.open(tmp_path, t_origin=10.0, rig="small", refresh_hz=60.0, session="ses-c")
    log.trial(end, stim_file="tp.mkv")
    log.clock_offset(ClockOffset(t_presenter=11.0, source="controller", offset_s=-2.5, uncertainty_s=1e-4,
                                 controller="task"))  # fmt: skip
    log.clock_offset(ClockOffset(t_presenter=12.0, source="lsl", offset_s=0.25))
    log.close()
    (row,) = read_rows(log.events_path)
    assert (row["controller"], row["start"], float(row["at"])) == ("task", "at", pytest.approx(at, abs=1e-6))
    flips = read_rows(log.flips_path)
    dimmed = [r["dimmed"] for r in flips]
    assert dimmed == [str(int(flip.dimmed)) for flip in dims] and "1" in dimmed
    runs = sum(1 for before, now in zip(["0", *dimmed], dimmed, strict=False) if now == "1" and before == "0")
    assert row["fixation_dims"] == str(runs)
    rows = read_rows(log.clock_path)
    assert list(rows[0]) == list(CLOCK_COLUMNS)
    assert [(r["source"], r["controller"], r["offset"], r["uncertainty"]) for r in rows] == [
        ("controller", "task", "-2.500000", "0.000100"),
        ("lsl", "n/a", "0.250000", "n/a"),
    ]
    assert rows[0]["onset"] == "1.000000"
