"""protocol.util.atomic_files: the one atomic writer keeps the mode, never shares a temporary file,
leaves no half-written file and removes what killed writers left."""

from __future__ import annotations

import os
import stat
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from protocol.util import atomic_files
from protocol.util.atomic_files import (
    STALE_AFTER_S,
    remove_stale_temps,
    replacing,
    staged_name,
    temp_path,
    temp_pattern,
    write_atomic,
    write_file,
)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_text_and_bytes_are_written_and_nothing_else_is_left(tmp_path: Path) -> None:
    write_atomic(tmp_path / "a.toml", "x = 1\n")
    write_atomic(tmp_path / "b.png", b"\x89PNG")
    assert (tmp_path / "a.toml").read_bytes() == b"x = 1\n"
    assert (tmp_path / "b.png").read_bytes() == b"\x89PNG"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.toml", "b.png"]


def test_a_new_file_gets_the_umask_mode_not_a_private_one(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "new.json", "{}")
        plain = tmp_path / "plain.json"
        plain.write_text("{}", encoding="utf-8")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "new.json") == _mode(plain) == 0o644


def test_replacing_a_file_keeps_its_mode(tmp_path: Path) -> None:
    path = tmp_path / "catalog.toml"
    path.write_text("old", encoding="utf-8")
    for mode in (0o600, 0o664, 0o640):
        path.chmod(mode)
        write_atomic(path, "new")
        assert _mode(path) == mode and path.read_text(encoding="utf-8") == "new"


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "pose.json"
    write_atomic(path, "old")

    def full(src: Any, dst: Any) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OSError, match="No space left"):
        write_atomic(path, "new")
    assert path.read_text(encoding="utf-8") == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["pose.json"]


def test_a_write_that_raises_midway_leaves_nothing_half_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "pose.json"
    write_atomic(path, "old")

    def fail(fd: int) -> None:
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", fail)  # the payload is in the temporary file, not yet on disk
    with pytest.raises(OSError, match="Input/output error"):
        write_atomic(path, "new " * 10_000)
    assert path.read_text(encoding="utf-8") == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["pose.json"]


def test_write_file_names_what_and_where(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"^writing pose file '.*missing/p.json': No such file"):
        write_file(tmp_path / "missing" / "p.json", "{}", "pose file", error=ValueError)


def test_concurrent_writers_of_one_target_use_their_own_temporary_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "shared.json"
    temps: list[Path] = []
    real = atomic_files._create_temp
    both_open = threading.Barrier(2)

    def create(target: Path) -> tuple[int, Path]:
        fd, tmp = real(target)
        temps.append(tmp)
        both_open.wait(timeout=10)  # each writer holds its temporary file open while the other makes its own
        return fd, tmp

    monkeypatch.setattr(atomic_files, "_create_temp", create)
    errors: list[BaseException] = []

    def writer(text: str) -> None:
        try:
            write_atomic(path, text)
        except BaseException as exc:  # noqa: BLE001 - handed to the test thread
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(text,)) for text in ("a" * 1000, "b" * 1000)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert len(set(temps)) == 2 and all(tmp.parent == tmp_path for tmp in temps)
    assert path.read_text(encoding="utf-8") in ("a" * 1000, "b" * 1000)
    assert [p.name for p in tmp_path.iterdir()] == ["shared.json"]


def test_a_name_clash_takes_another_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    tokens = iter(["7a4e" * 4, "7a4e" * 4, "f4ee" * 4])
    monkeypatch.setattr(atomic_files.secrets, "token_hex", lambda n: next(tokens))
    taken = temp_path(tmp_path / "a.json", "7a4e" * 4)
    taken.write_text("another writer's", encoding="utf-8")
    write_atomic(tmp_path / "a.json", "{}")
    assert taken.read_text(encoding="utf-8") == "another writer's"
    assert (tmp_path / "a.json").read_text(encoding="utf-8") == "{}"


def test_a_save_removes_stale_temporaries_of_its_target_only(tmp_path: Path) -> None:
    path = tmp_path / "a.json"
    dead = temp_path(path, "dead" * 4)
    live = temp_path(path, "0123456789abcdef")
    other = temp_path(tmp_path / "b.json", "dead" * 4)
    for leftover in (dead, live, other):
        leftover.write_text("half", encoding="utf-8")
    old = time.time() - STALE_AFTER_S - 1
    for leftover in (dead, other):
        os.utime(leftover, (old, old))
    write_atomic(path, "{}")
    assert not dead.exists() and live.exists() and other.exists()
    assert remove_stale_temps(path, now=time.time() + STALE_AFTER_S + 1) == [live]


def test_the_pattern_of_a_name_with_glob_characters_matches_only_its_own(tmp_path: Path) -> None:
    target = tmp_path / "take[1].json"
    own = temp_path(target, "ab" * 8)
    lookalike = temp_path(tmp_path / "take1.json", "ab" * 8)
    for leftover in (own, lookalike):
        leftover.write_text("half", encoding="utf-8")
    assert sorted(tmp_path.glob(temp_pattern(target))) == [own]
    assert remove_stale_temps(target, now=time.time() + STALE_AFTER_S + 1) == [own]


def test_a_save_leaves_staged_files_and_longer_names_temporaries_alone(tmp_path: Path) -> None:
    """`.grasp.stim.toml.<pid>-<token>.tmp` is a staged manifest (its writer's pid says whether it is
    dead: remove_dead_staging's call), `.catalog.toml.<token>.tmp` a save of catalog.toml, not of
    `catalog`, and `.a.json.<8 characters>.tmp` an older version's name: no save of these targets
    removes them, however old."""
    manifest, catalog = tmp_path / "grasp.stim.toml", tmp_path / "catalog"
    staged = staged_name(manifest, "abcdef01", "tmp")
    longer = temp_path(tmp_path / "catalog.toml", "0123456789abcdef")
    older = tmp_path / ".a.json.k1ll3d00.tmp"
    own = temp_path(manifest, "fedcba9876543210")
    old = time.time() - STALE_AFTER_S - 1
    for leftover in (staged, longer, older, own):
        leftover.write_text("half", encoding="utf-8")
        os.utime(leftover, (old, old))
    write_atomic(manifest, "id = 'grasp'\n")
    write_atomic(catalog, "c")
    write_atomic(tmp_path / "a.json", "{}")
    assert staged.exists() and longer.exists() and older.exists() and not own.exists()
    assert sorted(tmp_path.glob(temp_pattern(manifest))) == []
    with pytest.raises(ValueError, match="16 lower-case hex digits"):
        temp_path(manifest, "k1ll3d")


def test_a_file_a_library_writes_itself_replaces_its_target_keeping_the_mode(tmp_path: Path) -> None:
    path = tmp_path / "ses.nwb"
    path.write_bytes(b"old")
    path.chmod(0o640)
    with replacing(path) as partial:
        assert partial.parent == tmp_path and partial.match(temp_pattern(path)) and partial.exists()
        assert path.read_bytes() == b"old"  # the target is untouched until the block ends
        partial.write_bytes(b"new")
    assert path.read_bytes() == b"new" and _mode(path) == 0o640
    assert sorted(tmp_path.iterdir()) == [path]


def test_a_library_that_fails_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "report.png"
    path.write_bytes(b"old")
    with pytest.raises(ValueError, match="half"), replacing(path) as partial:
        partial.write_bytes(b"half a picture")
        raise ValueError("half written")
    assert path.read_bytes() == b"old" and sorted(tmp_path.iterdir()) == [path]
