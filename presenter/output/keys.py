"""The preview window's keys and playback state: a pure state machine, no glfw, no GL.

    state = PreviewState.start(frame_count=250, frames_per_vsync=25 / 60, mode="anaglyph")
    state = state.on_key("space", vsync=target.vsync)     # pause at the frame shown on that vsync
    frame = state.frame_at(target.vsync)                    # the stimulus frame to draw there

Keys (`KEY_ACTIONS`): space play/pause, left/right arrows step one frame back/forward (only while
paused; stepping wraps around the loop), e swaps the eyes, m cycles the output modes, f toggles
fullscreen, q or Esc quits. A key script (`parse_script`, the preview's `--script`) drives the same
keys without a keyboard, for tests and demos. The window turns its key codes into these names
(`presenter.output.glfw_windows`); the preview loop compares the state before and after a key to
apply what changed (mode, eyes, fullscreen, quit).

While playing, the stimulus loops: the frame on vsync v is the anchor frame plus
`floor((v - anchor_vsync) * frames_per_vsync)`, modulo the frame count, so playback follows the
display's vsyncs (a missed refresh skips ahead rather than slowing the movie down).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal, get_args

from presenter.errors import PresenterError
from presenter.gpu.settings import OUTPUT_MODES, OutputMode

__all__ = [
    "KEY_ACTIONS",
    "KEY_NAMES",
    "Action",
    "KeyName",
    "PreviewState",
    "ScriptStep",
    "action_for_key",
    "parse_script",
]

KeyName = Literal["space", "left", "right", "e", "m", "f", "q", "escape"]
KEY_NAMES: tuple[KeyName, ...] = get_args(KeyName)
Action = Literal["play-pause", "step-back", "step-forward", "swap-eyes", "next-mode", "fullscreen", "quit"]

KEY_ACTIONS: dict[KeyName, Action] = {
    "space": "play-pause",
    "left": "step-back",
    "right": "step-forward",
    "e": "swap-eyes",
    "m": "next-mode",
    "f": "fullscreen",
    "q": "quit",
    "escape": "quit",
}

_EPSILON = 1e-9  # keeps floor() of an exact ratio (e.g. 5 * 12/60) from rounding down a frame


def action_for_key(key: str) -> Action:
    """The action of a key name; PresenterError naming the keys there are for any other."""
    if key not in KEY_ACTIONS:
        raise PresenterError(f"preview key {key!r}: expected one of {', '.join(KEY_NAMES)}")
    return KEY_ACTIONS[key]


@dataclass(frozen=True, slots=True, kw_only=True)
class PreviewState:
    """Where playback is and what the preview shows; every change makes a new state.

    `frames_per_vsync` is the stimulus rate over the display's refresh rate (25 fps at 60 Hz: 25/60).
    `anchor_frame` is the frame shown on `anchor_vsync` (playing) or the frame held (paused).
    """

    frame_count: int
    frames_per_vsync: float
    modes: tuple[OutputMode, ...] = OUTPUT_MODES
    mode: OutputMode = "mono-left"
    swap_eyes: bool = False
    fullscreen: bool = False
    playing: bool = True
    anchor_frame: int = 0
    anchor_vsync: int = 0
    quit: bool = False

    def __post_init__(self) -> None:
        if self.frame_count < 1:
            raise PresenterError(f"preview frame count {self.frame_count}: expected >= 1")
        if not (math.isfinite(self.frames_per_vsync) and self.frames_per_vsync > 0):
            raise PresenterError(f"preview frames per vsync {self.frames_per_vsync!r}: expected a number > 0")
        if not self.modes or self.mode not in self.modes:
            raise PresenterError(
                f"preview mode {self.mode!r}: expected one of the modes cycled, {', '.join(self.modes) or '(none)'}"
            )
        if not 0 <= self.anchor_frame < self.frame_count:
            raise PresenterError(f"preview frame {self.anchor_frame}: expected 0..{self.frame_count - 1}")

    @classmethod
    def start(
        cls,
        *,
        frame_count: int,
        frames_per_vsync: float,
        mode: OutputMode,
        swap_eyes: bool = False,
        vsync: int = 0,
        modes: tuple[OutputMode, ...] = OUTPUT_MODES,
    ) -> PreviewState:
        """Playing from frame 0 on `vsync`, in `mode` (one of `modes`, the cycle of the m key)."""
        return cls(
            frame_count=frame_count, frames_per_vsync=frames_per_vsync, modes=modes, mode=mode,
            swap_eyes=swap_eyes, anchor_vsync=vsync,
        )  # fmt: skip

    def frame_at(self, vsync: int) -> int:
        """The stimulus frame shown on `vsync` (vsyncs before the anchor show the anchor frame)."""
        if not self.playing:
            return self.anchor_frame
        elapsed = max(0, vsync - self.anchor_vsync)
        return (self.anchor_frame + math.floor(elapsed * self.frames_per_vsync + _EPSILON)) % self.frame_count

    def on_key(self, key: str, *, vsync: int) -> PreviewState:
        """The state after `key` is pressed before drawing `vsync`."""
        return self.apply(action_for_key(key), vsync=vsync)

    def apply(self, action: Action, *, vsync: int) -> PreviewState:
        """The state after `action`, taken before drawing `vsync`."""
        replace = dataclasses.replace
        if action == "play-pause":
            if self.playing:
                return replace(self, playing=False, anchor_frame=self.frame_at(vsync), anchor_vsync=vsync)
            return replace(self, playing=True, anchor_vsync=vsync)
        if action in ("step-back", "step-forward"):
            if self.playing:
                return self
            step = 1 if action == "step-forward" else -1
            return replace(self, anchor_frame=(self.anchor_frame + step) % self.frame_count)
        if action == "swap-eyes":
            return replace(self, swap_eyes=not self.swap_eyes)
        if action == "next-mode":
            index = self.modes.index(self.mode)
            return replace(self, mode=self.modes[(index + 1) % len(self.modes)])
        if action == "fullscreen":
            return replace(self, fullscreen=not self.fullscreen)
        if action == "quit":
            return replace(self, quit=True)
        raise PresenterError(f"preview action {action!r}: expected one of {', '.join(get_args(Action))}")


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
