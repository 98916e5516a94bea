"""The workbench window: its frame loop, its GL objects and its screenshots.

`Workbench.run()` polls the window (or takes the script's injected events), lets the view code
(`viewer`, `panels`, `timeline`) lay out one ImGui frame over the project being edited (an
`editor.Editor`, which every change to the project goes through), draws it, and swaps. Closing the
window (or an error) ends the loop in a `finally` that saves, stops decoding and releases every GL object.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import cv2
from imgui_bundle import imgui

from authoring.errors import AuthoringError
from authoring.project import to_json
from authoring.workbench.frames import FrameCache
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.events import CloseRequest, Event, MouseMove
from authoring.workbench.gui.imgui_gl import ImGuiRenderer, feed
from authoring.workbench.gui.pose_render import PoseView
from authoring.workbench.gui.script import Script
from authoring.workbench.gui.viewer import Viewer
from authoring.workbench.gui.window import Window
from authoring.workbench.history import Session
from authoring.workbench.spacemouse import SixDofDevice
from authoring.workbench.target import CalibrationObject
from protocol.util.json_files import write_json

__all__ = ["Workbench"]

logger = logging.getLogger(__name__)

SCRIPT_DT_S = 1.0 / 60.0  # a scripted session's frames are this long, whatever the clock says


class Workbench:
    """One project in one window (see the module docstring). Use `run()`, then it is closed."""

    def __init__(
        self, window: Window, session: Session, cache: FrameCache, *, target: CalibrationObject | None = None,
        script: Script | None = None, screenshots: Path | None = None, six_dof: SixDofDevice | None = None,
    ) -> None:  # fmt: skip
        self.window, self.script, self.screenshots = window, script, screenshots
        self.editor = Editor(session, cache, target=target, six_dof=six_dof, scripted=script is not None)
        self._closing = False
        self._shot: str | None = None
        self._clock = time.monotonic()
        imgui.create_context()
        io = imgui.get_io()
        io.set_ini_filename(None)  # layout is fixed; nothing written beside the project
        io.config_input_trickle_event_queue = True
        self.renderer = ImGuiRenderer(window.ctx)
        self.pose_view = PoseView(window.ctx)
        self.viewer = Viewer(self.editor, window.ctx, self.renderer, self.pose_view)

    # ---- what scripts see -------------------------------------------------------------------------
    def image_to_window(self, eye: str, uv: tuple[float, float]) -> tuple[float, float]:
        return self.editor.image_to_window(eye, uv)

    def item_rect(self, label: str) -> tuple[float, float, float, float]:
        return self.editor.item_rect(label)

    def curve_to_window(self, frame: float, value: float) -> tuple[float, float]:
        return self.editor.curve_to_window(frame, value)

    def idle(self, fits_done: int | None = None) -> bool:
        """The frame shown is decoded and drawn, and no render or fit runs (`fits_done`: or only fits
        that have fitted that many frames, or renders that have drawn that many pairs, held there:
        `Script.job_hold`): a script may go on."""
        editor = self.editor
        jobs = editor.jobs.values()
        held = fits_done is not None and all(not job.done and job.progress[0] >= fits_done for job in jobs)
        return (
            editor.cache.ready(editor.state.frame)
            and not self.viewer.waiting
            and (not jobs or held)  # none running, nor one whose result is still to come into the project
        )

    def screenshot(self, name: str) -> None:
        self._shot = name

    # ---- the loop ---------------------------------------------------------------------------------
    def _events(self) -> list[Event]:
        events = self.window.poll()
        if self.script is not None:
            events += self.script.events(self)
            for job in self.editor.jobs.values():
                job.hold(self.script.job_hold())
        return events

    def run(self) -> int:
        """Run until the window is closed (or the script has closed it); saves and releases on the way out."""
        io, editor = imgui.get_io(), self.editor
        try:
            while not self._closing:
                editor.mouse_before = editor.mouse
                for event in self._events():
                    if isinstance(event, CloseRequest):
                        self._closing = True
                    elif isinstance(event, MouseMove):
                        editor.mouse = (float(event.x), float(event.y))
                    feed(io, event)
                if self._closing:
                    break
                now = time.monotonic()
                io.delta_time = SCRIPT_DT_S if self.script is not None else max(now - self._clock, 1e-4)
                self._clock = now
                width, height = self.window.size
                io.display_size = imgui.ImVec2(float(width), float(height))
                editor.layout.items.clear()
                editor.layout.labels.clear()
                imgui.new_frame()
                self.viewer.frame(width, height)
                imgui.render()
                ctx = self.window.ctx
                ctx.screen.use()
                ctx.viewport = (0, 0, width, height)
                ctx.clear(0.08, 0.08, 0.09)
                self.renderer.render(imgui.get_draw_data())
                error = ctx.error
                if error != "GL_NO_ERROR":
                    logger.warning("GL error after frame: %s", error)
                if self._shot is not None:
                    self._save_shot(self._shot)
                    self._shot = None
                self.window.swap()
            return 0
        finally:
            self.close()

    def _save_shot(self, name: str) -> None:
        if self.screenshots is None:
            self.editor.say(f"screenshot {name}: no --screenshot-dir folder given", error=True)
            return
        self.screenshots.mkdir(parents=True, exist_ok=True)
        picture = self.window.read_back()
        bgr = cv2.cvtColor(picture, cv2.COLOR_RGB2BGR)
        if not cv2.imwrite(str(self.screenshots / name), bgr, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
            self.editor.say(f"screenshot {name}: OpenCV could not write it", error=True)
            return
        layout = self.screenshots / (Path(name).stem + ".layout.json")
        state = {"mode": self.editor.state.mode, "frame": self.editor.state.frame, "status": self.editor.state.status,
                 "project": to_json(self.editor.project)}  # fmt: skip
        write_json(layout, {**self.editor.layout.to_json(), **state}, "screenshot layout", error=AuthoringError)

    def close(self) -> None:
        """Save, stop the decoder and the renders, release GL objects and the window (idempotent)."""
        try:
            self.editor.close()
        finally:
            self.viewer.release()
            self.pose_view.release()
            self.renderer.release()
            if imgui.get_current_context() is not None:
                imgui.destroy_context()
            self.window.close()
