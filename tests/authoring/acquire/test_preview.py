"""The recording preview window under Xvfb (run by the test command): it shows the pair side by side
and reports the window closed. Runs in a child process so that its GLX window never meets the test
session's EGL context in one thread."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.facilities import NO_DISPLAY, skip_or_fail

pytestmark = pytest.mark.window

CHILD = """
import json, glfw, numpy as np
from authoring.acquire.preview import PreviewWindow
window = PreviewWindow("test", (64, 32))
left = np.zeros((32, 64, 3), np.uint8); left[..., 0] = 255
right = np.zeros((32, 64, 3), np.uint8); right[..., 2] = 255
shown = window.show(left, right)
pixels = np.frombuffer(window._ctx.screen.read(components=3), np.uint8).reshape(32, 128, 3)
glfw.set_window_should_close(window._window, True)
closed = not window.show(left, right)
window.close()
print(json.dumps({"shown": shown, "closed": closed, "left": pixels[16, 10].tolist(), "right": pixels[16, 100].tolist()}))
"""


def test_the_preview_shows_both_eyes_and_reports_its_window_closed() -> None:
    if not os.environ.get("DISPLAY"):
        skip_or_fail(NO_DISPLAY)
    done = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    facts = json.loads(done.stdout.strip().splitlines()[-1])
    assert facts["shown"] is True and facts["closed"] is True
    assert facts["left"] == [255, 0, 0] and facts["right"] == [0, 0, 255]
