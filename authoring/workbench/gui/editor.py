"""The project being edited in the workbench: what the window shows of it, and every change to it.

All a person does to the project goes through `Editor.commit(label, change)`: `change` is an action of
`authoring.workbench.actions` / `.posing`, the session saves the result atomically and keeps it for
undo; an action's `AuthoringError` is shown in the status line, never raised. What is not the project
(mode, frame, zoom, the pose being edited) is a frozen `ViewState`, replaced as it changes. The view
code (`viewer`, `panels`, `timeline`) reads and changes an `Editor`; the window loop (`app`) owns one.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from authoring.errors import AuthoringError
from authoring.geometry.calibration import CalibrationOptions
from authoring.model.model import Model, Pose
from authoring.project import Project
from authoring.tracking.features import Trajectory
from authoring.tracking.marks import EYES, Eye
from authoring.workbench import actions, posing
from authoring.workbench.curve_view import CurveDrag, CurveFrame, CurveSpan
from authoring.workbench.fit_action import DEFAULT_NEIGHBOURS
from authoring.workbench.frames import FrameCache, Pair
from authoring.workbench.gui.pose_render import Job
from authoring.workbench.history import Session
from authoring.workbench.playback import Playback
from authoring.workbench.spacemouse import SixDofDevice
from authoring.workbench.stereo import StereoView
from authoring.workbench.target import CalibrationObject
from authoring.workbench.views import ImageView, Rect

__all__ = ["FIT_JOBS", "MODES", "CurveSettings", "Editor", "Layout", "Mode", "ViewState"]

logger = logging.getLogger(__name__)

Mode = Literal["calibration", "features", "pose"]
MODES: tuple[Mode, ...] = ("calibration", "features", "pose")
FIT_JOBS = ("fit", "refit")  # the names of the hand fit's jobs in `Editor.jobs` (`gui.fitting`)


@dataclass(frozen=True, slots=True, kw_only=True)
class CurveSettings:
    """The curve view: whether it is shown (in place of the eye views), what it shows (`span`: zoomed
    or panned; None: fitting the curves) and what its fields hold."""

    shown: bool = False
    span: CurveSpan | None = None
    handle_parameter: Literal["tension", "continuity", "bias"] = "tension"  # what a handle's drag sets
    value_offset: float = 5.0  # in the unit of the curve shown: degrees, or millimetres for a root axis
    value_scale: float = 2.0
    warp_curve: str = "0:0,0.2:0.04,0.4:0.2"  # NEW_S:OLD_S,... (authoring warp time --curve)
    warp_linear: bool = False
    motion_dofs: str = ""  # DOF names, commas between; empty: the track shown
    motion_offsets: str = "0:0,0.1:0.2,0.2:0"  # TIME_S:OFFSET_RAD,... (authoring warp motion --offset)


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
    calibration: CalibrationOptions = CalibrationOptions()  # how Calibrate left / right fit
    propagate_frames: int = 5
    move_to: int = 0
    warp_scale: float = 1.5
    retarget_model: str = "hand-left"
    live_ik: bool = True
    catalog: str = "stimuli"
    stimulus_id: str = "workbench-render"
    stereo: StereoView = "eyes"  # the eye views: each eye, or both as a red-cyan anaglyph
    selected: tuple[int, ...] = ()  # frames of the keys selected on the timeline's track
    key_scale: float = 2.0
    fit_from: int = 0  # the hand fit's frames (fit_to -1: the last frame), plate ("": the project's), k
    fit_to: int = -1
    fit_plate: str = ""
    refit_k: int = DEFAULT_NEIGHBOURS
    confirm_export: bool = False  # the export asks before replacing a stimulus the catalog lists
    browsing: Literal["movie", "model", "object"] | None = None  # the file browser open, for this kind
    browse_path: str = ""
    curves: CurveSettings = CurveSettings()  # the curve view (`gui.curves`): shown, and its fields
    status: str = ""
    error: bool = False


@dataclass(slots=True)
class Layout:
    """Where the last frame drew the eye images (for mouse handling and scripts), its widgets and
    the labels over each eye view (text and box, window pixels; `authoring.workbench.labels`)."""

    panels: dict[str, Rect] = field(default_factory=dict)
    items: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    labels: dict[str, list[tuple[str, tuple[float, float, float, float]]]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """What a screenshot's NAME.layout.json holds: the panels, widgets and labels of its frame."""
        return {
            "panels": {name: [r.x, r.y, r.x + r.w, r.y + r.h] for name, r in self.panels.items()},
            "widgets": {label: list(box) for label, box in sorted(self.items.items())},
            "labels": {view: [{"text": text, "box": list(box)} for text, box in boxes] for view, boxes in self.labels.items()},
        }  # fmt: skip


class Editor:
    """One project, its decoded movie and the view of it (see the module docstring). `scripted`: a
    script drives the window, so playing steps one frame a window frame rather than at the movie's fps."""

    def __init__(
        self, session: Session, cache: FrameCache, *, target: CalibrationObject | None = None,
        six_dof: SixDofDevice | None = None, scripted: bool = False,
    ) -> None:  # fmt: skip
        self.session, self.cache, self.target, self.six_dof, self.scripted = session, cache, target, six_dof, scripted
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
        self.playback: Playback | None = None  # the run of playing under way
        self.box_from: float | None = None  # where a box-select on the key strip started (window x)
        self.curve_frame: CurveFrame | None = None  # where the curve view drew its curve last frame
        self.curve_drag: CurveDrag | None = None  # a drag under way in the curve view
        self.curve_pan: tuple[tuple[float, float], CurveFrame] | None = None  # a middle drag: where, and from what view
        self.trajectories: dict[str, Trajectory | str] = {}
        self._update_trajectories()
        self._source = session.project.source  # what the decoder shows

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
        self._sync_movie()
        self._update_trajectories()
        self.pose_dirty = True

    def _sync_movie(self) -> None:
        """A changed source movie (opened, or its change undone) is decoded from now on."""
        if self.project.source == self._source:
            return
        try:
            movie = actions.open_source(self.project, self.session.path)
        except AuthoringError as exc:
            self.say(f"source movie: {exc}", error=True)
            return
        old, self._source = self.cache, self.project.source
        self.cache = FrameCache(movie, budget_bytes=old.budget_bytes)
        old.close()
        self.frame_count, self.image_size = self.cache.frame_count, movie.info.eye_size
        self.set(frame=min(self.state.frame, self.frame_count - 1), pending=None)
        self.cache.show(self.state.frame)
        self.preview = None

    def _update_trajectories(self) -> None:
        self.trajectories = actions.trajectories(self.project, np.arange(self.frame_count, dtype=float))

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

    # ---- where the last frame drew things (for scripts) -------------------------------------------
    def image_to_window(self, eye: str, uv: tuple[float, float]) -> tuple[float, float]:
        panel = self.layout.panels[eye]
        view = self.state.views[EYES.index(eye)]
        x, y = view.to_window(panel, self.image_size, uv)[0]
        return float(x), float(y)

    def curve_to_window(self, frame: float, value: float) -> tuple[float, float]:
        """Where the curve view drew (frame, value in the unit it shows: degrees, millimetres)."""
        if self.curve_frame is None:
            raise KeyError("the curve view was not drawn in the last frame (show it: Curves, and a keyed track)")
        x, y = self.curve_frame.to_window([frame], [value / self.curve_frame.unit.per_stored])[0]
        return float(x), float(y)

    def item_rect(self, label: str) -> tuple[float, float, float, float]:
        if label not in self.layout.items:
            raise KeyError(f"no widget {label!r} in the last frame (widgets: {', '.join(sorted(self.layout.items))})")
        return self.layout.items[label]

    def close(self) -> None:
        """Save, stop the fits (at their next frame boundary: what they fitted is dropped) and the
        renders (before their next pair: nothing written), wait for them, and stop the decoder and
        the 6-DOF device (idempotent)."""
        try:
            self.session.close()
        finally:
            for name, job in self.jobs.items():
                if name in FIT_JOBS and not job.done:
                    logger.info("closing: the %s stops at its next frame boundary; what it fitted is dropped", name)
                elif not job.done:
                    logger.info("closing: the %s stops before its next pair; nothing of it is kept", name)
                job.stop()
            for name, job in self.jobs.items():
                if not job.wait(60.0):
                    logger.warning("closing: the %s still runs after 60 s; left to end alone, its result dropped", name)
            self.cache.close()
            if self.six_dof is not None:
                self.six_dof.close()
