"""What the window output's windows were told between two polls: the keys typed, and a resize.

    events = WindowEvents()
    events.attach(handle)              # glfw key, char and framebuffer-size callbacks on a window
    glfw.poll_events()                 # the callbacks run here
    keys = events.take_keys()          # the key names (`presenter.output.keyboard`) since the last take
    if events.take_resized(): ...      # a window's framebuffer changed size

Key names come from `presenter.output.glfw_windows.key_name` / `char_name`: presses, and the arrows'
auto-repeats; keys it has no name for are dropped.
"""

from __future__ import annotations

from typing import Any

import glfw

from presenter.output.glfw_windows import char_name, key_name

__all__ = ["WindowEvents"]


class WindowEvents:
    """The key names and the resize seen by the callbacks of every window attached to it."""

    def __init__(self) -> None:
        self._keys: list[str] = []
        self._resized = False

    def attach(self, handle: Any) -> None:
        """Listen to the keys, characters and framebuffer size of glfw window `handle`."""
        glfw.set_key_callback(handle, self._on_key)
        glfw.set_char_callback(handle, self._on_char)
        glfw.set_framebuffer_size_callback(handle, self._on_resize)

    def take_keys(self) -> list[str]:
        """The key names typed since the last take (or discard), oldest first."""
        keys, self._keys = self._keys, []
        return keys

    def discard_keys(self) -> None:
        """Forget the keys typed so far (events polled for another reason than reading keys)."""
        self._keys.clear()

    def take_resized(self) -> bool:
        """Whether a window changed size since the last take."""
        resized, self._resized = self._resized, False
        return resized

    def _on_key(self, window: Any, key: int, scancode: int, action: int, mods: int) -> None:
        name = key_name(key, action)
        if name is not None:
            self._keys.append(name)

    def _on_char(self, window: Any, codepoint: int) -> None:
        name = char_name(codepoint)
        if name is not None:
            self._keys.append(name)

    def _on_resize(self, window: Any, width: int, height: int) -> None:
        self._resized = True
