"""The preview's keys and the controller they drive: pure, no glfw, no GL.

    preview = PreviewController(core, stimulus_id="grasp-01", frame_count=250, mode="anaglyph")
    preview.press("space")                                    # queued: the scheduler reads it as a command
    action = preview.take()                                   # what the preview's loop port hands on
    view_changed = preview.act(action, now=clock.now(), target=scheduler.next_target())
    preview.flipped(events)                                   # after each swap: the clip loops on

A preview is a controller whose commands are keys: it drives a `presenter.core.PresenterCore` (with
the stimulus resident) through the same scheduler as the service, so it shows exactly the frame the
presenter would. Playing is a trial of the whole clip, looped (`MAX_LOOPS`); space pauses it
(`stop`, holding the frame on screen) and plays on from the held frame (a trial from it to the last
frame, after which the whole clip loops again: that first wrap holds the last frame one refresh longer,
as it would for a controller that arms the next trial on `trial.end`); the arrows step a frame while
paused (a one-frame trial from which that frame is held, so its first refresh shows the photodiode
patch white, as a trial's onset does). Which refresh shows which frame, held how long (resampled
where the stimulus rate does not divide the display's), and the photodiode patch, are all the core's.

Keys (`KEY_ACTIONS`, described by `KEY_HELP`): space play/pause, left/right arrows step one frame
back/forward (only while paused; stepping wraps around the clip), e swaps the eyes, m cycles the output
modes, f toggles fullscreen, i hides or shows the on-screen status line (and the buffer labels of
two-buffer modes; shown at start), h or ? shows the keys (until pressed again or another key is), q
or Esc quits; c, w a s d (shift: W A S D) and k select, move and keep an eye's corners
(`CORNER_ACTIONS`, which the preview carries out with `presenter.output.corner_nudge`). `status()` is what the window title and the status line say
(`presenter.output.status_line.PreviewStatus`: the missed refreshes are counted from the core's
events), `outcome(command)` what a key did, for the line printed on every key press
(`key e: swap eyes -> eyes swapped`). A key script (`parse_script`, the preview's `--script`) drives the same
keys without a keyboard, for tests and demos. The window turns its key codes into these names
(`presenter.output.glfw_windows`); the preview applies the view (mode, eyes, fullscreen) to the window.
"""

from __future__ import annotations

import collections
import itertools
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal, get_args

from presenter.core import CoreEvent, FrameMissed, FramePlan, PresenterCore, TrialEnd, TrialId, VsyncTarget
from presenter.core.schedule import MAX_LOOPS
from presenter.errors import PresenterError
from presenter.gpu.settings import OUTPUT_MODES, OutputMode
from presenter.output.status_line import PreviewStatus

__all__ = [
    "CORNER_ACTIONS",
    "KEY_ACTIONS",
    "KEY_HELP",
    "KEY_NAMES",
    "Action",
    "KeyName",
    "PreviewCommand",
    "PreviewController",
    "ScriptStep",
    "action_for_key",
    "key_help_lines",
    "parse_script",
]

KeyName = Literal[
    "space", "left", "right", "e", "m", "f", "i", "h", "?", "q", "escape", "c", "w", "a", "s", "d", "W", "A", "S", "D",
    "k",
]  # fmt: skip
KEY_NAMES: tuple[KeyName, ...] = get_args(KeyName)
Action = Literal[
    "play-pause", "step-back", "step-forward", "swap-eyes", "next-mode", "fullscreen", "status-line", "keys", "quit",
    "next-corner", "nudge-corner", "save-corners",
]  # fmt: skip
PreviewCommand = Action | Literal["start", "loop"]  # and the controller's own: start playing, loop the clip on

KEY_ACTIONS: dict[KeyName, Action] = {
    "space": "play-pause",
    "left": "step-back",
    "right": "step-forward",
    "e": "swap-eyes",
    "m": "next-mode",
    "f": "fullscreen",
    "i": "status-line",
    "h": "keys",
    "?": "keys",
    "q": "quit",
    "escape": "quit",
    "c": "next-corner",
    "w": "nudge-corner",
    "a": "nudge-corner",
    "s": "nudge-corner",
    "d": "nudge-corner",
    "W": "nudge-corner",
    "A": "nudge-corner",
    "S": "nudge-corner",
    "D": "nudge-corner",
    "k": "save-corners",
}
KEY_HELP: dict[Action, str] = {
    "play-pause": "play / pause",
    "step-back": "step a frame back (paused)",
    "step-forward": "step a frame on (paused)",
    "swap-eyes": "swap eyes",
    "next-mode": "next output mode",
    "fullscreen": "fullscreen / windowed",
    "status-line": "hide / show the status line",
    "keys": "show / hide these keys",
    "quit": "quit",
    "next-corner": "select the next eye corner to move (presenter.output.corner_nudge)",
    "nudge-corner": "move that corner 1 px up / left / down / right (with shift: 10 px)",
    "save-corners": "keep the corners moved: write them into the rig file",
}
# the geometry keys: the preview's port carries them out (presenter.output.corner_nudge)
CORNER_ACTIONS: tuple[Action, ...] = ("next-corner", "nudge-corner", "save-corners")
_VIEW: tuple[Action, ...] = ("swap-eyes", "next-mode", "fullscreen")
_KEY_LABELS: dict[str, str] = {"left": "left arrow", "right": "right arrow", "escape": "Esc"}


def key_help_lines() -> tuple[str, ...]:
    """One line per action: its keys and what it does (`h` prints and shows them)."""
    keys: dict[Action, list[str]] = {}
    for key, action in KEY_ACTIONS.items():
        keys.setdefault(action, []).append(_KEY_LABELS.get(key, key))
    return tuple(f"{' or '.join(names):<12} {KEY_HELP[action]}" for action, names in keys.items())


def action_for_key(key: str) -> Action:
    """The action of a key name; PresenterError naming the keys there are for any other."""
    if key not in KEY_ACTIONS:
        raise PresenterError(f"preview key {key!r}: expected one of {', '.join(KEY_NAMES)}")
    return KEY_ACTIONS[key]


class PreviewController:
    """The preview's controller (see the module docstring); it starts playing from frame 0.

    `mode`, `swap_eyes` and `fullscreen` are the view the window should have, `show_line` and
    `show_keys` the text over it; `paused_at` is the frame held while paused (None while playing);
    `missed_refreshes` the core's missed refreshes since start; `key` the key of the command `take`
    returned last (None for the controller's own).
    """

    def __init__(
        self,
        core: PresenterCore,
        *,
        stimulus_id: str,
        frame_count: int,
        mode: OutputMode,
        modes: tuple[OutputMode, ...] = OUTPUT_MODES,
        swap_eyes: bool = False,
    ) -> None:
        if frame_count < 1:
            raise PresenterError(f"preview frame count {frame_count}: expected >= 1")
        if not modes or mode not in modes:
            cycled = ", ".join(modes) or "(none)"
            raise PresenterError(f"preview mode {mode!r}: expected one of the modes cycled, {cycled}")
        self.core = core
        self.stimulus_id = stimulus_id
        self.frame_count = frame_count
        self.modes = modes
        self.mode = mode
        self.swap_eyes = swap_eyes
        self.fullscreen = False
        self.show_line = True
        self.show_keys = False
        self.quit = False
        self.paused_at: int | None = None
        self.missed_refreshes = 0
        self.key: str | None = None
        self._pending: collections.deque[tuple[PreviewCommand, str | None]] = collections.deque([("start", None)])
        self._trial_ids = itertools.count()
        self._trial: TrialId | None = None  # the preview's trial now (playing, or the one held)
        self._first_frame = 0  # of that trial
        self._last_plan: FramePlan | None = None

    @property
    def playing(self) -> bool:
        return self.paused_at is None

    def press(self, key: str) -> None:
        """A key was pressed: its action waits for the scheduler to read it (`take`)."""
        self._pending.append((action_for_key(key), key))

    def take(self) -> PreviewCommand | None:
        """The next command waiting (a key's action, or the controller's own), or None; `key` is its key."""
        if not self._pending:
            return None
        command, self.key = self._pending.popleft()
        return command

    def status(self) -> PreviewStatus:
        """What the window title and the status line say now."""
        plan = self._last_plan
        return PreviewStatus(
            stimulus_id=self.stimulus_id, frame=None if plan is None else plan.left_frame,
            frame_count=self.frame_count, playing=self.playing, mode=self.mode, swap_eyes=self.swap_eyes,
            missed=self.missed_refreshes,
        )  # fmt: skip

    def outcome(self, command: PreviewCommand) -> str:
        """What `command` left the preview in, after `act` (`key e: swap eyes -> eyes swapped`)."""
        if command in ("play-pause", "step-back", "step-forward"):
            if self.paused_at is None:
                return "playing" if command == "play-pause" else "playing (steps only while paused)"
            return f"paused at frame {self.paused_at}"
        outcomes: dict[PreviewCommand, str] = {
            "swap-eyes": "eyes swapped" if self.swap_eyes else "eyes as stored",
            "next-mode": f"mode {self.mode}",
            "fullscreen": "fullscreen" if self.fullscreen else "windowed",
            "status-line": "status line shown" if self.show_line else "status line hidden",
            "keys": "keys shown" if self.show_keys else "keys hidden",
            "quit": "quitting",
        }
        return outcomes.get(command, str(command))

    def act(self, command: PreviewCommand, *, now: float, target: VsyncTarget) -> bool:
        """Carry `command` out on the core (`target`: where a trial played now starts); True when
        the view changed (the window's mode, eyes or fullscreen). A key other than h hides the keys."""
        if command not in ("start", "loop"):
            self.show_keys = command == "keys" and not self.show_keys
        if command == "status-line":
            self.show_line = not self.show_line
        if command in _VIEW:
            if command == "swap-eyes":
                self.swap_eyes = not self.swap_eyes
            elif command == "next-mode":
                self.mode = self.modes[(self.modes.index(self.mode) + 1) % len(self.modes)]
            else:
                self.fullscreen = not self.fullscreen
            return True
        if command == "quit":
            self.quit = True
        elif command == "start" or (command == "loop" and self.playing):
            self._play_from(0, now=now, target=target)
        elif command == "play-pause":
            if self.paused_at is None:
                self._pause(now=now, target=target)
            else:
                self._play_from(self.paused_at, now=now, target=target)
        elif command in ("step-back", "step-forward") and self.paused_at is not None:
            step = 1 if command == "step-forward" else -1
            self._show((self.paused_at + step) % self.frame_count, now=now, target=target)
        return False

    def planned(self, plan: FramePlan) -> None:
        """The plan the scheduler made for the next vsync (what the pause holds, if it comes next)."""
        self._last_plan = plan

    def flipped(self, events: Iterable[CoreEvent]) -> None:
        """After a swap: when the trial playing the clip has completed, the clip loops on from frame 0;
        missed refreshes are counted."""
        for event in events:
            if isinstance(event, FrameMissed):
                self.missed_refreshes += event.missed_refreshes
            if isinstance(event, TrialEnd) and event.trial_id == self._trial and event.reason == "completed":
                if self.playing:
                    self._pending.append(("loop", None))

    # --- commands to the core -------------------------------------------------------------------------

    def _pause(self, *, now: float, target: VsyncTarget) -> None:
        last = self._last_plan
        self.core.stop(t_received=now, then="hold")  # the core holds the frame on screen
        if last is not None and last.left_frame is not None:
            self.paused_at = last.left_frame
        else:  # nothing was shown yet: hold the trial's first frame
            self._show(self._first_frame, now=now, target=target)

    def _show(self, frame: int, *, now: float, target: VsyncTarget) -> None:
        self._start(frame, frame, 1, now=now, target=target)
        self.paused_at = frame

    def _play_from(self, frame: int, *, now: float, target: VsyncTarget) -> None:
        # From frame 0 the trial is the clip looped; from another, the rest of the clip, then `loop`.
        self._start(frame, self.frame_count - 1, MAX_LOOPS if frame == 0 else 1, now=now, target=target)
        self.paused_at = None

    def _start(self, first: int, last: int, loops: int, *, now: float, target: VsyncTarget) -> None:
        core = self.core
        if core.state == "playing":
            core.stop(t_received=now, then="hold")
        trial_id = next(self._trial_ids)
        core.arm(self.stimulus_id, trial_id=trial_id, start_frame=first, end_frame=last, loops=loops, on_end="hold")
        core.play(trial_id, t_received=now, next_vsync=target)
        self._trial, self._first_frame = trial_id, first


@dataclass(frozen=True, slots=True, kw_only=True)
class ScriptStep:
    """One scripted refresh: keys pressed and a window resize before drawing it, and whether to keep a
    screenshot of it."""

    keys: tuple[KeyName, ...] = ()
    resize_px: tuple[int, int] | None = None
    shot: bool = False


def parse_script(text: str) -> tuple[ScriptStep, ...]:
    """Steps from comma-separated tokens: key names (pressed before the next refresh), `resize:WxH`
    (the window, before the next refresh), `tick` (draw a refresh) and `shot` (draw one and keep its
    screenshot). Keys or a resize after the last tick/shot get a refresh of their own.

        parse_script("space,shot,e,shot,right,resize:400x300,shot")   # three refreshes, three shots
    """
    steps: list[ScriptStep] = []
    keys: list[KeyName] = []
    resize: tuple[int, int] | None = None
    tokens = [token.strip() for token in text.split(",") if token.strip()]
    for token in tokens:
        if token in ("tick", "shot"):
            steps.append(ScriptStep(keys=tuple(keys), resize_px=resize, shot=token == "shot"))
            keys, resize = [], None
        elif token.startswith("resize:"):
            resize = _size(token)
        elif token in KEY_NAMES:
            keys.append(token)
        else:
            raise PresenterError(
                f"preview script token {token!r}: expected a key ({', '.join(KEY_NAMES)}), tick, shot or resize:WxH"
            )
    if keys or resize is not None:
        steps.append(ScriptStep(keys=tuple(keys), resize_px=resize))
    if not steps:
        raise PresenterError(f"preview script {text!r}: expected at least one token")
    return tuple(steps)


def _size(token: str) -> tuple[int, int]:
    width, sep, height = token.removeprefix("resize:").lower().partition("x")
    if not (sep and width.isdigit() and height.isdigit() and int(width) >= 2 and int(height) >= 2):
        raise PresenterError(f"preview script token {token!r}: expected resize:WIDTHxHEIGHT, at least 2x2 pixels")
    return int(width), int(height)
