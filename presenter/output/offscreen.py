"""Offscreen output: an EGL context with no display, the compositor, and readback of every buffer.

    output = OffscreenOutput(settings)                  # its own standalone EGL context
    output.preload(source)                              # or output.residency / PreloadTask for slices
    output.render(StereoPlan.of("walk", 12))
    images = output.read_all()                          # {"left": (H, W, 3) uint8, ...}, row 0 at the top

Each physical buffer of the mode is an RGBA8 framebuffer named like the compositor's surfaces
('left'/'right' for quad-buffer, its emulation, and dual-projector; 'screen' otherwise). Pass `ctx` to
share an existing context (the test suite's single EGL context); the output then never releases it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import logging
import os
from collections.abc import Callable
from typing import Any

import moderngl
import numpy as np

from presenter.errors import OutputError
from presenter.gpu.compositor import Compositor, Surface
from presenter.gpu.preload import preload
from presenter.gpu.programs import unbind_framebuffer
from presenter.gpu.residency import Residency, ResidentStimulus
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import EyeFrameSource

__all__ = ["APT_HINT", "OffscreenGL", "OffscreenOutput", "SurfaceSet", "create_offscreen_context"]

log = logging.getLogger(__name__)

APT_HINT = "apt-get install -y --no-install-recommends libegl1 libgl1 libgl1-mesa-dri"

# What glcontext's EGL backend says, and what is missing then.
_KNOWN_FAILURES = (
    ("libGL", "the GL libraries are not installed (libGL.so not loaded)"),
    ("libEGL", "the EGL library is not installed (libEGL.so not loaded)"),
    ("eglInitialize failed", "EGL found no Mesa driver (eglInitialize failed)"),
)


def create_offscreen_context() -> moderngl.Context:
    """A standalone EGL OpenGL 3.3+ context; OutputError with the apt command when GL is missing."""
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)  # type: ignore[arg-type]
    except Exception as exc:  # glcontext raises plain Exception; anything else is re-raised below
        message = str(exc)
        for needle, meaning in _KNOWN_FAILURES:
            if needle in message:
                raise OutputError(
                    f"cannot open an offscreen EGL OpenGL context: {meaning}: {message}; install them with "
                    f"`sudo {APT_HINT}`"
                ) from exc
        if type(exc) is Exception or isinstance(exc, moderngl.Error):
            raise OutputError(f"cannot open an offscreen EGL OpenGL 3.3 context: {message}") from exc
        raise


@functools.cache
def _gl_flush() -> Callable[[], None]:
    """glFlush for the current EGL context, through eglGetProcAddress (moderngl offers only glFinish),
    from the EGL library glcontext loads (GLCONTEXT_LINUX_LIBEGL names it where it is set)."""
    name = os.environ.get("GLCONTEXT_LINUX_LIBEGL") or ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        egl = ctypes.CDLL(name)
    except OSError as exc:
        raise OutputError(
            f"cannot load the EGL library {name!r} for glFlush: {exc}; install it with `sudo {APT_HINT}`"
        ) from exc
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    address = egl.eglGetProcAddress(b"glFlush")
    if not address:
        raise OutputError(f"the EGL library {name!r} has no glFlush")
    return ctypes.CFUNCTYPE(None)(address)


class SurfaceSet:
    """RGBA8 framebuffers, one per physical buffer of an output mode (named as the compositor's
    surfaces), and their readback."""

    def __init__(self, ctx: Any, settings: CompositorSettings) -> None:
        self.ctx = ctx
        self.size_px = settings.size_px
        self.surfaces: dict[str, Surface] = {}
        self._textures: list[Any] = []
        for name in settings.surface_names:
            texture = ctx.texture(self.size_px, 4)
            self._textures.append(texture)
            self.surfaces[name] = Surface(name=name, framebuffer=ctx.framebuffer(color_attachments=[texture]))

    def read(self, name: str) -> np.ndarray:
        """The buffer `name` as an (H, W, 3) uint8 array, row 0 at the top."""
        if name not in self.surfaces:
            raise OutputError(f"offscreen buffer {name!r}: this mode has {', '.join(self.surfaces)}")
        width, height = self.size_px
        data = self.surfaces[name].framebuffer.read(components=3, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)[::-1].copy()

    def read_all(self) -> dict[str, np.ndarray]:
        return {name: self.read(name) for name in self.surfaces}

    def release(self) -> None:
        if self.surfaces:
            unbind_framebuffer(self.ctx)
        for surface in self.surfaces.values():
            surface.framebuffer.release()
        for texture in self._textures:
            texture.release()
        self.surfaces.clear()
        self._textures.clear()


class OffscreenGL:
    """What every offscreen output holds: the EGL context (its own, or a shared one it never releases),
    the stimuli resident in it and the compositor. Subclasses make their framebuffers in
    `_open_surfaces` (called last here) and release them before `_release_gl`."""

    def __init__(
        self,
        settings: CompositorSettings,
        *,
        ctx: Any = None,
        budget_bytes: int | None = None,
        max_layers: int | None = None,
    ) -> None:
        self._owns_context = ctx is None
        self.ctx = create_offscreen_context() if ctx is None else ctx
        self._flush = _gl_flush()  # looked up here, once, not in the frame loop's first flush
        self._residency = Residency(self.ctx, budget_bytes=budget_bytes, max_layers=max_layers)
        self.compositor = Compositor(self.ctx, settings, self._residency)
        self._open_surfaces(settings)

    def _open_surfaces(self, settings: CompositorSettings) -> None:
        raise NotImplementedError

    @property
    def residency(self) -> Residency:
        return self._residency

    def _draw(self, plan: StereoPlan, surfaces: dict[str, Surface]) -> None:
        self.compositor.render(plan, surfaces)
        error = self.ctx.error
        if error != "GL_NO_ERROR":
            raise OutputError(f"rendering into the offscreen buffers failed: {error}")

    def flush(self) -> None:
        """Start drawing what was issued, without waiting for it (glFlush): a driver that draws on its
        own threads (llvmpipe with LP_NUM_THREADS >= 1) or a GPU draws while the caller goes on."""
        self._flush()

    def _release_gl(self) -> None:
        """Free the compositor and the stimuli; a context this output created is made not current and
        released. Subclasses release their framebuffers first."""
        self.compositor.release()
        self._residency.release()
        if self._owns_context:
            self.ctx.__exit__(None, None, None)  # not current before release: glcontext would leave EGL current
            self.ctx.release()


class OffscreenOutput(OffscreenGL):
    """The compositor drawing into framebuffers, one per physical buffer of the output mode.

    `OffscreenOutput(settings, ctx=None, budget_bytes=None, max_layers=None)` (see `OffscreenGL`)."""

    def _open_surfaces(self, settings: CompositorSettings) -> None:
        self._set = SurfaceSet(self.ctx, settings)

    @property
    def settings(self) -> CompositorSettings:
        return self.compositor.settings

    @settings.setter
    def settings(self, settings: CompositorSettings) -> None:
        self.compositor.settings = settings
        self._set.release()
        self._set = SurfaceSet(self.ctx, settings)

    @property
    def surface_names(self) -> tuple[str, ...]:
        return tuple(self._set.surfaces)

    def preload(self, source: EyeFrameSource) -> ResidentStimulus:
        """Decode and upload a whole stimulus (blocking)."""
        return preload(self.residency, source)

    def render(self, plan: StereoPlan) -> None:
        self._draw(plan, self._set.surfaces)

    def read(self, name: str) -> np.ndarray:
        """The buffer `name` as an (H, W, 3) uint8 array, row 0 at the top."""
        return self._set.read(name)

    def read_all(self) -> dict[str, np.ndarray]:
        return self._set.read_all()

    def close(self) -> None:
        """Free every GL object; a context this output created is made not current and released."""
        self._set.release()
        self._release_gl()

    def __enter__(self) -> OffscreenOutput:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
