"""protocol.util.json_files: the one JSON reader (bounded, standard input for "-") and writer (atomic)."""

from __future__ import annotations

import io
import math
from pathlib import Path

import pytest

from protocol.schema import MAX_FILE_BYTES
from protocol.util.json_files import dumps, read_json, write_json


class Refused(Exception):
    pass


def test_a_written_file_reads_back(tmp_path: Path) -> None:
    data = {"dofs": {"index_mcp": 0.5}, "root": None, "tips": ["index"]}
    write_json(tmp_path / "p.json", data, "pose file", error=Refused)
    assert read_json(tmp_path / "p.json", "pose file", error=Refused) == data
    assert (tmp_path / "p.json").read_text(encoding="utf-8") == dumps(data) + "\n"


def test_standard_input_is_read_for_a_dash(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO('{"a": 1}'))
    assert read_json("-", "goals file", error=Refused) == {"a": 1}


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("{", "not valid JSON"),
        ('{"a": NaN}', "not finite"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ],
)
def test_a_bad_file_is_the_callers_error_naming_it(tmp_path: Path, text: str, reason: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(Refused, match=rf"^reading pose file '{path}': .*{reason}"):
        read_json(path, "pose file", error=Refused)


def test_a_missing_file_and_a_folder_are_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(Refused, match=r"reading camera file '.*nope.json': file not found"):
        read_json(tmp_path / "nope.json", "camera file", error=Refused)
    with pytest.raises(Refused, match="not a regular file"):
        read_json(tmp_path, "camera file", error=Refused)


def test_reading_is_bounded_before_a_byte_is_read(tmp_path: Path) -> None:
    path = tmp_path / "huge.json"
    with path.open("wb") as handle:
        handle.truncate(MAX_FILE_BYTES + 1)  # sparse: nothing of it is on disk, nor read
    with pytest.raises(Refused, match=rf"^reading features file '{path}': {MAX_FILE_BYTES + 1} bytes: expected"):
        read_json(path, "features file", error=Refused)


def test_values_json_has_no_form_for_are_refused_and_nothing_is_written(tmp_path: Path) -> None:
    with pytest.raises(Refused, match=r"^writing pose file '.*p.json': Out of range float"):
        write_json(tmp_path / "p.json", {"a": math.nan}, "pose file", error=Refused)
    assert list(tmp_path.iterdir()) == []
