"""The event-injection hook: a scripted session of input events, for tests and demonstrations.

`authoring workbench PROJECT --script SESSION.json` reads ``{"steps": [...]}`` and injects each step
as the window's own input events (`authoring.workbench.gui.events`) over the next frames; the GUI
cannot tell them from a person's. A step starts only once the workbench is idle (the frame shown is
decoded, no render is running), so a session gives the same result on a fast or a loaded machine.
Positions are resolved when a step starts, from what the GUI drew in the frame before:

    {"click_image": {"eye": "left", "uv": [u, v]}, "button": 0}   a click at an image pixel
    {"drag_image": {"eye": "left", "from": [u, v], "to": [u, v]}, "button": 0, "keys": ["left_shift"]}
    {"scroll_image": {"eye": "left", "uv": [u, v]}, "dy": 1}      the wheel over an image pixel
    {"scroll_curve": {"at": [frame, value]}, "dy": 1, "keys": ["left_ctrl"]}  the wheel over a point of the curve view
    {"drag_curve": {"from": [frame, value], "to": [frame, value]}, "keys": ["left_shift"]}
                                                                   a drag in the curve view between two points of
                                                                   its axes, values in the unit it shows (deg, mm)
                                                                   ("from" may name a widget: "curve out 4")
    {"click": "Calibrate left", "keys": ["left_shift"]}           a click on the widget of this label
    {"click": "Stop fit", "after_fits": 1}                         a click while a fit runs, once it has fitted
                                                                   that many frames (held there until the click)
    {"click": "Stop render", "after_pairs": 2}                     a click while a render runs, once it has drawn
                                                                   that many pairs (held there until the click)
    {"drag": "r_index_flexion1", "to_fraction": 0.75}              drag a slider's grab along it (or, with
                                                                   "from_fraction", across any widget; "keys" held)
    {"key": "right_arrow", "keys": ["left_ctrl"]}                  a key (with modifiers held)
    {"text": "index_tip"}                                          typed text (into the focused field)
    {"screenshot": "calibration.png"}                              the window as drawn, into --screenshot-dir
                                                                   (and calibration.layout.json: panels, widgets, labels)
    {"frames": 3}                                                  let frames pass
    {"close": true}                                                the window's close button ("after_fits",
                                                                   "after_pairs" as for a click)
"""

from __future__ import annotations

import json
import os
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from authoring.errors import AuthoringError
from authoring.workbench.gui.events import KEYS, Char, CloseRequest, Event, Key, MouseButton, MouseMove, Scroll

__all__ = ["STEP_OPTIONS", "Script", "ScriptTarget", "read_script"]

STEP_OPTIONS: dict[str, set[str]] = {  # each kind of step and the options beside it (docs/workbench/README.md)
    "click_image": {"button", "keys"}, "drag_image": {"button", "keys"}, "scroll_image": {"dy"}, "click": {"keys", "after_fits", "after_pairs"},
    "drag_curve": {"button", "keys"}, "scroll_curve": {"dy", "keys"},
    "drag": {"to_fraction", "from_fraction", "keys"}, "key": {"keys"}, "text": set(), "screenshot": set(), "frames": set(),
    "close": {"after_fits", "after_pairs"},
}  # fmt: skip
DRAG_STEPS = 4
HOLDS = {
    "after_fits": "frames fitted",
    "after_pairs": "pairs drawn",
}  # a step's hold of the job running: what it counts


class ScriptTarget(Protocol):
    """What a script needs from the GUI: where things were drawn, whether it is idle, screenshots."""

    def image_to_window(self, eye: str, uv: tuple[float, float]) -> tuple[float, float]: ...

    def item_rect(self, label: str) -> tuple[float, float, float, float]: ...

    def curve_to_window(self, frame: float, value: float) -> tuple[float, float]: ...

    def idle(self, fits_done: int | None = None) -> bool:
        """Whether a step may start; `fits_done`: also while a fit runs that has fitted that many frames."""
        ...

    def screenshot(self, name: str) -> None: ...


@dataclass(slots=True)
class Script:
    """Steps still to run, and the events of the step running (one list per frame)."""

    steps: deque[dict[str, Any]]
    source: str = "script"
    pending: deque[list[Event]] = field(default_factory=deque)
    done: int = 0
    current: dict[str, Any] | None = None  # the step whose events are pending

    def job_hold(self) -> int | None:
        """The frames a running fit may fit (the pairs a render may draw) before it waits: the step
        running or next acts on it after that many (`after_fits`, `after_pairs`); None: it runs on."""
        step = self.current if self.pending else (self.steps[0] if self.steps else None)
        holds = [int(step[key]) for key in HOLDS if key in step] if step is not None else []
        return holds[0] if holds else None

    @property
    def finished(self) -> bool:
        return not self.steps and not self.pending

    def events(self, target: ScriptTarget) -> list[Event]:
        """This frame's injected events (none while the GUI is busy or the script is finished)."""
        if not self.pending:
            if not self.steps or not target.idle(self.job_hold()):
                return []
            self.current = self.steps.popleft()
            self.pending.extend(self._expand(self.current, target))
            self.done += 1
        return self.pending.popleft() if self.pending else []

    def _where(self) -> str:
        return f"{self.source} step {self.done}"

    def _expand(self, step: dict[str, Any], target: ScriptTarget) -> list[list[Event]]:
        try:
            return self._frames(step, target)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise AuthoringError(f"{self._where()} {step!r}: {exc}") from exc

    def _frames(self, step: dict[str, Any], target: ScriptTarget) -> list[list[Event]]:
        held: list[Event] = [Key(name=k, down=True) for k in step.get("keys", [])]
        released: list[Event] = [Key(name=k, down=False) for k in step.get("keys", [])]
        button = int(step.get("button", 0))
        if "click_image" in step or "click" in step:
            if "click" in step:
                x, y = _centre(target, step["click"])
            else:
                x, y = target.image_to_window(step["click_image"]["eye"], tuple(step["click_image"]["uv"]))
            return [[*held, MouseMove(x=x, y=y)], [MouseButton(button=button, down=True)],
                    [MouseButton(button=button, down=False)], released]  # fmt: skip
        if "drag_image" in step or "drag" in step or "drag_curve" in step:
            if "drag_curve" in step:
                d = step["drag_curve"]
                start = np.array(_centre(target, d["from"]) if isinstance(d["from"], str) else
                                 target.curve_to_window(float(d["from"][0]), float(d["from"][1])))  # fmt: skip
                end = np.array(target.curve_to_window(float(d["to"][0]), float(d["to"][1])))
            elif "drag" in step:
                x0, y0, x1, y1 = target.item_rect(step["drag"])
                at = step.get("from_fraction")  # default: by the left end (ImGui moves a slider's grab there)
                start = np.array([x0 + 2.0 if at is None else x0 + float(at) * (x1 - x0), (y0 + y1) / 2])
                end = np.array([x0 + float(step["to_fraction"]) * (x1 - x0), (y0 + y1) / 2])
            else:
                d = step["drag_image"]
                start = np.array(target.image_to_window(d["eye"], tuple(d["from"])))
                end = np.array(target.image_to_window(d["eye"], tuple(d["to"])))
            path = [start + (end - start) * k / DRAG_STEPS for k in range(1, DRAG_STEPS + 1)]
            moves: list[list[Event]] = [[MouseMove(x=float(p[0]), y=float(p[1]))] for p in path]
            return [[*held, MouseMove(x=float(start[0]), y=float(start[1]))], [MouseButton(button=button, down=True)],
                    *moves,
                    [MouseButton(button=button, down=False)], released]  # fmt: skip
        if "scroll_image" in step or "scroll_curve" in step:
            if "scroll_curve" in step:
                x, y = target.curve_to_window(*(float(v) for v in step["scroll_curve"]["at"]))
            else:
                x, y = target.image_to_window(step["scroll_image"]["eye"], tuple(step["scroll_image"]["uv"]))
            # ImGui's input queue takes a move, a wheel and a key change in separate frames: the keys
            # stay down for a frame after the wheel, so that ImGui sees them with it
            wheel = Scroll(dx=0.0, dy=float(step.get("dy", 1.0)))
            return [[*held, MouseMove(x=x, y=y)], [], [wheel], [], released]
        if "key" in step:
            return [held, [Key(name=step["key"], down=True)], [Key(name=step["key"], down=False)], released]
        if "text" in step:
            return [[Char(text=str(step["text"]))], []]
        if "screenshot" in step:
            target.screenshot(str(step["screenshot"]))
            return [[]]
        if "frames" in step:
            return [[] for _ in range(max(1, int(step["frames"])))]
        return [[CloseRequest()]]


def _centre(target: ScriptTarget, label: str) -> tuple[float, float]:
    x0, y0, x1, y1 = target.item_rect(label)
    return (x0 + x1) / 2, (y0 + y1) / 2


def _check(step: Any, index: int, where: str) -> dict[str, Any]:
    here = f"{where} step {index}"
    if not isinstance(step, dict):
        raise AuthoringError(f'{here}: expected an object such as {{"click": "Calibrate left"}}, got {step!r}')
    kinds = [k for k in step if k in STEP_OPTIONS]
    if len(kinds) != 1:
        raise AuthoringError(f"{here}: expected exactly one of {', '.join(STEP_OPTIONS)}, got {sorted(step)}")
    unknown = sorted(set(step) - {kinds[0]} - STEP_OPTIONS[kinds[0]])
    if unknown:
        allowed = ", ".join(sorted(STEP_OPTIONS[kinds[0]])) or "nothing"
        raise AuthoringError(f"{here}: unknown key {unknown[0]!r} for a {kinds[0]} step (allowed beside it: {allowed})")
    if len(holds := [key for key in HOLDS if key in step]) > 1:
        raise AuthoringError(f"{here}: both {' and '.join(holds)}: expected one of them")
    for key, counted in HOLDS.items():
        after = step.get(key, 0)
        if not isinstance(after, int) or isinstance(after, bool) or after < 0:
            raise AuthoringError(f"{here}: {key} = {after!r}: expected a number of {counted} >= 0")
    for name in [*step.get("keys", []), *([step["key"]] if "key" in step else [])]:
        if name not in KEYS:
            raise AuthoringError(f"{here}: key {name!r}: expected a key name such as left_arrow, z, f1, left_ctrl")
    return step


def read_script(path: str | os.PathLike[str]) -> Script:
    """A `Script` from SESSION.json; AuthoringError naming the file, the step and the key."""
    where = f"script {str(path)!r}"
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
    except OSError as exc:
        raise AuthoringError(f"{where}: cannot be read ({exc.strerror or exc})") from exc
    except json.JSONDecodeError as exc:
        raise AuthoringError(f"{where}: not valid JSON ({exc.msg} at line {exc.lineno})") from exc
    if not isinstance(data, dict) or set(data) != {"steps"} or not isinstance(data["steps"], list):
        raise AuthoringError(f'{where}: expected {{"steps": [...]}}')
    steps = [_check(step, i, where) for i, step in enumerate(data["steps"])]
    return Script(steps=deque(steps), source=where)
