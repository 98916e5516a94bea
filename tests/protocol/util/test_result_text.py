"""A result as text (protocol.util.result_text): `key: value` lines, tables where the result holds them,
read back against the values, and `authoring fk`'s text against its --json."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from authoring.cli import main
from protocol.util.result_text import result_lines, text_table


def columns_of(line: str) -> list[str]:
    return line.split()


def test_scalars_and_lists_of_scalars_stay_key_value_lines() -> None:
    assert result_lines({"id": "grasp", "frames": 25, "fps": 12.5, "eye_size": [768, 288], "none": None}) == [
        "id: grasp",
        "frames: 25",
        "fps: 12.5",
        "eye_size: [768, 288]",
        "none: None",
    ]


def test_records_become_a_table_with_their_keys_as_headings() -> None:
    lines = result_lines({"failed": [{"id": "grasp-slow", "error": "no such model"}, {"id": "g", "seconds": 1.5}]})
    assert lines[0] == "failed:"
    header, first, second = lines[1:]
    assert columns_of(header) == ["id", "error", "seconds"]
    assert first.index("no such model") == header.index("error")  # text columns start under their heading
    assert columns_of(second) == ["g", "-", "1.5"]
    assert second.endswith("1.5") and header.endswith("seconds")  # numbers end under it
    assert len(second) == len(header)


def test_named_values_are_spread_over_aligned_number_columns() -> None:
    tips = {"thumb": [0.0754177488, 0.0730184116, 0.0862121542], "index_tip": [-0.0388248159, 0.159738317, 0.05]}
    lines = result_lines({"tips": tips})
    assert lines[0] == "tips:" and all(line.startswith("  ") for line in lines[1:])
    rows = [columns_of(line) for line in lines[1:]]
    assert [row[0] for row in rows] == list(tips)
    for name, *cells in rows:
        assert [float(cell) for cell in cells] == pytest.approx(tips[name], rel=1e-5)
    assert len({len(line) for line in lines[1:]}) == 1  # every column ends at the same place


def test_a_record_of_records_keys_its_rows_and_keeps_short_lists_in_one_cell() -> None:
    nodes = {"wrist": {"position": [0.0, 0.0, 0.0]}, "thumb1": {"position": [0.021, 0.022, 0.011]}}
    lines = result_lines({"nodes": nodes})
    assert columns_of(lines[1]) == ["position"] and lines[1].startswith("  ") and lines[1].strip() == "position"
    assert lines[2].split(None, 1) == ["wrist", "0 0 0"] and lines[3].split(None, 1) == ["thumb1", "0.021 0.022 0.011"]


def test_what_has_no_table_shape_stays_one_line_of_json() -> None:
    deep = {"frames": [{"t": 0.0, "dofs": {"a": 1.0}}], "empty": {}, "mixed": [{"a": 1}, 2]}
    assert result_lines(deep) == ['frames: [{"t": 0.0, "dofs": {"a": 1.0}}]', "empty: {}", 'mixed: [{"a": 1}, 2]']


def test_text_table_aligns_numbers_right_and_text_left() -> None:
    assert text_table([["a", "1", "x"], ["bbb", "100", "yy"]], header=["name", "n", "tag"]) == [
        "name    n  tag",
        "a       1  x",
        "bbb   100  yy",
    ]
    assert text_table([]) == []


def test_fk_prints_its_tips_as_a_table_of_the_json_values(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"dofs": {"r_index_flexion1": 0.3}}), encoding="utf-8")
    assert main(["fk", "--model", "hand-right", str(pose), "--json"]) == 0
    tips = json.loads(capsys.readouterr().out)["tips"]
    assert main(["fk", "--model", "hand-right", str(pose)]) == 0
    lines = capsys.readouterr().out.splitlines()
    start = lines.index("tips:") + 1
    rows = {row[0]: [float(cell) for cell in row[1:]] for row in map(columns_of, lines[start : start + len(tips)])}
    assert list(rows) == list(tips)
    for name, xyz in tips.items():
        assert rows[name] == pytest.approx(xyz, rel=1e-5, abs=1e-9)
