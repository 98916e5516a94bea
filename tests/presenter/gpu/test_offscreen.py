"""The offscreen output: buffers per mode, readback orientation, and the clear message without GL."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from presenter.errors import OutputError
from presenter.gpu.settings import CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource
from presenter.output.offscreen import OffscreenOutput, _gl_flush


@pytest.mark.gl
def test_buffers_follow_the_mode_and_read_top_row_first(gl_ctx: object) -> None:
    frame = np.zeros((1, 40, 40, 3), np.uint8)
    frame[0, :20] = (255, 0, 0)  # top half red
    settings = CompositorSettings(mode="quad-buffer", size_px=(40, 40), texture_filter="nearest")
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        assert output.surface_names == ("left", "right")
        output.preload(ArraySource.from_rgb(frame, frame.copy(), stimulus_id="half"))
        output.render(StereoPlan.of("half", 0))
        left = output.read("left")
        assert left.shape == (40, 40, 3) and left.dtype == np.uint8
        assert np.all(left[:20] == (255, 0, 0)) and np.all(left[20:] == 0)
        output.settings = CompositorSettings(mode="mono-right", size_px=(40, 40), right=EyeTransform(mirror_v=True))
        assert output.surface_names == ("screen",)
        output.render(StereoPlan.of("half", 0))
        screen = output.read("screen")
        assert np.all(screen[20:] == (255, 0, 0)) and np.all(screen[:20] == 0)
        with pytest.raises(OutputError, match="offscreen buffer 'left': this mode has screen"):
            output.read("left")


@pytest.mark.parametrize(
    ("variable", "value", "meaning"),
    [
        ("GLCONTEXT_LINUX_LIBEGL", "/nonexistent/libEGL.so.1", "the EGL library is not installed"),
        ("GLCONTEXT_LINUX_LIBGL", "/nonexistent/libGL.so.1", "the GL libraries are not installed"),
        ("LIBGL_DRIVERS_PATH", "/nonexistent", "EGL found no Mesa driver (eglInitialize failed)"),
    ],
)
def test_missing_gl_is_one_clear_message_with_the_apt_command(variable: str, value: str, meaning: str) -> None:
    # in a child process: this one must not create a second standalone context
    code = (
        "from presenter.output.offscreen import create_offscreen_context\n"
        "from presenter.errors import OutputError\n"
        "try:\n    create_offscreen_context()\nexcept OutputError as exc:\n    print(exc)\n"
    )
    env = {**os.environ, variable: value, "EGL_LOG_LEVEL": "fatal"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert meaning in done.stdout
    assert "apt-get install -y --no-install-recommends libegl1 libgl1 libgl1-mesa-dri" in done.stdout


def test_an_egl_library_that_cannot_be_loaded_for_glflush_is_one_clear_message(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GLCONTEXT_LINUX_LIBEGL", "/nonexistent/libEGL.so.1")
    _gl_flush.cache_clear()
    try:
        with pytest.raises(OutputError) as refused:
            _gl_flush()
    finally:
        _gl_flush.cache_clear()  # the next output looks up the real one
    message = str(refused.value)
    assert "cannot load the EGL library '/nonexistent/libEGL.so.1' for glFlush" in message
    assert "apt-get install -y --no-install-recommends libegl1 libgl1 libgl1-mesa-dri" in message
