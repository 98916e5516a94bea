"""The session log under a disk that fills and a folder that is deleted: rows are written whole or not
at all, wait in memory (bounded) and are written once space returns; every delay and loss is worded
truly in `log` events and the sidecar; a start that cannot write its log leaves nothing behind.

The full disk is a fault-injecting `Disk` (FillingDisk); tests/e2e/test_serve_log_disk.py does the same
on a real small tmpfs."""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from presenter.core import TrialEnd
from presenter.service.errors import ServiceError
from presenter.service.eventlog import EventLog, Written
from presenter.service.log_rows import EVENT_COLUMNS, FLIP_COLUMNS
from presenter.service.rowfile import Disk, RowFile
from protocol import wire as msg
from tests.presenter.service.fakes import FakeTransport
from tests.presenter.service.test_eventlog import logged_service, read_rows, trial_logs


class FillingDisk(Disk):
    """Takes `free` more bytes, then cuts writes short and refuses them (ENOSPC) until `free` grows."""

    def __init__(self, free: int) -> None:
        self.free = free

    def write(self, fd: int, data: memoryview, offset: int) -> int:
        if self.free <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        count = os.pwrite(fd, data[: self.free], offset)
        self.free -= count
        return count


ROOM = 10**9
BOUND_S = 60.0  # for the writer thread


def until(done: Callable[[], bool], what: str) -> None:
    """Yield the CPU until the writer thread did `what` (a bound, never reached when it works)."""
    deadline = time.monotonic() + BOUND_S
    while not done():
        if time.monotonic() > deadline:
            raise AssertionError(f"the writer thread never {what}")
        os.sched_yield()


def wait_written(log: EventLog, count: int) -> list[Written]:
    """The next `count` trials' hand-backs."""
    done: list[Written] = []

    def more() -> bool:
        done.extend(log.written())
        return len(done) >= count

    until(more, f"handed back {count} trial(s)")
    return done


def with_id(end: TrialEnd, trial_id: str) -> TrialEnd:
    return dataclasses.replace(end, trial_id=trial_id, log=dataclasses.replace(end.log, trial_id=trial_id))


def test_a_row_the_disk_cuts_short_is_truncated_back_and_written_whole_later(tmp_path: Path) -> None:
    disk = FillingDisk(free=len(b"a\tb\n") + 3)
    rows = RowFile.create(tmp_path / "x.tsv", header=b"a\tb\n", disk=disk)
    assert rows.add(b"one\t1\n", count=1)
    flushed = rows.flush()
    assert flushed.error is not None and flushed.error.errno == errno.ENOSPC and flushed.waiting == 1
    assert (tmp_path / "x.tsv").read_bytes() == b"a\tb\n"  # the 3 bytes that fitted were taken back
    disk.free = ROOM
    assert rows.add(b"two\t2\n", count=1)
    flushed = rows.flush()
    assert (flushed.error, flushed.written, flushed.late) == (None, 2, 1)
    rows.close()
    assert (tmp_path / "x.tsv").read_bytes() == b"a\tb\none\t1\ntwo\t2\n"


def test_a_start_that_cannot_write_its_log_says_so_in_one_line_and_leaves_nothing(tmp_path: Path) -> None:
    for free in (0, 40, 200):  # no room, part of the events header, both headers but not the flips
        with pytest.raises(ServiceError) as refused:
            EventLog.open(tmp_path / "new" / "logs", t_origin=0.0, rig="r", refresh_hz=60.0, disk=FillingDisk(free))
        assert "cannot write the session log (nothing was left there)" in str(refused.value)
        assert "No space left on device" in str(refused.value) and "\n" not in str(refused.value)
        assert list(tmp_path.iterdir()) == []  # the folders it made are gone too
    (tmp_path / "kept").mkdir()
    headers = sum(len("\t".join(columns)) + 1 for columns in (EVENT_COLUMNS, FLIP_COLUMNS))
    with pytest.raises(ServiceError):  # the tags header is the one that does not fit
        EventLog.open(tmp_path / "kept", t_origin=0.0, rig="r", refresh_hz=60.0, tags=True,
                      disk=FillingDisk(headers + 5))  # fmt: skip
    assert (tmp_path / "kept").is_dir() and list((tmp_path / "kept").iterdir()) == []


def test_rows_a_full_disk_refuses_wait_and_are_written_in_order_when_space_returns(tmp_path: Path) -> None:
    completed, _ = trial_logs()  # 16 flips
    reference = EventLog.open(tmp_path / "ref", t_origin=10.0, rig="r", refresh_hz=60.0, session="ses-d")
    reference.trial(with_id(completed, "t0"), stim_file="tp.mkv")
    reference.close()
    headers = sum(len("\t".join(columns)) + 1 for columns in (EVENT_COLUMNS, FLIP_COLUMNS))
    row, flips = (path.stat().st_size - len("\t".join(columns)) - 1
                  for path, columns in ((reference.events_path, EVENT_COLUMNS), (reference.flips_path, FLIP_COLUMNS)))  # fmt: skip
    # The disk takes t1's rows, t2's events row and half of t2's flips (cut short), then nothing.
    disk = FillingDisk(headers + 2 * row + flips + flips // 2)
    log = EventLog.open(tmp_path, t_origin=10.0, rig="r", refresh_hz=60.0, session="ses-d", disk=disk)
    log.trial(with_id(completed, "t1"), stim_file="tp.mkv")
    assert wait_written(log, 1)[0].delayed is None
    log.trial(with_id(completed, "t2"), stim_file="tp.mkv")
    assert wait_written(log, 1)[0].delayed is None
    log.trial(with_id(completed, "t3"), stim_file="tp.mkv")  # nothing fits now
    (third,) = wait_written(log, 1)
    # t3's row is handed back before its flips are tried: wait for them (t2's and t3's) before freeing space
    until(lambda: log._flips.waiting_rows == 32, "kept t2's and t3's flips waiting")  # noqa: SLF001
    assert third.delayed is not None and third.level == "warning"
    assert third.delayed.startswith("trial 't3': its ses-d_events.tsv row is not on disk yet ([Errno 28]")
    assert "it waits in memory (1 row(s) in all) and is written when the disk takes it" in third.delayed
    for path in (log.events_path, log.flips_path):  # every row there is whole
        assert path.read_bytes().endswith(b"\n")
    assert len(read_rows(log.flips_path)) == 16 and len(read_rows(log.events_path)) == 2
    disk.free = ROOM
    log.close()
    assert [row["trial_id"] for row in read_rows(log.events_path)] == ["t1", "t2", "t3"]
    assert [row["trial_id"] for row in read_rows(log.flips_path)] == ["t1"] * 16 + ["t2"] * 16 + ["t3"] * 16
    assert [int(row["position"]) for row in read_rows(log.flips_path)] == [k // 2 for k in range(16)] * 3
    assert log.lost_rows == 0
    notices = [f"{level}: {text}" for level, text in log.notices()]
    assert any("ses-d_flips.tsv' cannot be written now ([Errno 28]" in n and "wait in memory" in n for n in notices)
    assert any(n.startswith("info:") and "ses-d_flips.tsv' is written again: 32 delayed row(s) are on disk now; "
               "none of it lost so far" in n for n in notices)  # fmt: skip
    assert any("ses-d_events.tsv' is written again: 1 delayed row(s)" in n for n in notices)
    assert not any("lost" in n and "none of it lost" not in n for n in notices)
    faults = json.loads(log.sidecar_path.read_text(encoding="utf-8"))["log_faults"]["Value"]
    assert any("trial 't3': its ses-d_events.tsv row is not on disk yet" in line for line in faults)
    assert any("is written again" in line for line in faults)


def test_past_the_bound_and_at_shutdown_rows_are_lost_counted_and_said_and_close_does_not_raise(
    tmp_path: Path,
) -> None:
    completed, _ = trial_logs()
    disk = FillingDisk(ROOM)
    log = EventLog.open(
        tmp_path, t_origin=10.0, rig="r", refresh_hz=60.0, session="ses-l", disk=disk, max_waiting_bytes=1200
    )
    disk.free = 0
    for k in range(4):  # each trial: a ~190-byte row and 16 flips of ~45 bytes: two trials fit
        log.trial(with_id(completed, f"t{k}"), stim_file="tp.mkv")
    done = wait_written(log, 4)
    assert all(d.delayed is not None and "not on disk yet" in d.delayed for d in done)
    log.close()  # the disk never came back
    lost = log.lost_rows
    assert lost == 4 + 4 * 16 and log.events_path.read_bytes().count(b"\n") == 1  # the header only
    notices = [text for _, text in log.notices()]
    assert any("its 16 row(s) of ses-l_flips.tsv are lost: 1200 bytes of rows already wait" in n for n in notices)
    assert any(n.startswith("session log: at shutdown") and "ses-l_events.tsv' still could not be written" in n
               and "its 4 waiting row(s) are lost" in n for n in notices)  # fmt: skip
    assert f"session log: {lost} row(s) of this session were never written" in notices[-1]
    faults = json.loads(log.sidecar_path.read_text(encoding="utf-8"))["log_faults"]["Value"]
    assert any("were never written" in line for line in faults)  # the sidecar goes by the real disk here


def test_a_deleted_log_folder_is_made_again_with_the_sessions_rows_at_the_next_write(tmp_path: Path) -> None:
    completed, _ = trial_logs()
    folder = tmp_path / "logs"
    log = EventLog.open(folder, t_origin=10.0, rig="r", refresh_hz=60.0, session="ses-g", tags=True)
    log.trial(with_id(completed, "before"), stim_file="tp.mkv")
    wait_written(log, 1)
    until(lambda: len(read_rows(log.flips_path)) == 16, "wrote the first trial's flips")  # the writer is idle
    shutil.rmtree(folder)
    log.trial(with_id(completed, "after"), stim_file="tp.mkv")
    assert wait_written(log, 1)[0].delayed is None
    log.close()
    assert [row["trial_id"] for row in read_rows(log.events_path)] == ["before", "after"]
    assert [row["trial_id"] for row in read_rows(log.flips_path)] == ["before"] * 16 + ["after"] * 16
    sidecar = json.loads(log.sidecar_path.read_text(encoding="utf-8"))
    assert sidecar["refresh_hz"]["Value"] == 60.0 and (folder / "ses-g_flips.json").is_file()
    assert any("ses-g_events.tsv' was gone (its folder deleted or moved); made again" in line
               for line in sidecar["log_faults"]["Value"])  # fmt: skip
    assert any("was gone" in text for _, text in log.notices())
    assert log.tags_path is not None and log.tags_path.is_file()  # made again at its close


def test_the_service_publishes_a_delayed_rows_trial_end_with_a_log_warning_that_says_so(tmp_path: Path) -> None:
    disk = FillingDisk(ROOM)
    log = EventLog.open(tmp_path, t_origin=0.0, rig="r", refresh_hz=60.0, session="ses-s", disk=disk)
    disk.free = 0
    transport = FakeTransport()
    service = logged_service(log, transport)
    try:
        transport.send(msg.Arm(stimulus="tp", trial_id="full", end_frame=1), request_id=1)
        transport.send(msg.Play(trial_id="full"), request_id=2)
        for _ in range(10_000):
            service.refresh()
            if transport.of(msg.TrialEnd):
                break
        disk.free = ROOM
    finally:
        service.close()
    assert [end.trial_id for end in transport.of(msg.TrialEnd)] == ["full"]
    texts = [(event.level, event.message) for event in transport.of(msg.LogEvent)]
    assert ("warning", next(t for _, t in texts if t.startswith("trial 'full': its ses-s_events.tsv row is not on "
                                                                  "disk yet"))) in texts  # fmt: skip
    assert not any("could not be written:" in text for _, text in texts)  # the old, untrue wording
    assert any(level == "info" and "ses-s_events.tsv' is written again" in text for level, text in texts)
    assert [row["trial_id"] for row in read_rows(log.events_path)] == ["full"]
