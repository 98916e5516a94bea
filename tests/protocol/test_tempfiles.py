"""What killed runs staged and never renamed: which leftovers the next run removes, and which it leaves
(a live writer's, a replaced folder's old copy whose replacement is not in place)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from protocol.tempfiles import (
    STAGED_OF_DEAD_PID_AFTER_S,
    STAGED_WITHOUT_PID_AFTER_S,
    describe_removed,
    remove_dead_staging,
    staged_name,
    temp_target,
)


def dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_staged_names_say_their_writer_and_their_target() -> None:
    name = staged_name(Path("cat/grasp.mkv"), "0123abcd", "tmp")
    assert name == Path(f"cat/.grasp.mkv.{os.getpid()}-0123abcd.tmp")
    assert temp_target(name) == Path("cat/grasp.mkv")
    assert temp_target(Path("cat/.catalog.toml.k2j_a9zz.tmp")) == Path("cat/catalog.toml")  # an atomic save's
    assert temp_target(Path("cat/grasp.mkv")) is None


def test_what_a_dead_writer_staged_is_removed_and_a_live_writers_is_left(tmp_path: Path) -> None:
    pid = dead_pid()
    dead_file = tmp_path / f".grasp.mkv.{pid}-0123abcd.tmp"
    dead_file.write_bytes(bytes(1000))
    dead_folder = tmp_path / f".img-left.{pid}-0123abcd.tmpdir"
    dead_folder.mkdir()
    (dead_folder / "000000.png").write_bytes(bytes(500))
    live = staged_name(tmp_path / "other.mkv", "89abcdef", "tmp")  # this process: a run in progress
    live.write_bytes(b"x")
    kept = [tmp_path / "grasp.mkv", tmp_path / ".hidden-notes.txt"]  # none of a staging's names
    for path in kept:
        path.write_bytes(b"x")
    removed = remove_dead_staging(tmp_path)
    assert [(item.path, item.size_bytes) for item in removed] == [(dead_file, 1000), (dead_folder, 500)]
    assert {item.why for item in removed} == {f"writer pid {pid} gone"}
    assert sorted(tmp_path.iterdir()) == sorted([live, *kept])
    line = describe_removed(tmp_path, removed)
    assert "\n" not in line and line.startswith(f"removed 2 temporary files that killed runs left in '{tmp_path}'")
    assert dead_file.name in line and dead_folder.name in line


def test_the_age_bounds_for_a_reused_pid_and_for_a_name_without_a_pid(tmp_path: Path) -> None:
    reused = staged_name(tmp_path / "a.mkv", "0123abcd", "tmp")  # a live pid: another process's after a day
    unowned = tmp_path / ".b.mkv.0123abcd.tmp"  # an older version's name
    for path in (reused, unowned):
        path.write_bytes(b"x")
    written = max(path.stat().st_mtime for path in (reused, unowned))
    assert remove_dead_staging(tmp_path, now=written + STAGED_WITHOUT_PID_AFTER_S - 1) == []
    assert [item.path for item in remove_dead_staging(tmp_path, now=written + STAGED_WITHOUT_PID_AFTER_S)] == [unowned]
    assert [item.path for item in remove_dead_staging(tmp_path, now=written + STAGED_OF_DEAD_PID_AFTER_S)] == [reused]


def test_an_old_folder_goes_only_once_its_replacement_is_in_place(tmp_path: Path) -> None:
    old = tmp_path / f".img-left.{dead_pid()}-0123abcd.old"
    old.mkdir()
    assert remove_dead_staging(tmp_path) == []  # the target is missing: the old copy is all there is
    (tmp_path / "img-left").mkdir()
    assert [item.path for item in remove_dead_staging(tmp_path)] == [old]


def test_a_folder_that_is_not_there_has_nothing_to_remove(tmp_path: Path) -> None:
    assert remove_dead_staging(tmp_path / "missing") == []
