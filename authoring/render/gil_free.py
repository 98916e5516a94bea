"""Waiting for the GL without holding Python's GIL.

moderngl calls OpenGL with the GIL held, so while a call waits for the drawing (`ctx.finish()`, or
llvmpipe finishing a drawing before a texture made from it is sampled) no other Python thread runs:
the render's encoder thread, the background movie's decoder, the progress bar stop with it. On
llvmpipe the drawing is most of a frame, so the stages that should overlap take turns instead.
`finish(ctx)` calls `glFinish` through ctypes, which releases the GIL for the call (the same
function of the same library, dispatched to the context current in this thread); where that library
cannot be found it falls back to `ctx.finish()`.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
from collections.abc import Callable

import moderngl

__all__ = ["finish"]


@functools.cache
def _gl_finish() -> Callable[[], object] | None:
    name = ctypes.util.find_library("GL")
    if name is None:
        return None
    try:
        function: Callable[[], object] = ctypes.CDLL(name).glFinish
    except (OSError, AttributeError):
        return None
    return function


def finish(ctx: moderngl.Context) -> None:
    """`ctx.finish()` with the GIL released while the GL works (`ctx` must be current in this thread)."""
    function = _gl_finish()
    if function is None:
        ctx.finish()
    else:
        function()
