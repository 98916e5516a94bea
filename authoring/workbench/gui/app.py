"""The workbench window: its state, its frame loop, and how every change reaches the project file.

`Workbench.run()` polls the window (or takes the script's injected events), lets the view code
(`viewer`, `panels`, `timeline`) lay out one ImGui frame, draws it, and swaps. All a person does to
the project goes through `commit(label, change)`: `change` is an action of `authoring.workbench
.actions` / `.posing`, the session saves the result atomically and keeps it for undo; an action's
`AuthoringError` is shown in the status line, never raised. What is not the project (mode, frame,
zoom, the pose being edited) is a frozen `ViewState`, replaced as it changes. Closing the window
(or an error) ends the loop in a `finally` that saves, stops decoding and releases every GL object.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from imgui_bundle import imgui

from authoring.errors import AuthoringError
from authoring.model.model import Model, Pose
from authoring.project import Project
from authoring.tracking.marks import EYES, Eye
from authoring.workbench import posing
from authoring.workbench.frames import FrameCache, Pair
from authoring.workbench.gui.events import CloseRequest, Event, MouseMove
from authoring.workbench.gui.imgui_gl import ImGuiRenderer, feed
from authoring.workbench.gui.pose_render import Job, PoseView
from authoring.workbench.gui.script import Script
from authoring.workbench.gui.window import Window
from authoring.workbench.history import Session
from authoring.workbench.spacemouse import SixDofDevice
from authoring.workbench.target import CalibrationObject
from authoring.workbench.views import ImageView, Rect

__all__ = ["MODES", "Mode", "ViewState", "Workbench"]

logger = logging.getLogger(__name__)

Mode = Literal["calibration", "features", "pose"]
MODES: tuple[Mode, ...] = ("calibration", "features", "pose")
SCRIPT_DT_S = 1.0 / 60.0  # a scripted session's frames are this long, whatever the clock says


@dataclass(frozen=True, slots=True, kw_only=True)
class ViewState:
    """Everything the window shows that is not the project (see the module docstring)."""

    mode: Mode = "calibration"
    frame: int = 0
    views: tuple[ImageView, ImageView] = (ImageView(), ImageView())
    point: int = 0  # the calibration object point the next click pairs with
    feature: str = "feature1"
    pending: tuple[Eye, tuple[float, float]] | None = None  # a click waiting for its match in the other view
    playing: bool = False
    track: str = "all"  # the timeline's track
    residual_scale: float = 10.0
    propagate_frames: int = 5
    move_to: int = 0
    warp_scale: float = 1.5
    retarget_model: str = "hand-left"
    live_ik: bool = True
    catalog: str = "stimuli"
    stimulus_id: str = "workbench-render"
    status: str = ""
    error: bool = False


@dataclass(slots=True)
class Layout:
    """Where the last frame drew the eye images (for mouse handling and scripts) and its widgets."""

    panels: dict[str, Rect] = field(default_factory=dict)
    items: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)


class Workbench:
    """One project in one window (see the module docstring). Use `run()`, then it is closed."""

    def __init__(
        self, window: Window, session: Session, cache: FrameCache, *, target: CalibrationObject | None = None,
        script: Script | None = None, screenshots: Path | None = None, six_dof: SixDofDevice | None = None,
    ) -> None:  # fmt: skip
        self.window, self.session, self.cache = window, session, cache
        self.target, self.script, self.screenshots, self.six_dof = target, script, screenshots, six_dof
        self.state = ViewState()
        self.layout = Layout()
        self.frame_count = cache.frame_count
        self.image_size = cache.movie.info.eye_size
        self.model: Model = posing.model_of(session.project, session.path)
        self.pose: Pose = posing.pose_at(session.project, self.model, 0)
        self.goals: dict[str, np.ndarray] = {}  # tip goals dragged by hand (snapped ones come from the project)
        self.pose_dirty = True
        self.jobs: dict[str, Job] = {}
        self.preview: Pair | None = None
        # the cursor as glfw (or a script) reports it: ImGui floors its own copy to whole pixels, and a
        # click on a zoomed-out image must keep its sub-pixel position
        self.mouse = (0.0, 0.0)
        self.mouse_before = (0.0, 0.0)
        self._closing = False
        self._shot: str | None = None
        self._clock = time.monotonic()
        self._play_from = (0.0, 0)
        imgui.create_context()
        io = imgui.get_io()
        io.set_ini_filename(None)  # layout is fixed; nothing written beside the project
        io.config_input_trickle_event_queue = True
        self.renderer = ImGuiRenderer(window.ctx)
        self.pose_view = PoseView(window.ctx)
        # imported here: the view modules import this one for the types above
        from authoring.workbench.gui.viewer import Viewer

        self.viewer = Viewer(self)

    # ---- the project -----------------------------------------------------------------------------
    @property
    def project(self) -> Project:
        return self.session.project

    def set(self, **changes: object) -> None:
        self.state = replace(self.state, **changes)  # type: ignore[arg-type]

    def say(self, text: str, *, error: bool = False) -> None:
        self.set(status=text, error=error)
        (logger.warning if error else logger.info)("%s", text)

    def commit(self, label: str, change: Callable[[Project], Project]) -> bool:
        """Apply an action to the project and save it; an AuthoringError is shown, not raised."""
        try:
            project = change(self.project)
        except AuthoringError as exc:
            self.say(f"{label}: {exc}", error=True)
            return False
        changed = self.session.commit(project)
        self.say(label if changed else f"{label}: nothing changed")
        self.after_change()
        return changed

    def after_change(self) -> None:
        """The project changed (commit, undo, redo): refresh what depends on it."""
        try:
            self.model = posing.model_of(self.project, self.session.path)
        except AuthoringError as exc:
            self.say(str(exc), error=True)
        self.viewer.project_changed()
        self.pose_dirty = True

    def undo(self) -> None:
        if self.session.undo():
            self.say("undone")
            self.after_change()
            self.load_pose()

    def redo(self) -> None:
        if self.session.redo():
            self.say("redone")
            self.after_change()
            self.load_pose()

    def go_to(self, frame: int) -> None:
        frame = int(min(max(frame, 0), self.frame_count - 1))
        if frame != self.state.frame:
            self.set(frame=frame, pending=None)
            self.load_pose()

    def load_pose(self) -> None:
        """The pose being edited becomes the animation's pose at the frame shown."""
        try:
            self.pose = posing.pose_at(self.project, self.model, self.state.frame)
        except AuthoringError as exc:
            self.say(str(exc), error=True)
        self.goals = {}
        self.pose_dirty = True

    # ---- what scripts see -------------------------------------------------------------------------
    def image_to_window(self, eye: str, uv: tuple[float, float]) -> tuple[float, float]:
        panel = self.layout.panels[eye]
        view = self.state.views[EYES.index(eye)]
        x, y = view.to_window(panel, self.image_size, uv)[0]
        return float(x), float(y)

    def item_rect(self, label: str) -> tuple[float, float, float, float]:
        if label not in self.layout.items:
            raise KeyError(f"no widget {label!r} in the last frame (widgets: {', '.join(sorted(self.layout.items))})")
        return self.layout.items[label]

    def idle(self) -> bool:
        """The frame shown is decoded and drawn, and no render runs: a script may go on."""
        return (
            self.cache.ready(self.state.frame) and not self.viewer.waiting and all(j.done for j in self.jobs.values())
        )

    def screenshot(self, name: str) -> None:
        self._shot = name

    # ---- the loop ---------------------------------------------------------------------------------
    def _events(self) -> list[Event]:
        events = self.window.poll()
        if self.script is not None:
            events += self.script.events(self)
        return events

    def run(self) -> int:
        """Run until the window is closed (or the script has closed it); saves and releases on the way out."""
        io = imgui.get_io()
        try:
            while not self._closing:
                self.mouse_before = self.mouse
                for event in self._events():
                    if isinstance(event, CloseRequest):
                        self._closing = True
                    elif isinstance(event, MouseMove):
                        self.mouse = (float(event.x), float(event.y))
                    feed(io, event)
                if self._closing:
                    break
                now = time.monotonic()
                io.delta_time = SCRIPT_DT_S if self.script is not None else max(now - self._clock, 1e-4)
                self._clock = now
                width, height = self.window.size
                io.display_size = imgui.ImVec2(float(width), float(height))
                self.layout.items.clear()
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
            self.say(f"screenshot {name}: no --screenshot-dir folder given", error=True)
            return
        self.screenshots.mkdir(parents=True, exist_ok=True)
        picture = self.window.read_back()
        bgr = cv2.cvtColor(picture, cv2.COLOR_RGB2BGR)
        if not cv2.imwrite(str(self.screenshots / name), bgr, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
            self.say(f"screenshot {name}: OpenCV could not write it", error=True)

    def close(self) -> None:
        """Save, stop the decoder and the renders, release GL objects and the window (idempotent)."""
        try:
            self.session.close()
        finally:
            for job in self.jobs.values():
                job.wait(60.0)
            self.cache.close()
            if self.six_dof is not None:
                self.six_dof.close()
            self.viewer.release()
            self.pose_view.release()
            self.renderer.release()
            if imgui.get_current_context() is not None:
                imgui.destroy_context()
            self.window.close()
