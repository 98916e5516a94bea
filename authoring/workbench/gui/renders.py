"""The timeline's render row: a preview of the frame shown, and the export of the animation to a catalog.

"Render preview" and "Export to catalog" write the project's render scene beside the project
(`<project>.scene/`, `authoring.workbench.scene`) and run the renderer on it in a thread, as
`authoring render SCENE.toml --preview` / `--catalog DIR --id ID` do. An export to an id the catalog
lists already asks first: *Replace* renders over it (`--overwrite`), *Cancel* leaves it as it is.

*Stop render* stops the render running before its next pair (`Job.stop`, which the render asks
between pairs: `authoring.render.pipeline`); closing the window does the same. A stopped export
writes nothing into the catalog (what it staged is removed; a stimulus it was replacing stays); a
stopped preview (one pair) shows nothing new. The status line says how many pairs were drawn of how
many, and that the render was stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from imgui_bundle import imgui

from authoring.errors import AuthoringError, RenderStopped
from authoring.render.job import prepare
from authoring.render.pipeline import open_background, render_frames, render_stimulus
from authoring.render.scene import load_scene
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.pose_render import Job, Progress, ShouldStop
from authoring.workbench.gui.widgets import button
from authoring.workbench.scene import write_scene
from protocol.errors import ProtocolError
from protocol.stimulus import catalog_path, read_catalog

__all__ = ["draw", "scene_folder"]

RENDER_JOBS = ("preview", "export")  # the jobs this row starts and finishes in `Editor.jobs`


def scene_folder(editor: Editor) -> Path:
    return editor.session.path.with_name(editor.session.path.stem + ".scene")


def _scene(editor: Editor) -> Path | None:
    """The project's render scene, written beside it (None, and the reason shown, where it cannot be)."""
    try:
        return write_scene(editor.project, editor.session.path, scene_folder(editor))
    except AuthoringError as exc:
        editor.say(f"render: {exc}", error=True)
        return None


def _preview(scene: Path, frame: int) -> Callable[[Progress, ShouldStop], Any]:
    """The work of `authoring render SCENE --preview`: frame `frame` over its movie frame (or, stopped
    before its pair was drawn, the `RenderStopped`)."""

    def work(progress: Progress, should_stop: ShouldStop) -> Any:
        job = prepare(load_scene(scene))
        stop = min(frame + 1, job.frame_count)
        pairs = render_frames(job, frame, stop, background=open_background(job, None), should_stop=should_stop)
        try:
            pair = next(pairs)
        except RenderStopped as exc:
            return exc
        finally:
            pairs.close()
        progress(1, 1)
        return pair

    return work


def _export(scene: Path, catalog: Path, stimulus_id: str, overwrite: bool) -> Callable[[Progress, ShouldStop], Any]:
    """The work of `authoring render SCENE --catalog DIR --id ID [--overwrite]`: its summary (or, stopped,
    the `RenderStopped`: nothing written)."""

    def work(progress: Progress, should_stop: ShouldStop) -> Any:
        job = prepare(load_scene(scene))
        try:
            result = render_stimulus(job, catalog=catalog, stimulus_id=stimulus_id, overwrite=overwrite,
                                     progress=progress, should_stop=should_stop)  # fmt: skip
        except RenderStopped as exc:
            return exc
        return result.summary()

    return work


def _listed(catalog: Path, stimulus_id: str) -> bool:
    """Whether the catalog lists `stimulus_id` already (an unreadable catalog: the export says why)."""
    if not catalog_path(catalog).exists():
        return False
    try:
        return stimulus_id in read_catalog(catalog, check_files=False).ids
    except ProtocolError:
        return False


def _start_export(editor: Editor, catalog: Path, overwrite: bool) -> None:
    if (scene := _scene(editor)) is not None:
        editor.jobs["export"] = Job("export", _export(scene, catalog, editor.state.stimulus_id, overwrite),
                                    held=editor.scripted)  # fmt: skip


def draw(editor: Editor) -> None:
    items, state = editor.layout.items, editor.state
    busy = any(not job.done for job in editor.jobs.values())
    if button(items, "Render preview", enabled=not busy) and (scene := _scene(editor)) is not None:
        editor.jobs["preview"] = Job("preview", _preview(scene, state.frame), held=editor.scripted)
    imgui.same_line()
    if button(items, "Close preview", enabled=editor.preview is not None):
        editor.preview = None
    imgui.same_line()
    imgui.set_next_item_width(180)
    changed, catalog = imgui.input_text("catalog", state.catalog)
    if changed:
        editor.set(catalog=catalog)
    imgui.same_line()
    imgui.set_next_item_width(180)
    changed, stimulus = imgui.input_text("id", state.stimulus_id)
    if changed:
        editor.set(stimulus_id=stimulus)
    imgui.same_line()
    folder = Path(state.catalog) if Path(state.catalog).is_absolute() else editor.session.path.parent / state.catalog
    if button(items, "Export to catalog", enabled=not busy and not state.confirm_export):
        if _listed(folder, state.stimulus_id):
            editor.set(confirm_export=True)
            editor.say(f"catalog {state.catalog} lists {state.stimulus_id!r} already: replace it?")
        else:
            _start_export(editor, folder, overwrite=False)
    if state.confirm_export:
        imgui.text_colored(imgui.ImVec4(1.0, 0.7, 0.3, 1.0), f"replace {state.stimulus_id!r} in {state.catalog}?")
        imgui.same_line()
        if button(items, "Replace"):
            editor.set(confirm_export=False)
            _start_export(editor, folder, overwrite=True)
        imgui.same_line()
        if button(items, "Cancel"):
            editor.set(confirm_export=False)
            editor.say(f"export cancelled: {state.stimulus_id!r} in {state.catalog} left as it was")
    running = [job for name, job in editor.jobs.items() if name in RENDER_JOBS and not job.done]
    imgui.same_line()
    if button(items, "Stop render", enabled=any(not job.stopping for job in running)):
        for job in running:
            job.stop()
        editor.say("stopping the render before its next pair")
    for name, job in [(n, j) for n, j in editor.jobs.items() if n in RENDER_JOBS]:
        if not job.done:
            done, total = job.progress
            imgui.text(f"{name}: running {done}/{total}{' (stopping)' if job.stopping else ''}")
        elif job.error is not None:
            editor.say(f"{name}: {job.error}", error=True)
            del editor.jobs[name]
        elif isinstance(job.result, RenderStopped):
            stopped = job.result
            kept = "nothing shown" if name == "preview" else f"nothing written to {state.catalog}"
            editor.say(f"{name} stopped: {stopped.drawn} of {stopped.total} pairs drawn; {kept}")
            del editor.jobs[name]
        else:
            if name == "preview":
                editor.preview = job.result
                editor.say(f"preview of frame {state.frame} rendered (shown in the eye views until closed)")
            else:
                editor.say(f"exported {job.result}")
            del editor.jobs[name]
