"""Real quad-buffer stereo: GL_BACK_LEFT / GL_BACK_RIGHT of a stereo window's default framebuffer.

moderngl has no call for choosing the default framebuffer's draw buffer, so this module calls
glDrawBuffer (and glGetBooleanv to ask for GL_STEREO) through ctypes, with the function addresses a
window backend provides (`glfw.get_proc_address`; for an EGL context, eglGetProcAddress).

    surfaces = quad_buffer_surfaces(ctx, glfw.get_proc_address)    # OutputError without a stereo visual
    compositor.render(plan, surfaces)

Where the driver has no stereo visual (Xvfb, llvmpipe, most consumer drivers) use the emulation: two
ordinary framebuffers named 'left' and 'right' (what `presenter.output.offscreen` does).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

from presenter.errors import OutputError
from presenter.gpu.compositor import Surface

__all__ = ["GL_BACK_LEFT", "GL_BACK_RIGHT", "has_stereo_visual", "quad_buffer_surfaces"]

GL_BACK_LEFT = 0x0402
GL_BACK_RIGHT = 0x0403
GL_STEREO = 0x0C33

ProcAddress = Callable[[str], Any]


def _function(loader: ProcAddress, name: str, prototype: Any) -> Any:
    address = loader(name)
    if address is not None and not isinstance(address, int):  # glfw returns a ctypes function pointer
        address = ctypes.cast(address, ctypes.c_void_p).value
    if not address:
        raise OutputError(f"the GL loader has no {name}: cannot drive quad-buffer stereo")
    return prototype(int(address))


def has_stereo_visual(loader: ProcAddress) -> bool:
    """Whether the current context's default framebuffer has left and right back buffers."""
    prototype = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.POINTER(ctypes.c_ubyte))
    get_booleanv = _function(loader, "glGetBooleanv", prototype)
    value = ctypes.c_ubyte(0)
    get_booleanv(GL_STEREO, ctypes.byref(value))
    return bool(value.value)


def quad_buffer_surfaces(ctx: Any, loader: ProcAddress) -> dict[str, Surface]:
    """The 'left' and 'right' surfaces of the current stereo window (its default framebuffer)."""
    if not has_stereo_visual(loader):
        renderer = ctx.info.get("GL_RENDERER", "this driver")
        raise OutputError(
            f"quad-buffer stereo: the GL context ({renderer}) has no stereo visual (GL_STEREO is false); "
            f"use output mode dual-projector, or the quad-buffer emulation of the offscreen output"
        )
    draw_buffer = _function(loader, "glDrawBuffer", ctypes.CFUNCTYPE(None, ctypes.c_uint))
    screen = ctx.detect_framebuffer(0)
    return {
        "left": Surface(name="left", framebuffer=screen, select=lambda: draw_buffer(GL_BACK_LEFT)),
        "right": Surface(name="right", framebuffer=screen, select=lambda: draw_buffer(GL_BACK_RIGHT)),
    }
