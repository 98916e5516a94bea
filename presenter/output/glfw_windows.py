"""glfw, thinly: the library session, glfw errors as OutputError, windows with GL 3.3 core contexts,
a moderngl context per window, the raw GL calls moderngl lacks, and the keys the preview knows (key
codes, and `?` by the character typed).

    glfw_session.acquire()                               # OutputError naming DISPLAY without X
    window = create_window(WindowRequest(title="mirrorstim", size_px=(1280, 720)))
    ctx = window_context(window)                          # moderngl, for this window's context
    image = RawGL.current().read_back((1280, 720))        # the back buffer, row 0 at the top
    glfw_session.terminate()                              # or leave it to the end of the process

Every window gets its own moderngl context through `moderngl.init_context` with glfw's loader:
`moderngl.create_context()` detects only the first one. A further window is created
with `share=` the first, so textures drawn in the first context can be shown in it. glfw must be
called from one thread (the GL thread), which should be the process' main thread.

The glfw Python wrapper reports errors through a callback; the session installs one that logs them
and keeps the last few, which the OutputError messages here quote.
"""

from __future__ import annotations

import atexit
import ctypes
import logging
import os
from collections import deque
from dataclasses import dataclass
from typing import Any

import glfw
import moderngl
import numpy as np

from presenter.errors import OutputError
from presenter.output.keyboard import KeyName

__all__ = [
    "GL_BACK",
    "GL_BACK_LEFT",
    "GL_BACK_RIGHT",
    "GL_COLOR_ATTACHMENT0",
    "GlfwLoader",
    "RawGL",
    "WindowRequest",
    "create_window",
    "glfw_session",
    "char_name",
    "glfw_text",
    "key_name",
    "window_context",
]

log = logging.getLogger(__name__)

GL_BACK = 0x0405
GL_BACK_LEFT = 0x0402
GL_BACK_RIGHT = 0x0403
_GL_READ_FRAMEBUFFER = 0x8CA8
_GL_DRAW_FRAMEBUFFER = 0x8CA9
_GL_COLOR_BUFFER_BIT = 0x4000
_GL_NEAREST = 0x2600
GL_COLOR_ATTACHMENT0 = 0x8CE0
_GL_PACK_ALIGNMENT = 0x0D05
_GL_RGB = 0x1907
_GL_UNSIGNED_BYTE = 0x1401

STEREO_HINT = (
    "use [output] mode = 'dual-projector' (two projectors), or quad_buffer = 'emulated' to draw the two "
    "buffers into two framebuffers"
)


def glfw_text(value: str | bytes | None) -> str:
    """A string glfw returns (bytes from the C library, str in the type stubs) as str."""
    if value is None:
        return ""
    return value if isinstance(value, str) else value.decode("utf-8", "replace")


class _GlfwSession:
    """glfw.init() once per process (terminated at exit); collects glfw's error messages.

    glfw stays initialised after the last window closes: re-initialising reconnects to the X server,
    and an Xvfb left without clients resets itself and refuses connections meanwhile.
    """

    def __init__(self) -> None:
        self._ready = False
        self.errors: deque[str] = deque(maxlen=8)

    def _on_error(self, code: int, description: str | bytes) -> None:
        message = glfw_text(description)
        log.debug("glfw error %#x: %s", code, message)
        self.errors.append(message)

    def acquire(self) -> None:
        """Initialise glfw if it is not yet; OutputError naming DISPLAY where there is no display."""
        if self._ready:
            return
        self.errors.clear()
        glfw.set_error_callback(self._on_error)
        if not glfw.init():
            raise _no_display(self.take_errors())
        self._ready = True
        atexit.register(self.terminate)
        log.debug("glfw %s", glfw_text(glfw.get_version_string()))

    def terminate(self) -> None:
        """glfw.terminate(): closes any window left; the next `acquire` initialises again."""
        if self._ready:
            self._ready = False
            glfw.terminate()

    def take_errors(self) -> str:
        """The glfw messages since the last call, joined ('' when none), and forget them."""
        text = "; ".join(self.errors)
        self.errors.clear()
        return text


glfw_session = _GlfwSession()


def _no_display(glfw_message: str) -> OutputError:
    display = os.environ.get("DISPLAY")
    if not display:
        return OutputError(
            "no X display to open windows or list monitors on: the DISPLAY environment variable is not set; "
            "run in a desktop session, or under Xvfb with `xvfb-run -a presenter ...` "
            f"(glfw: {glfw_message or 'init failed'})"
        )
    return OutputError(
        f"no X display to open windows or list monitors on: DISPLAY={display!r} cannot be opened "
        f"(glfw: {glfw_message or 'init failed'})"
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class WindowRequest:
    """One window to create. `monitor` (a glfw monitor handle) makes it fullscreen on that monitor at
    `size_px` and `refresh_hz` (None: the monitor's current rate); otherwise it is windowed at
    `position_px` (None: where the window system puts it)."""

    title: str
    size_px: tuple[int, int]
    position_px: tuple[int, int] | None = None
    monitor: Any = None
    refresh_hz: int | None = None
    stereo: bool = False
    resizable: bool = True
    decorated: bool = True
    visible: bool = True


def _hints(request: WindowRequest) -> None:
    glfw.default_window_hints()
    glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
    glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
    glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
    glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
    glfw.window_hint(glfw.DOUBLEBUFFER, True)
    glfw.window_hint(glfw.STEREO, request.stereo)
    glfw.window_hint(glfw.RESIZABLE, request.resizable)
    glfw.window_hint(glfw.DECORATED, request.decorated)
    glfw.window_hint(glfw.VISIBLE, request.visible)
    glfw.window_hint(glfw.SCALE_FRAMEBUFFER, False)  # one framebuffer pixel per screen coordinate
    # A fullscreen window must not minimise when the other projector's window takes the focus.
    glfw.window_hint(glfw.AUTO_ICONIFY, False)
    if request.monitor is not None:
        glfw.window_hint(glfw.REFRESH_RATE, request.refresh_hz or glfw.DONT_CARE)


def create_window(request: WindowRequest, *, share: Any = None) -> Any:
    """A glfw window with a GL 3.3 core context (sharing objects with `share`); OutputError on failure.

    A stereo request where the driver has no stereo visual (Xvfb, llvmpipe, most consumer drivers)
    fails with a message naming the missing visual and what to use instead.
    """
    _hints(request)
    width, height = request.size_px
    glfw_session.take_errors()
    window = glfw.create_window(width, height, request.title, request.monitor, share)
    if not window:
        reason = glfw_session.take_errors() or "glfw gave no reason"
        if request.stereo:
            raise OutputError(
                f"quad-buffer stereo window {width}x{height}: the display driver has no stereo visual "
                f"(no OpenGL framebuffer config with left and right back buffers; glfw: {reason}); {STEREO_HINT}"
            )
        where = "fullscreen" if request.monitor is not None else "windowed"
        raise OutputError(f"opening a {width}x{height} {where} window with an OpenGL 3.3 core context failed: {reason}")
    if request.monitor is None and request.position_px is not None:
        glfw.set_window_pos(window, *request.position_px)
    return window


class GlfwLoader:
    """moderngl's loader protocol for a glfw window's context (`moderngl.init_context(loader=...)`)."""

    def __init__(self, window: Any) -> None:
        self.window = window

    def load_opengl_function(self, name: str) -> int:
        return _address(glfw.get_proc_address(name))

    def __enter__(self) -> None:
        glfw.make_context_current(self.window)

    def __exit__(self, *exc_info: object) -> None:
        return None

    def release(self) -> None:
        return None  # the context belongs to the window: glfw.destroy_window frees it


def _address(pointer: Any) -> int:
    if pointer is None or isinstance(pointer, int):
        return int(pointer or 0)
    return int(ctypes.cast(pointer, ctypes.c_void_p).value or 0)


def window_context(window: Any) -> moderngl.Context:
    """A moderngl context for `window`'s GL context (made current)."""
    glfw.make_context_current(window)
    moderngl.init_context(loader=GlfwLoader(window))
    ctx = moderngl.get_context()
    if ctx.version_code < 330:
        raise OutputError(f"the window's OpenGL context is version {ctx.version_code}: expected 3.3 or later")
    return ctx


class RawGL:
    """GL calls moderngl does not offer, for the current context: flush, back-buffer readback, and
    blits from a window's back buffer (or any framebuffer) into a framebuffer."""

    def __init__(self) -> None:
        self._flush = self._function("glFlush", ctypes.CFUNCTYPE(None))
        self._read_buffer = self._function("glReadBuffer", ctypes.CFUNCTYPE(None, ctypes.c_uint))
        self._bind = self._function("glBindFramebuffer", ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint))
        self._store = self._function("glPixelStorei", ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int))
        self._read = self._function(
            "glReadPixels",
            ctypes.CFUNCTYPE(
                None, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_uint, ctypes.c_uint,
                ctypes.c_void_p,
            ),
        )  # fmt: skip
        self._blit = self._function(
            "glBlitFramebuffer", ctypes.CFUNCTYPE(None, *([ctypes.c_int] * 8), ctypes.c_uint, ctypes.c_uint)
        )

    @classmethod
    def current(cls) -> RawGL:
        return cls()

    @staticmethod
    def _function(name: str, prototype: Any) -> Any:
        address = _address(glfw.get_proc_address(name))
        if not address:
            raise OutputError(f"the window's GL context has no {name}")
        return prototype(address)

    def flush(self) -> None:
        """glFlush: makes this context's drawing visible to the contexts it shares objects with."""
        self._flush()

    def read_back(self, size_px: tuple[int, int], *, buffer: int = GL_BACK, restore_glo: int = 0) -> np.ndarray:
        """The current window's back buffer `buffer` as an (H, W, 3) uint8 array, row 0 at the top;
        the read framebuffer binding `restore_glo` (moderngl's) is restored after."""
        width, height = size_px
        image = np.empty((height, width, 3), dtype=np.uint8)
        self._bind(_GL_READ_FRAMEBUFFER, 0)
        self._read_buffer(buffer)
        self._store(_GL_PACK_ALIGNMENT, 1)
        self._read(0, 0, width, height, _GL_RGB, _GL_UNSIGNED_BYTE, image.ctypes.data)
        self._store(_GL_PACK_ALIGNMENT, 4)
        self._bind(_GL_READ_FRAMEBUFFER, restore_glo)
        return image[::-1].copy()

    def blit(
        self,
        source: tuple[int, int],
        source_box: tuple[int, int, int, int],
        target_glo: int,
        target_box: tuple[int, int, int, int],
        *,
        restore_glo: int = 0,
    ) -> None:
        """Copy the colour of `source` = (framebuffer, read buffer: GL_BACK, GL_BACK_LEFT, GL_BACK_RIGHT for
        a window's, 0, GL_COLOR_ATTACHMENT0 for a framebuffer object) in `source_box` to `target_box` of
        framebuffer `target_glo`, scaled with the nearest texel (boxes are GL's x0, y0, x1, y1 from the
        bottom-left; the scissor test must be off); the framebuffer `restore_glo` is bound after."""
        glo, buffer = source
        self._bind(_GL_READ_FRAMEBUFFER, glo)
        self._read_buffer(buffer)
        self._bind(_GL_DRAW_FRAMEBUFFER, target_glo)
        self._blit(*source_box, *target_box, _GL_COLOR_BUFFER_BIT, _GL_NEAREST)
        self._bind(_GL_READ_FRAMEBUFFER, restore_glo)
        self._bind(_GL_DRAW_FRAMEBUFFER, restore_glo)


_KEY_CODES: dict[int, KeyName] = {
    glfw.KEY_SPACE: "space",
    glfw.KEY_LEFT: "left",
    glfw.KEY_RIGHT: "right",
    glfw.KEY_E: "e",
    glfw.KEY_M: "m",
    glfw.KEY_F: "f",
    glfw.KEY_I: "i",
    glfw.KEY_H: "h",
    glfw.KEY_Q: "q",
    glfw.KEY_ESCAPE: "escape",
}


def key_name(key: int, action: int) -> KeyName | None:
    """The preview's name for a glfw key event: presses, and auto-repeats of the arrows (a held arrow
    steps on); None for any other."""
    name = _KEY_CODES.get(key)
    if action == glfw.PRESS or (action == glfw.REPEAT and name in ("left", "right")):
        return name
    return None


# keys known by the character they type: layout-dependent keys, and the corner keys, whose case (shift) counts
_CHARACTERS: dict[str, KeyName] = {
    "?": "?", "c": "c", "k": "k", "w": "w", "a": "a", "s": "s", "d": "d", "W": "W", "A": "A", "S": "S", "D": "D",
}  # fmt: skip


def char_name(codepoint: int) -> KeyName | None:
    """The preview's name for a typed character (glfw's char callback): `?` (shift and a layout's own
    key, so not a key code) and the corner keys (c, k, w a s d, W A S D: shift counts, and a held key
    repeats); None for any other."""
    return _CHARACTERS.get(chr(codepoint)) if 0 <= codepoint <= 0x10FFFF else None
