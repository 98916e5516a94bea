"""What the service loop draws into: the `ServiceOutput` protocol, and its offscreen implementation.

An output holds the GL context's stimuli (`residency`), draws a `StereoPlan` into the image that the
next `present()` shows (`render`), and optionally into a second, *standby* image (`render_standby`)
that `promote_standby()` makes the shown one. The loop uses the standby image to keep the armed
trial's first frame drawn ahead of time, so that a `play` read just before a vsync still starts on
it however long drawing takes (see `presenter.service.server`). The clock calls `present()` inside
its `swap()`; `finish()` waits until drawing is done; `read_back()` returns what was presented last,
by surface name (for `--verify-tags` and selftest); outputs that cannot read back return None.

After `promote_standby()` the standby image holds nothing the loop relies on (an output may swap the
two images, or copy the standby one into the shown one): it is drawn again before the next promote.

`keeps_images`: True when an image stays intact after it was presented (the output draws into its own
framebuffers), so that an unchanged plan need not be drawn again. A window output that draws straight
into a double-buffered back buffer sets it False (and `supports_standby` False unless it blits a
standby framebuffer in `present`).

`OffscreenServiceOutput` draws into two sets of RGBA8 framebuffers (one per surface of the mode each)
on a standalone EGL context (or a given one: the test suite's shared context, never released here).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from presenter.errors import OutputError
from presenter.gpu.compositor import Compositor, Surface
from presenter.gpu.plan import StereoPlan
from presenter.gpu.programs import unbind_framebuffer
from presenter.gpu.residency import Residency
from presenter.gpu.settings import CompositorSettings
from presenter.output.offscreen import create_offscreen_context

__all__ = ["OffscreenServiceOutput", "ServiceOutput"]

log = logging.getLogger(__name__)


class ServiceOutput(Protocol):
    """See the module docstring; the window outputs implement the same methods."""

    @property
    def residency(self) -> Residency: ...

    @property
    def settings(self) -> CompositorSettings: ...

    @property
    def supports_standby(self) -> bool: ...

    @property
    def keeps_images(self) -> bool: ...

    def render(self, plan: StereoPlan) -> None: ...

    def render_standby(self, plan: StereoPlan) -> None: ...

    def promote_standby(self) -> None: ...

    def finish(self) -> None: ...

    def present(self) -> None: ...

    def read_back(self) -> Mapping[str, np.ndarray] | None: ...

    def close(self) -> None: ...


class OffscreenServiceOutput:
    """Offscreen EGL: a shown and a standby set of framebuffers, swapped by `promote_standby`."""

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
        self._residency = Residency(self.ctx, budget_bytes=budget_bytes, max_layers=max_layers)
        self.compositor = Compositor(self.ctx, settings, self._residency)
        self._textures: list[Any] = []
        self._sets = (self._surfaces(), self._surfaces())
        self._shown = 0

    @property
    def residency(self) -> Residency:
        return self._residency

    @property
    def settings(self) -> CompositorSettings:
        return self.compositor.settings

    @property
    def supports_standby(self) -> bool:
        return True

    @property
    def keeps_images(self) -> bool:
        return True

    def _surfaces(self) -> dict[str, Surface]:
        size = self.settings.size_px
        surfaces = {}
        for name in self.settings.surface_names:
            texture = self.ctx.texture(size, 4)
            self._textures.append(texture)
            surfaces[name] = Surface(name=name, framebuffer=self.ctx.framebuffer(color_attachments=[texture]))
        return surfaces

    def _draw(self, plan: StereoPlan, surfaces: dict[str, Surface]) -> None:
        self.compositor.render(plan, surfaces)
        error = self.ctx.error
        if error != "GL_NO_ERROR":
            raise OutputError(f"rendering into the offscreen buffers failed: {error}")

    def render(self, plan: StereoPlan) -> None:
        self._draw(plan, self._sets[self._shown])

    def render_standby(self, plan: StereoPlan) -> None:
        self._draw(plan, self._sets[1 - self._shown])

    def promote_standby(self) -> None:
        self._shown = 1 - self._shown

    def finish(self) -> None:
        self.ctx.finish()

    def present(self) -> None:
        self.ctx.finish()  # offscreen, "on screen" means drawn: the flip is timed after this

    def read_back(self) -> dict[str, np.ndarray]:
        """The shown buffers as (H, W, 3) uint8 arrays, row 0 at the top."""
        width, height = self.settings.size_px
        images = {}
        for name, surface in self._sets[self._shown].items():
            data = surface.framebuffer.read(components=3, alignment=1)
            images[name] = np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)[::-1].copy()
        return images

    def close(self) -> None:
        """Free every GL object; a context this output created is made not current and released."""
        unbind_framebuffer(self.ctx)
        for surfaces in self._sets:
            for surface in surfaces.values():
                surface.framebuffer.release()
        for texture in self._textures:
            texture.release()
        self.compositor.release()
        self._residency.release()
        if self._owns_context:
            self.ctx.__exit__(None, None, None)  # not current before release (see PLATFORM.md)
            self.ctx.release()
