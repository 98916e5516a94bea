"""Window outputs (glfw): the rig's windows, the compositor drawing into them, swap, keys, readback.

    output = WindowOutput(rig)                   # OutputError: no display, no monitor, no stereo visual
    task = PreloadTask(output.residency, source)  # stimuli go into output.residency, as offscreen
    choice = pick_clock(rig, output)              # presenter.output.swap_clock: SwapClock or PacedClock
    while not output.should_close:
        keys = output.poll()                      # glfw events; key names pressed since the last poll
        output.render(plan)                       # StereoPlan -> every surface of the mode, every window
        flip = choice.clock.swap()                # the clock calls output.present() (and finish)
    output.close()

What the rig opens (`presenter.output.window_layout`): one window, fullscreen on the rig's monitor (by
name or index) or windowed and resizable; a quad-buffer stereo window (`quad_buffer = "native"`:
GL_BACK_LEFT and GL_BACK_RIGHT); or, for dual-projector "two-windows", one window per projector, the
second sharing the first one's objects. `WindowOutput(rig, preview=True)` is the preview's single
resizable window, where two-buffer modes (quad-buffer, dual-projector two-windows, frame-sequential)
show their two buffers side by side. Frame-sequential output (not in the preview) draws both eyes'
buffers as window-sized textures, and each `present` copies the one `show_eye` named (its clock,
`presenter.core.FrameSequentialClock`, names the left eye, then the right) into the window and swaps.
A rig with `[mirror] enabled = true` (not in the preview) adds the operator's mirror window
(`presenter.output.mirror`): every `present` shows it what the subjects' windows are about to show,
with the line last given to `show_status`.

The compositor always draws in the first window's context: a surface is that window's back buffer
(or its left or right back buffer), or a texture that is then copied pixel for pixel into its window
(`presenter.output.open_window`), in that window's own context for the second projector's. Buffers
follow the window size: `poll` notices a resize and the compositor's `size_px` changes with it (the
caller's `settings.size_px` is ignored). The output has the methods of the service loop's
`ServiceOutput` (render, render_standby, promote_standby, present, finish, read_back, close).

Its collaborators: `window_events` (keys and resizes between polls), `window_surfaces` (the
compositor's surfaces and copying them into the windows), `window_readback` (reading them back),
`fullscreen` (fullscreen toggling, the monitor's refresh), `mirror` and `text_overlay`.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence

import glfw
import numpy as np

from presenter.errors import OutputError
from presenter.gpu.compositor import Compositor, Surface
from presenter.gpu.preload import preload
from presenter.gpu.residency import Residency, ResidentStimulus
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import Eye, EyeFrameSource
from presenter.output.displays import MonitorInfo, read_monitors
from presenter.output.fullscreen import FullscreenSwitch, monitor_refresh_hz
from presenter.output.glfw_windows import glfw_session, glfw_text
from presenter.output.mirror import MirrorWindow
from presenter.output.open_window import OpenWindow
from presenter.output.status_line import TextBox
from presenter.output.text_overlay import TextOverlay
from presenter.output.window_events import WindowEvents
from presenter.output.window_layout import SurfaceLayout, plan_routes, plan_windows
from presenter.output.window_readback import read_surface, read_window
from presenter.output.window_surfaces import WindowSurfaces
from presenter.rig import Rig

__all__ = ["WindowOutput"]

log = logging.getLogger(__name__)


class WindowOutput:
    """The compositor drawing into the rig's windows; see the module docstring.

    It has the methods of `presenter.service.output_port.ServiceOutput`: `keeps_images` is False (a back
    buffer is undefined after a swap); the standby image is a set of textures that `promote_standby`
    copies into the back buffers (the standby image itself stays as it was).
    """

    keeps_images = False
    supports_standby = True

    def __init__(
        self,
        rig: Rig,
        *,
        preview: bool = False,
        title: str = "mirrorstim",
        budget_bytes: int | None = None,
        visible: bool = True,
    ) -> None:
        self.rig = rig
        self._preview = preview
        self._eye: Eye = "left"  # frame-sequential: the buffer the next present shows
        self._windows: list[OpenWindow] = []
        self._events = WindowEvents()
        self._surfaces = WindowSurfaces(self._windows)
        self._compositor: Compositor | None = None
        self._residency: Residency | None = None
        self._title = title
        self._text: TextOverlay | None = None  # the operator's text over the first window (draw_text)
        self._mirror: MirrorWindow | None = None
        self._presents = 0  # counted for [mirror] every
        glfw_session.acquire()
        try:
            self.monitors: tuple[MonitorInfo, ...] = read_monitors()
            for plan in plan_windows(rig, self.monitors, preview=preview):
                share = self._windows[0] if self._windows else None
                self._windows.append(OpenWindow.open(plan, title=title, visible=visible, share=share))
                self._events.attach(self._windows[-1].handle)
            self.ctx = self._windows[0].ctx
            self._fullscreen = FullscreenSwitch(self._windows[0])
            self._windows[0].make_current()
            self._residency = Residency(self.ctx, budget_bytes=budget_bytes)
            layout = self._plan_routes(CompositorSettings.from_rig(rig, size_px=self._windows[0].size_px))
            settings = CompositorSettings.from_rig(rig, size_px=layout.buffer_size_px)
            self._compositor = Compositor(self.ctx, settings, self._residency)
            self._surfaces.build(layout)
            if rig.mirror.enabled and not preview:
                self._mirror = MirrorWindow(
                    self._windows[0], layout=layout, size_px=rig.mirror.size_px, title=f"{title} mirror"
                )
        except BaseException:
            self.close()
            raise
        log.info("opened %s", "; ".join(w.plan.describe() for w in self._windows))
        if self._mirror is not None:
            log.info("opened the operator's mirror window %dx%d", *self._mirror.size_px)

    # --- the layout ------------------------------------------------------------------------------------

    def _plan_routes(self, settings: CompositorSettings) -> SurfaceLayout:
        sizes = [window.size_px for window in self._windows]
        return plan_routes(
            settings.surface_names, sizes, stereo=self._windows[0].plan.stereo, sequential=self._sequential(settings)
        )

    def _sequential(self, settings: CompositorSettings) -> bool:
        return settings.mode == "frame-sequential" and not self._preview

    # --- state ------------------------------------------------------------------------------------------

    @property
    def compositor(self) -> Compositor:
        if self._compositor is None:
            raise OutputError("the window output is closed")
        return self._compositor

    @property
    def residency(self) -> Residency:
        if self._residency is None:
            raise OutputError("the window output is closed")
        return self._residency

    @property
    def settings(self) -> CompositorSettings:
        return self.compositor.settings

    @settings.setter
    def settings(self, settings: CompositorSettings) -> None:
        """New settings (mode, eyes, overlays); `size_px` is set from the windows."""
        layout = self._plan_routes(settings)
        self.compositor.settings = dataclasses.replace(settings, size_px=layout.buffer_size_px)
        self._surfaces.build(layout)

    @property
    def surfaces(self) -> dict[str, Surface]:
        """The compositor's surfaces now (they change with the mode and the window size)."""
        return dict(self._surfaces.surfaces)

    @property
    def surface_names(self) -> tuple[str, ...]:
        return tuple(self._surfaces.surfaces)

    @property
    def layout(self) -> SurfaceLayout:
        """The buffer size and where each surface goes in which window."""
        return self._surfaces.layout

    @property
    def window_count(self) -> int:
        return len(self._windows)

    def window_size(self, index: int = 0) -> tuple[int, int]:
        """Framebuffer size of window `index` in pixels."""
        return self._windows[index].size_px

    @property
    def monitor_refresh_hz(self) -> int:
        """The refresh the first window's monitor reports (0: not reported, e.g. Xvfb)."""
        return monitor_refresh_hz(self._windows[0])

    @property
    def should_close(self) -> bool:
        """A window's close button was pressed (or the window manager asked it to close)."""
        return any(glfw.window_should_close(window.handle) for window in self._windows)

    @property
    def fullscreen(self) -> bool:
        return self._fullscreen.on

    # --- per refresh --------------------------------------------------------------------------------

    def poll(self) -> list[str]:
        """Process window events; the key names (`presenter.output.keyboard`) pressed since the last poll.
        A changed window size resizes the compositor's buffers here."""
        glfw.poll_events()
        if self._events.take_resized():
            self.sync_size()
        return self._events.take_keys()

    def sync_size(self) -> None:
        """Re-read the window sizes and resize the buffers if they changed (a minimised window: no change)."""
        self._events.take_resized()
        if all(min(window.size_px) >= 2 for window in self._windows):
            layout = self._plan_routes(self.settings)
            if layout != self.layout:
                log.info("window size %dx%d: buffers now %dx%d", *self._windows[0].size_px, *layout.buffer_size_px)
                self.settings = self.settings

    def preload(self, source: EyeFrameSource) -> ResidentStimulus:
        """Decode and upload a whole stimulus (blocking); `PreloadTask(output.residency, ...)` slices it."""
        return preload(self.residency, source)

    def render(self, plan: StereoPlan) -> None:
        """Draw `plan` into every surface and copy texture surfaces into their windows (not swapped)."""
        self.compositor.render(plan, self._surfaces.surfaces)
        self._forward()

    def render_standby(self, plan: StereoPlan) -> None:
        """Draw `plan` into the standby image (textures), for a later `promote_standby`."""
        self._surfaces.draw_standby(self.compositor, plan)

    def promote_standby(self) -> None:
        """Copy the standby image into the windows' back buffers: the next `present` shows it."""
        self._surfaces.promote_standby(self.compositor)
        self._forward()

    def _forward(self) -> None:
        settings = self.settings
        self._surfaces.forward(background_rgb=settings.background_rgb, sequential=self._sequential(settings))

    def show_eye(self, eye: Eye) -> None:
        """Frame-sequential output: the next `present` shows this eye's buffer (other modes: ignored)."""
        self._eye = eye

    def present(self) -> None:
        """Swap every window's buffers (swap interval 1: on the next vsync where the display has one).
        Frame-sequential output first copies the buffer of the eye `show_eye` named into the window."""
        if self._sequential(self.settings):
            self._surfaces.show_sequential(self._eye)
        self._update_mirror()
        for window in reversed(self._windows):  # the first window last: its context stays current
            window.make_current()
            glfw.swap_buffers(window.handle)

    def flush(self) -> None:
        """glFlush in the compositor's context: drawing starts, without waiting for it."""
        self._windows[0].raw.flush()

    def finish(self) -> None:
        """glFinish in the compositor's context: returns once drawing and the last swap are done."""
        self.ctx.finish()

    def _single(self, what: str) -> OpenWindow:
        if len(self._windows) != 1:
            raise OutputError(f"{what} needs a single-window output; this one has {len(self._windows)} windows")
        return self._windows[0]

    def set_fullscreen(self, on: bool) -> None:
        """Fullscreen on the window's monitor (the rig's, else the primary) or back to its windowed box."""
        self._single("fullscreen toggling")
        if on == self.fullscreen:
            return
        self._fullscreen.set(on)
        self.sync_size()

    def set_window_size(self, size_px: tuple[int, int]) -> None:
        """Resize a windowed single-window output (the buffers follow)."""
        glfw.set_window_size(self._single("resizing").handle, *size_px)
        self.sync_size()

    # --- the operator's text -------------------------------------------------------------------------

    @property
    def title(self) -> str:
        """The first window's title, as glfw reads it back (glfw 3.4), else as last set."""
        getter = getattr(glfw, "get_window_title", None)
        return self._title if getter is None else glfw_text(getter(self._windows[0].handle))

    def set_title(self, text: str) -> None:
        """Set the first window's title (slow on some window systems: call it when the text changes)."""
        if text != self._title:
            glfw.set_window_title(self._windows[0].handle, text)
            self._title = text

    def draw_text(self, boxes: Sequence[TextBox]) -> list[tuple[int, int, int, int]]:
        """Blend text boxes (`presenter.output.status_line`) over the first window's back buffer, after
        `render` or `promote_standby` put this refresh's surfaces in it; returns where each went. The
        compositor's texture surfaces never get the text; a surface that is the window's own back buffer
        (single-buffer modes) holds it until the next draw, so `read` of it would show it too."""
        window = self._windows[0]
        if self._text is None:
            self._text = TextOverlay(window)
        self.ctx.screen.use()
        drawn = self._text.draw(boxes, target_size_px=window.size_px)
        self._surfaces.check("drawing text over the window")
        return drawn

    # --- the mirror window (presenter.output.mirror) ---------------------------------------------------

    @property
    def mirror(self) -> MirrorWindow | None:
        """The operator's mirror window; None without one (or once it was closed)."""
        return self._mirror

    @property
    def shows_status(self) -> bool:
        """A mirror window shows the lines given to `show_status`."""
        return self._mirror is not None

    def show_status(self, line: str) -> None:
        """The status line the mirror window shows from the next `present` on."""
        if self._mirror is not None:
            self._mirror.line = line

    def mirror_sources(self) -> list[tuple[int, int]]:
        """Each surface as `RawGL.blit` reads it: (framebuffer, read buffer), in the layout's order."""
        return self._surfaces.sources()

    def _update_mirror(self) -> None:
        """Before the subjects' swap, every `[mirror] every` presents: the mirror shows what they will
        (a closed mirror is let go)."""
        mirror = self._mirror
        self._presents += 1
        if mirror is None or (self._presents - 1) % self.rig.mirror.every:
            return
        glfw.poll_events()  # the mirror's close button; the service reads no keys
        self._events.discard_keys()
        if mirror.close_requested:
            log.info("the operator's mirror window was closed; the output goes on without it")
            mirror.close()
            self._mirror = None
            return
        self.ctx.scissor = None
        mirror.update(self.mirror_sources(), self.layout.buffer_size_px)
        self._surfaces.check("updating the mirror window")

    # --- readback -----------------------------------------------------------------------------------

    def read(self, name: str) -> np.ndarray:
        """Surface `name` as drawn (before the swap), (H, W, 3) uint8, row 0 at the top."""
        return read_surface(self._surfaces, self._windows, name)

    def read_all(self) -> dict[str, np.ndarray]:
        """Every surface as drawn for the next swap, by surface name (as `OffscreenOutput.read_all`)."""
        return {name: self.read(name) for name in self._surfaces.surfaces}

    def read_back(self) -> dict[str, np.ndarray]:
        """`read_all`, under the name of `presenter.service.output_port.ServiceOutput`."""
        return self.read_all()

    def read_window(self, index: int = 0) -> np.ndarray:
        """What window `index` will show at the next swap: its back buffer, (H, W, 3) uint8, top row first."""
        return read_window(self._windows, index)

    # --- closing ------------------------------------------------------------------------------------

    def close(self) -> None:
        """Free every GL object and close the windows (safe to call twice); glfw stays initialised."""
        if self._windows:
            if self._mirror is not None:
                self._mirror.close()
                self._mirror = None
            self._surfaces.release()
            if self._text is not None:
                self._text.release()
                self._text = None
            if self._compositor is not None:
                self._compositor.release()
            if self._residency is not None:
                self._residency.release()
            for window in reversed(self._windows):
                window.make_current()
                window.release()
                glfw.make_context_current(None)  # type: ignore[arg-type]
                glfw.destroy_window(window.handle)
            self._windows.clear()
        self._compositor = None
        self._residency = None

    def __enter__(self) -> WindowOutput:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
