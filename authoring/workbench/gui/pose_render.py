"""The model drawn over the movie in the window's own GL context, and renders run beside the GUI.

`PoseView` prepares a render job from the project (`authoring.workbench.scene.write_scene`: its
cameras, its model in a fixed pose, the movie behind) once per camera set and model, and draws any
pose with the authoring renderer (`StereoRenderer`, given the window's moderngl context): the
picture each eye shows is what `authoring render` would write for that pose and frame.

`Job` runs a whole render (`authoring render --preview` or into a catalog, through the scene the
project writes) or a hand fit in a thread, which owns its own offscreen context: the window never
waits for it. A fit's job can be stopped at a frame boundary, a render's between two pairs (`Job.stop`).
"""

from __future__ import annotations

import json
import tempfile
import threading
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray

from authoring.errors import AuthoringError
from authoring.model.model import Model, Pose
from authoring.project import Project
from authoring.render.gl import StereoRenderer
from authoring.render.job import RenderJob, prepare
from authoring.render.meshes import node_matrices
from authoring.render.scene import load_scene
from authoring.workbench.scene import write_scene

__all__ = ["Job", "PoseView"]

Frame = NDArray[np.uint8]
Progress = Callable[[int, int], None]
ShouldStop = Callable[[], bool]


class PoseView:
    """Renders poses of the project's model over movie frames through both calibrated cameras."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._key: str | None = None
        self._job: RenderJob | None = None
        self._renderer: StereoRenderer | None = None
        self._folder = tempfile.TemporaryDirectory(prefix="workbench-pose-")

    def _prepare(self, project: Project, project_path: Path, model: Model) -> RenderJob:
        key = json.dumps([project.cameras, model.name, project.source.image_size if project.source else None],
                         sort_keys=True, default=str)  # fmt: skip
        if key != self._key or self._job is None:
            self.release_renderer()
            scene = write_scene(project, project_path, self._folder.name, model=model, pose=Pose(dofs_rad=model.dofs.rest()),
                                background=False)  # fmt: skip
            job = prepare(load_scene(scene))
            # the movie frames are passed in per draw: a background the renderer lays the model over
            output = replace(job.scene.output, background_stimulus="(the frame shown)")
            self._job = replace(job, scene=replace(job.scene, output=output))
            self._renderer = StereoRenderer(self.ctx, self._job)
            self._key = key
        assert self._job is not None
        return self._job

    def draw(
        self, project: Project, project_path: Path, model: Model, pose: Pose, frames: tuple[Frame, Frame]
    ) -> tuple[Frame, Frame]:
        """Both eyes: `pose` drawn over `frames` (AuthoringError where the project cannot be drawn)."""
        job = self._prepare(project, project_path, model)
        assert self._renderer is not None
        actor = job.actors[0]
        matrices = node_matrices(actor.kinematics, pose.dofs_rad[None], pose.world_from_model()[None], actor.geometry)[
            0
        ]
        return self._renderer.render([matrices], frames)

    def release_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.release()
        self._renderer, self._job, self._key = None, None, None

    def release(self) -> None:
        self.release_renderer()
        self._folder.cleanup()


class Job:
    """`work(progress, should_stop)` run in a thread; `done`, `result` and `error` (a message) when it ends.

    `stop()` asks the work to end: `should_stop()` answers True from then on (a fit asks it before each
    frame, a render before each pair; work that never asks runs to its end). `hold(n)` makes
    `should_stop()` wait, once it has been asked `n` times, until `stop()` or `hold(None)`: a scripted
    session holds a fit at a frame boundary (a render at a pair's) so that a step can act on it
    there, whatever the machine's speed (`held`: held at the first boundary until the window's first
    `hold`)."""

    def __init__(self, name: str, work: Callable[[Progress, ShouldStop], Any], *, held: bool = False) -> None:
        self.name = name
        self.progress: tuple[int, int] = (0, 0)
        self.result: Any = None
        self.error: str | None = None
        self._done = threading.Event()
        self._gate = threading.Condition()
        self._stopping = False
        self._limit: int | None = 0 if held else None
        self._asked = 0
        self._thread = threading.Thread(target=self._run, args=(work,), name=f"workbench-{name}", daemon=True)
        self._thread.start()

    def _run(self, work: Callable[[Progress, ShouldStop], Any]) -> None:
        try:
            self.result = work(self._progress, self.should_stop)
        except AuthoringError as exc:
            self.error = str(exc)
        except Exception as exc:  # noqa: BLE001 - shown to the person; the GUI must survive a failed render
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self._done.set()

    def _progress(self, done: int, total: int) -> None:
        self.progress = (done, total)

    def should_stop(self) -> bool:
        """Whether the work is to end here (called by the work's thread; see the class docstring)."""
        with self._gate:
            while self._limit is not None and self._asked >= self._limit and not self._stopping:
                self._gate.wait()
            self._asked += 1
            return self._stopping

    def stop(self) -> None:
        with self._gate:
            self._stopping = True
            self._gate.notify_all()

    def hold(self, limit: int | None) -> None:
        with self._gate:
            self._limit = limit
            self._gate.notify_all()

    @property
    def stopping(self) -> bool:
        return self._stopping

    @property
    def done(self) -> bool:
        return self._done.is_set()

    def wait(self, timeout_s: float | None = None) -> bool:
        return self._done.wait(timeout_s)
