"""What the service loop draws into: the `ServiceOutput` protocol, and its offscreen implementation.

An output holds the GL context's stimuli (`residency`), draws a `StereoPlan` into the image that the
next `present()` shows (`render`), and optionally into a second, *standby* image (`render_standby`)
that `promote_standby()` makes the shown one. The scheduler uses the standby image to keep the armed
trial's first frame, or a playing trial's next frame, drawn ahead of time, so that a `play` read just
before a vsync still starts on it however long drawing takes (see `presenter.core.scheduler`). The
clock calls `present()` in its `queue()` or `swap()`, and times the flip once what it shows is drawn
(offscreen, `present` waits for it); `flush()` starts the drawing issued so far without waiting for
it, `finish()` waits until it is done; `read_back()` returns what was presented last, by surface name
(for `--verify-tags` and selftest); outputs that cannot read back return None.

`OutputPort.draw` finishes an image drawn into the shown image (it is final: the clock queues it
next) and only flushes one drawn into the standby image: on a GPU, or on llvmpipe with its own
drawing threads (LP_NUM_THREADS >= 1), the standby image is drawn while the frame thread answers
requests and waits for its vsync. (With LP_NUM_THREADS=0 llvmpipe draws on the calling thread
inside the flush, so the frame thread is busy for the whole draw either way.)

Frame-sequential output draws both eyes' buffers of a plan ('left', 'right') and shows them on
alternate refreshes: its clock (`presenter.core.FrameSequentialClock`) calls `show_eye(eye)` before
each swap, and `present()` then puts that eye's buffer on screen (other modes ignore `show_eye`).

After `promote_standby()` the standby image holds nothing the loop relies on (an output may swap the
two images, or copy the standby one into the shown one): it is drawn again before the next promote.

`keeps_images`: True when an image stays intact after it was presented (the output draws into its own
framebuffers), so that an unchanged plan need not be drawn again. A window output that draws straight
into a double-buffered back buffer sets it False (and `supports_standby` False unless it blits a
standby framebuffer in `present`).

`OffscreenServiceOutput` draws into two sets of RGBA8 framebuffers (one per surface of the mode each)
on a standalone EGL context (or a given one: the test suite's shared context, never released here).
`OutputPort` carries out the scheduler's drawing decisions on an output: the part of a
`presenter.core.LoopPort` that the service, the selftest and the preview share.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Protocol

import numpy as np

from presenter.core import FramePlan, Image
from presenter.errors import OutputError
from presenter.gpu.residency import Residency
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan, plan_from_frame_plan
from presenter.media.frames import Eye
from presenter.output.offscreen import OffscreenGL, SurfaceSet

__all__ = ["OffscreenServiceOutput", "OutputPort", "ServiceOutput"]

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

    def flush(self) -> None: ...

    def present(self) -> None: ...

    def show_eye(self, eye: Eye) -> None: ...

    def read_back(self) -> Mapping[str, np.ndarray] | None: ...

    def close(self) -> None: ...


class OutputPort:
    """The drawing half of a `presenter.core.LoopPort`: the scheduler's images are this output's."""

    def __init__(self, output: ServiceOutput) -> None:
        self.output = output

    @property
    def supports_standby(self) -> bool:
        return self.output.supports_standby

    @property
    def keeps_images(self) -> bool:
        return self.output.keeps_images

    def draw(self, image: Image, plan: FramePlan) -> None:
        """`plan`'s picture into the shown image, drawn when this returns, or into the standby image,
        started (flushed: a driver that draws on its own threads, or a GPU, goes on while the loop
        does; nothing would start it until the next flush otherwise, and llvmpipe draws on flush)."""
        stereo = plan_from_frame_plan(plan)
        if image == "shown":
            self.output.render(stereo)
            self.output.finish()
        else:
            self.output.render_standby(stereo)
            self.output.flush()

    def promote(self) -> None:
        self.output.promote_standby()

    def image_final(self, plan: FramePlan) -> None:
        pass


class OffscreenServiceOutput(OffscreenGL):
    """Offscreen EGL: a shown and a standby set of framebuffers, swapped by `promote_standby`."""

    def _open_surfaces(self, settings: CompositorSettings) -> None:
        self._sets = (SurfaceSet(self.ctx, settings), SurfaceSet(self.ctx, settings))
        self._shown = 0
        self._eye: Eye = "left"
        self.on_screen: str | None = None  # frame-sequential: the buffer the last present showed

    def show_eye(self, eye: Eye) -> None:
        """Frame-sequential output: the next `present` shows this eye's buffer."""
        self._eye = eye

    @property
    def settings(self) -> CompositorSettings:
        return self.compositor.settings

    @property
    def supports_standby(self) -> bool:
        return True

    @property
    def keeps_images(self) -> bool:
        return True

    def render(self, plan: StereoPlan) -> None:
        self._draw(plan, self._sets[self._shown].surfaces)

    def render_standby(self, plan: StereoPlan) -> None:
        self._draw(plan, self._sets[1 - self._shown].surfaces)

    def promote_standby(self) -> None:
        self._shown = 1 - self._shown

    def finish(self) -> None:
        self.ctx.finish()

    def present(self) -> None:
        self.ctx.finish()  # offscreen, "on screen" means drawn: the flip is timed after this
        if self.settings.mode == "frame-sequential":
            self.on_screen = self._eye

    def read_screen(self) -> np.ndarray:
        """Frame-sequential output: the buffer the last `present` showed, as the display shows it."""
        if self.on_screen is None:
            raise OutputError("read_screen: nothing was presented in frame-sequential mode yet")
        return self._sets[self._shown].read(self.on_screen)

    def read_back(self) -> dict[str, np.ndarray]:
        """The shown buffers as (H, W, 3) uint8 arrays, row 0 at the top."""
        return self._sets[self._shown].read_all()

    def close(self) -> None:
        """Free every GL object; a context this output created is made not current and released."""
        for surfaces in self._sets:
            surfaces.release()
        self._release_gl()
