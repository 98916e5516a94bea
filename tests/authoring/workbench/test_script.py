"""The event-injection hook: scripted steps become the window's own input events, once it is idle."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from authoring.errors import AuthoringError
from authoring.workbench.gui.events import Char, CloseRequest, Key, MouseButton, MouseMove
from authoring.workbench.gui.script import STEP_OPTIONS, read_script


class _Target:
    def __init__(self) -> None:
        self.busy = 0
        self.shots: list[str] = []
        self.asked: list[int | None] = []  # what each idle() was asked to allow of a running fit

    def image_to_window(self, eye: str, uv: tuple[float, float]) -> tuple[float, float]:
        return (uv[0] + (0 if eye == "left" else 500), uv[1] + 40)

    def item_rect(self, label: str) -> tuple[float, float, float, float]:
        if label != "Calibrate left":
            raise KeyError(label)
        return (10.0, 20.0, 110.0, 40.0)

    def curve_to_window(self, frame: float, value: float) -> tuple[float, float]:
        return (100 + 10 * frame, 300 - value)

    def idle(self, fits_done: int | None = None) -> bool:
        self.asked.append(fits_done)
        self.busy -= 1
        return self.busy < 0

    def screenshot(self, name: str) -> None:
        self.shots.append(name)


def _run(steps: list[dict[str, Any]], tmp_path: Path, target: _Target) -> list[list[Any]]:
    (tmp_path / "s.json").write_text(json.dumps({"steps": steps}))
    script = read_script(tmp_path / "s.json")
    out = []
    while not script.finished:
        out.append(script.events(target))
    return out


def test_scripts_become_the_window_s_own_events_once_the_gui_is_idle(tmp_path: Path) -> None:
    target = _Target()
    target.busy = 3  # the first step waits for three busy frames
    frames_ = _run([{"click_image": {"eye": "right", "uv": [10.5, 20.25]}}, {"click": "Calibrate left"},
                    {"key": "z", "keys": ["left_ctrl"]}, {"text": "tip"}, {"screenshot": "a.png"}, {"close": True}],
                   tmp_path, target)  # fmt: skip
    events = [e for frame in frames_ for e in frame]
    assert frames_[:3] == [[], [], []]
    assert events[:3] == [
        MouseMove(x=510.5, y=60.25),
        MouseButton(button=0, down=True),
        MouseButton(button=0, down=False),
    ]
    assert MouseMove(x=60.0, y=30.0) in events
    assert [e for e in events if isinstance(e, Key)] == [
        Key(name="left_ctrl", down=True),
        Key(name="z", down=True),
        Key(name="z", down=False),
        Key(name="left_ctrl", down=False),
    ]
    assert Char(text="tip") in events and events[-1] == CloseRequest() and target.shots == ["a.png"]


def test_a_curve_drag_goes_between_points_of_the_curve_views_axes_or_from_a_widget(tmp_path: Path) -> None:
    steps = [{"drag_curve": {"from": [1, 10.0], "to": [3, -20.0]}, "keys": ["left_shift"]},
             {"drag_curve": {"from": "Calibrate left", "to": [0, 0.0]}}]  # fmt: skip
    events = [e for frame in _run(steps, tmp_path, _Target()) for e in frame]
    moves = [e for e in events if isinstance(e, MouseMove)]
    assert moves[:6] == [MouseMove(x=110.0, y=290.0), MouseMove(x=115.0, y=297.5), MouseMove(x=120.0, y=305.0),
                         MouseMove(x=125.0, y=312.5), MouseMove(x=130.0, y=320.0), MouseMove(x=60.0, y=30.0)]  # fmt: skip
    assert moves[-1] == MouseMove(x=100.0, y=300.0) and events[0] == Key(name="left_shift", down=True)
    assert [e.down for e in events if isinstance(e, MouseButton)] == [True, False, True, False]


@pytest.mark.parametrize("hold", ["after_fits", "after_pairs"])
def test_a_step_after_fits_or_pairs_holds_a_running_job_there_until_its_events_are_in(
    tmp_path: Path, hold: str
) -> None:
    (tmp_path / "s.json").write_text(json.dumps({"steps": [{"click": "Calibrate left", hold: 2}, {"frames": 1}]}))
    script, target = read_script(tmp_path / "s.json"), _Target()
    holds = [script.job_hold()]
    while not script.finished:
        script.events(target)
        holds.append(script.job_hold())
    # held at 2 until the click's last frame is out (move, press, release, keys released), then free
    assert target.asked == [2, None] and holds == [2, 2, 2, 2, None, None]


@pytest.mark.parametrize(("steps", "message"), [
    ([{"click": "x", "key": "z"}], "exactly one of"),
    ([{"key": "hyper"}], "key 'hyper'"),
    ([{"click": "x", "button": 1}], "unknown key 'button' for a click step"),
    ([{"click": "x", "after_fits": -1}], r"step 0: after_fits = -1: expected a number of frames fitted >= 0"),
    ([{"key": "z", "after_fits": 1}], "unknown key 'after_fits' for a key step"),
    ([{"close": True, "after_pairs": 1.5}], r"step 0: after_pairs = 1.5: expected a number of pairs drawn >= 0"),
    ([{"click": "x", "after_pairs": 1, "after_fits": 1}], "step 0: both after_fits and after_pairs: expected one"),
    ("nope", "expected"),
])  # fmt: skip
def test_bad_scripts_are_refused_naming_the_step(tmp_path: Path, steps: Any, message: str) -> None:
    (tmp_path / "s.json").write_text(json.dumps({"steps": steps} if isinstance(steps, list) else steps))
    with pytest.raises(AuthoringError, match=message):
        read_script(tmp_path / "s.json")


def test_a_step_naming_an_unknown_widget_is_an_error_naming_the_step(tmp_path: Path) -> None:
    (tmp_path / "s.json").write_text(json.dumps({"steps": [{"frames": 1}, {"click": "Nothing here"}]}))
    script = read_script(tmp_path / "s.json")
    with pytest.raises(AuthoringError, match=r"step 1 \{'click': 'Nothing here'\}: 'Nothing here'"):
        while not script.finished:
            script.events(_Target())


def test_the_documented_format_is_what_the_reader_takes(tmp_path: Path) -> None:
    """docs/workbench/README.md's table of steps: each example reads (pixels given as numbers), and
    together they show every kind of step and every option beside it."""
    page = (Path(__file__).resolve().parents[3] / "docs" / "workbench" / "README.md").read_text()
    rows = [line.split("`")[1] for line in page.splitlines() if line.startswith("| `{")]
    examples = [json.loads(row.replace("[u, v]", "[1.5, 2.5]")) for row in rows]
    script = tmp_path / "session.json"
    script.write_text(json.dumps({"steps": examples}))
    assert len(read_script(script).steps) == len(examples)
    shown: dict[str, set[str]] = {}  # each kind's options, over all its rows
    for step in examples:
        for kind in set(step) & set(STEP_OPTIONS):
            shown.setdefault(kind, set()).update(set(step) - {kind})
    assert shown == {kind: set(options) for kind, options in STEP_OPTIONS.items()}
