"""End to end: a served presenter whose session log is on a 2 MiB tmpfs that fills mid-session, that has
a few free pages at the start, or whose log folder is deleted; and two presenters on one ipc path.

The tmpfs needs mount permission (root or CAP_SYS_ADMIN: CI runs as root), a facility
(`tests.facilities.skip_or_fail`); it is always unmounted after the test. Trials are counted, never
timed: a tmpfs page holds a dozen trial rows, so trials are played until one row does not fit."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from protocol import LogEvent, PresenterClient, RequestTimeoutError, StimulusLoaded, TrialEnd
from tests.e2e.served import ServedPresenter
from tests.facilities import tmpfs
from tests.presenter.service.catalog_files import write_catalog, write_rig

pytestmark = pytest.mark.slow

PAGE = 4096
MAX_TRIALS_UNTIL_FULL = 60  # a page of events.tsv holds about 16 rows


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 2 MiB tmpfs, unmounted after the test."""
    with tmpfs(tmp_path / "disk", "size=2M", "the full-disk tests mount a 2 MiB tmpfs") as folder:
        yield folder


def fill(disk: Path, *, leave_pages: int = 0) -> Path:
    """A file that takes every free page of the tmpfs but `leave_pages`."""
    filler = disk / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        while True:
            try:
                os.write(fd, bytes(PAGE))
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
                break
        os.ftruncate(fd, max(0, os.fstat(fd).st_size - leave_pages * PAGE))
    finally:
        os.close(fd)
    return filler


def serve(tmp_path: Path, log_dir: Path) -> ServedPresenter:
    return ServedPresenter.start(write_rig(tmp_path), write_catalog(tmp_path / "catalog", broken=False), log_dir)


def play(client: PresenterClient, trial_id: str) -> TrialEnd:
    client.arm("tp30", trial_id, end_frame=1)
    client.play()
    return client.wait_event(TrialEnd, timeout_s=30, match=lambda e: e.trial_id == trial_id)


def load(client: PresenterClient) -> None:
    if client.load("tp30").state == "loading":
        assert client.wait_event(StimulusLoaded, timeout_s=30, match=lambda e: e.stimulus == "tp30").ok


def logged(client: PresenterClient, text: str) -> LogEvent:
    return client.wait_event(LogEvent, timeout_s=30, match=lambda e: text in e.message)


def play_until_a_row_waits(client: PresenterClient) -> tuple[list[str], LogEvent]:
    """Trials until one's events.tsv row does not fit the full disk: (the trials, its log warning)."""
    played = []
    for k in range(MAX_TRIALS_UNTIL_FULL):
        played.append(f"full-{k}")
        play(client, played[-1])
        try:
            return played, client.wait_event(
                LogEvent,
                timeout_s=0.5,
                match=lambda e, trial=played[-1]: f"'{trial}': its" in e.message and "not on disk yet" in e.message,
            )
        except RequestTimeoutError:  # that row fitted the page: the published trial.end came without one
            continue
    raise AssertionError(f"{MAX_TRIALS_UNTIL_FULL} trials and every row fitted: the disk is not full")


def report(log_dir: Path, out: Path) -> dict[str, object]:
    done = subprocess.run([sys.executable, "-m", "presenter", "report", str(log_dir), "--out", str(out), "--json"],
                          capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    (session,) = json.loads(done.stdout)["sessions"]
    assert isinstance(session, dict)
    return session


def test_a_disk_that_fills_mid_session_delays_rows_and_loses_none_once_space_returns(
    tmp_path: Path, small_disk: Path
) -> None:
    served = serve(tmp_path, small_disk / "logs")
    try:
        with served.connect("filler") as client:
            load(client)
            play(client, "before")
            filler = fill(small_disk)
            played, warning = play_until_a_row_waits(client)
            assert warning.level == "warning" and "No space left on device" in warning.message
            assert "it waits in memory" in warning.message and "could not be written:" not in warning.message
            logged(client, "_events.tsv' cannot be written now")
            filler.unlink()
            play(client, "after")
            logged(client, "_events.tsv' is written again")
            client.shutdown()
        status, out, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err
    assert "Traceback" not in err and "could not be written" not in out
    rows = served.log_path.read_text(encoding="utf-8").splitlines()[1:]
    assert [row.split("\t")[4] for row in rows] == ["before", *played, "after"]
    summary = report(small_disk / "logs", tmp_path / "out")
    assert summary["trials"] == len(played) + 2 and summary["flips"] == 4 * (len(played) + 2)
    assert any("fault(s) writing it" in note for note in summary["notes"])  # type: ignore[attr-defined]


@pytest.mark.parametrize("stop", ["shutdown", "sigterm"])
def test_shutdown_and_sigterm_on_a_full_disk_exit_0_and_say_what_was_lost(
    tmp_path: Path, small_disk: Path, stop: str
) -> None:
    served = serve(tmp_path, small_disk / "logs")
    try:
        with served.connect("full") as client:
            load(client)
            fill(small_disk)
            played, _ = play_until_a_row_waits(client)
            if stop == "shutdown":
                client.shutdown()
            else:
                served.signal(signal.SIGTERM)
        status, out, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err
    assert "Traceback" not in err and "row(s) of this session were never written" in err
    assert "still could not be written" in err and "row(s) of it could not be written (stderr says why)" in out
    text = served.log_path.read_text(encoding="utf-8")
    assert text.endswith("\n") and len(text.splitlines()) == len(played)  # header, every row but the last: whole
    (small_disk / "filler").unlink()
    assert report(small_disk / "logs", tmp_path / "out")["trials"] == len(played) - 1


@pytest.mark.parametrize("pages", [0, 2, 3])
def test_a_start_with_a_few_free_pages_is_one_line_and_leaves_nothing(
    tmp_path: Path, small_disk: Path, pages: int
) -> None:
    fill(small_disk, leave_pages=pages)
    argv = [sys.executable, "-m", "presenter", "serve", "--rig", str(write_rig(tmp_path)), "--catalog",
            str(write_catalog(tmp_path / "catalog", broken=False)), "--commands", "tcp://127.0.0.1:*",
            "--events", "tcp://127.0.0.1:*", "--log-dir", str(small_disk / "logs")]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 1 and done.stdout == ""
    assert done.stderr.count("\n") == 1, done.stderr
    assert done.stderr.startswith(f"presenter serve: --log-dir '{small_disk / 'logs'}': cannot write the session log")
    assert "No space left on device" in done.stderr
    assert sorted(path.name for path in small_disk.iterdir()) == ["filler"]


def test_a_deleted_log_folder_is_made_again_with_every_trial(tmp_path: Path) -> None:
    served = serve(tmp_path, tmp_path / "logs")
    try:
        with served.connect("deleter") as client:
            load(client)
            play(client, "before")
            shutil.rmtree(tmp_path / "logs")
            play(client, "after")
            assert "made again with the session's rows so far" in logged(client, "was gone").message
            client.shutdown()
        status, _, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err
    rows = served.log_path.read_text(encoding="utf-8").splitlines()[1:]
    assert [row.split("\t")[4] for row in rows] == ["before", "after"]
    assert report(tmp_path / "logs", tmp_path / "out")["flips"] == 8


def test_a_second_presenter_on_one_ipc_path_is_refused_and_the_first_keeps_serving(tmp_path: Path) -> None:
    commands, events = f"ipc://{tmp_path}/commands", f"ipc://{tmp_path}/events"
    first = ServedPresenter.start(write_rig(tmp_path), write_catalog(tmp_path / "catalog", broken=False),
                                  tmp_path / "logs", commands=commands, events=events)  # fmt: skip
    try:
        argv = [sys.executable, "-m", "presenter", "serve", "--rig", str(write_rig(tmp_path)), "--catalog",
                str(tmp_path / "catalog"), "--commands", commands, "--events", events, "--log-dir",
                str(tmp_path / "second")]  # fmt: skip
        second = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
        assert second.returncode == 1 and second.stdout == "" and second.stderr.count("\n") == 1, second.stderr
        assert second.stderr.startswith(f"presenter serve: cannot bind the commands (ROUTER) socket to '{commands}': "
                                        "a running process listens on")  # fmt: skip
        assert not (tmp_path / "second").exists()
        with first.connect("after-the-second") as client:
            assert client.status().state == "idle"  # the first still answers its endpoint
            client.shutdown()
        status, _, err = first.finish()
    finally:
        first.kill()
    assert status == 0, err
