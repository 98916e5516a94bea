"""Files read from a catalog are bounded before they are read: a huge (sparse) manifest, a FIFO and a
symbolic link loop are refused by what they are, without reading them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w

from protocol.errors import StimulusFormatError
from protocol.schema import MAX_FILE_BYTES
from protocol.stimulus import read_catalog, read_catalog_entries, read_manifest

HUGE_BYTES = 1536 << 20  # a sparse file of 1.5 GB: takes no disk, would take 1.5 GB of memory if read


def _catalog(folder: Path, manifest: str) -> Path:
    (folder / "catalog.toml").write_text(
        tomli_w.dumps({"schema_version": 1, "stimulus": [{"id": "big", "manifest": manifest}]}), encoding="utf-8"
    )
    return folder


def test_a_sparse_huge_manifest_is_refused_naming_the_limit(tmp_path: Path) -> None:
    path = tmp_path / "big.stim.toml"
    with path.open("wb") as handle:
        handle.truncate(HUGE_BYTES)
    with pytest.raises(StimulusFormatError) as raised:
        read_manifest(path)
    assert f"{HUGE_BYTES} bytes: expected a file of at most {MAX_FILE_BYTES} bytes (nothing of it was read)" in str(
        raised.value
    )
    _catalog(tmp_path, path.name)
    catalog, broken = read_catalog_entries(tmp_path)
    assert catalog.ids == ("big",) and broken == ()  # the entry itself is fine; reading its manifest is refused


def test_refusing_a_huge_manifest_does_not_read_it(tmp_path: Path) -> None:
    """Peak memory of a child that reads it: far below the file's size (a read would be 1.5 GB). The peak
    is the child's own VmHWM, which starts afresh at exec; ru_maxrss would carry over the forking test
    process's peak (over 1 GB late in a full run)."""
    path = tmp_path / "big.stim.toml"
    with path.open("wb") as handle:
        handle.truncate(HUGE_BYTES)
    script = (
        "import re, sys\n"
        "from protocol.errors import StimulusFormatError\n"
        "from protocol.stimulus import read_manifest\n"
        "try:\n    read_manifest(sys.argv[1])\nexcept StimulusFormatError:\n    pass\n"
        "status = open('/proc/self/status', encoding='ascii').read()\n"
        "print(int(re.search(r'VmHWM:\\s+(\\d+) kB', status)[1]) * 1024)\n"
    )
    done = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) < HUGE_BYTES // 4


def test_a_fifo_named_as_a_manifest_is_refused_without_opening_it(tmp_path: Path) -> None:
    path = tmp_path / "fifo.stim.toml"
    os.mkfifo(path)  # opening it for reading would block until a writer came
    with pytest.raises(StimulusFormatError, match="not a regular file"):
        read_manifest(path)


def test_a_symlink_loop_in_a_catalog_is_reported_as_a_loop(tmp_path: Path) -> None:
    (tmp_path / "a.stim.toml").symlink_to(tmp_path / "b.stim.toml")
    (tmp_path / "b.stim.toml").symlink_to(tmp_path / "a.stim.toml")
    with pytest.raises(StimulusFormatError, match="symbolic link loop"):
        read_manifest(tmp_path / "a.stim.toml")
    _catalog(tmp_path, "a.stim.toml")
    with pytest.raises(StimulusFormatError, match="an existing manifest .*a.stim.toml' is a symbolic link loop"):
        read_catalog(tmp_path)
