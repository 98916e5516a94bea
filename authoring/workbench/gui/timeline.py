"""The timeline: frame scrubbing and stepping, play, keys per track, warp, retarget, render, export.

Keys are set from the pose being edited (`posing.set_key`: every DOF and the root), deleted and
moved per track or all together (`posing.delete_key`, `posing.move_key`); the strip shows the
chosen track's keys as ticks on the movie's frames. "Render preview" and "Export to catalog" write
the project's render scene beside the project (`<project>.scene/`, `authoring.workbench.scene`) and
run the renderer on it in a thread, as `authoring render SCENE.toml --preview` / `--catalog` do.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from imgui_bundle import imgui

from authoring.errors import AuthoringError
from authoring.model.library import BUILTIN_MODELS
from authoring.render.job import prepare
from authoring.render.pipeline import open_background, render_frames, render_stimulus
from authoring.render.scene import load_scene
from authoring.workbench import posing
from authoring.workbench.animation_section import ROOT, key_times, section_of
from authoring.workbench.gui.pose_render import Job
from authoring.workbench.gui.widgets import button, colour, record
from authoring.workbench.scene import write_scene

if TYPE_CHECKING:
    from authoring.workbench.gui.app import Workbench

__all__ = ["advance", "draw", "scene_folder", "toggle_play"]

Progress = Callable[[int, int], None]


def scene_folder(app: Workbench) -> Path:
    return app.session.path.with_name(app.session.path.stem + ".scene")


def toggle_play(app: Workbench) -> None:
    app.set(playing=not app.state.playing)
    app._play_from = (time.monotonic(), app.state.frame)  # noqa: SLF001 - the loop's own clock


def advance(app: Workbench) -> None:
    """While playing: on to the next frame once it is decoded (scripted: one a frame; else at the fps)."""
    if not app.state.playing:
        return
    if app.state.frame >= app.frame_count - 1:
        app.set(playing=False)
        return
    if app.script is not None:
        target = app.state.frame + 1
    else:
        started, first = app._play_from  # noqa: SLF001
        target = first + int((time.monotonic() - started) * float(app.cache.movie.info.fps))
    if target > app.state.frame and app.cache.ready(min(target, app.frame_count - 1)):
        app.go_to(target)


def _transport(app: Workbench) -> None:
    items, state = app.layout.items, app.state
    for label, frame in (("|<", 0), ("<", state.frame - 1)):
        if button(items, label):
            app.go_to(frame)
        imgui.same_line()
    if button(items, "Pause" if state.playing else "Play"):
        toggle_play(app)
    imgui.same_line()
    for label, frame in ((">", state.frame + 1), (">|", app.frame_count - 1)):
        if button(items, label):
            app.go_to(frame)
        imgui.same_line()
    fps = float(app.cache.movie.info.fps)
    imgui.text(f"t = {state.frame / fps:.3f} s")
    imgui.same_line()
    imgui.set_next_item_width(-1)
    changed, frame = imgui.slider_int("##frame", state.frame, 0, app.frame_count - 1)
    record(items, "frame slider")
    if changed:
        app.go_to(frame)


def _strip(app: Workbench) -> None:
    section = section_of(app.project)
    times = key_times(section.animation)
    tracks = ["all", ROOT, *[n for n in times if n != ROOT]]
    current = tracks.index(app.state.track) if app.state.track in tracks else 0
    imgui.set_next_item_width(200)
    changed, k = imgui.combo("track", current, tracks)
    if changed:
        app.set(track=tracks[k])
    shown = (
        sorted({t for ts in times.values() for t in ts})
        if app.state.track == "all"
        else list(times.get(app.state.track, ()))
    )
    fps = float(app.cache.movie.info.fps)
    imgui.same_line()
    low, avail = imgui.get_cursor_screen_pos(), imgui.get_content_region_avail()
    width, height = avail.x, imgui.get_frame_height()
    draw = imgui.get_window_draw_list()
    draw.add_rect_filled((low.x, low.y), (low.x + width, low.y + height), colour((0.12, 0.12, 0.15, 1.0)))
    span = max(app.frame_count - 1, 1)
    for t in shown:
        x = low.x + width * min(t * fps / span, 1.0)
        draw.add_rect_filled((x - 2, low.y + 2), (x + 2, low.y + height - 2), colour((1.0, 0.85, 0.2, 1.0)))
    x = low.x + width * app.state.frame / span
    draw.add_line((x, low.y), (x, low.y + height), colour((0.3, 0.9, 1.0, 1.0)), 2.0)
    imgui.invisible_button("##keys", (max(width, 1.0), height))
    record(app.layout.items, "key strip")
    if imgui.is_item_active() and width > 0:  # a click or drag on the strip goes to that frame (and its key)
        app.go_to(round((app.mouse[0] - low.x) / width * span))


def _keys(app: Workbench) -> None:
    items, state = app.layout.items, app.state
    frame, dof = state.frame, None if state.track == "all" else state.track
    keyed = any(
        abs(t * float(app.cache.movie.info.fps) - frame) < 1e-3
        for ts in key_times(section_of(app.project).animation).values()
        for t in ts
    )
    if button(items, "Set key"):
        app.commit(f"key at frame {frame}", lambda p: posing.set_key(p, app.model, frame, app.pose))
    imgui.same_line()
    if button(items, "Delete key", enabled=keyed):
        app.commit(f"deleted the key at frame {frame}", lambda p: posing.delete_key(p, frame, dof))
    imgui.same_line()
    imgui.set_next_item_width(110)
    changed, to = imgui.input_int("##move_to", state.move_to)
    record(items, "move to")
    if changed:
        app.set(move_to=max(0, to))
    imgui.same_line()
    if button(items, "Move key to", enabled=keyed):
        app.commit(
            f"moved the key at frame {frame} to {state.move_to}",
            lambda p: posing.move_key(p, frame, state.move_to, dof),
        )
    imgui.same_line()
    imgui.set_next_item_width(90)
    changed, scale = imgui.input_float("##warp", state.warp_scale, 0.0, 0.0, "%.2f")
    if changed:
        app.set(warp_scale=scale)
    imgui.same_line()
    if button(items, "Time warp x", enabled=section_of(app.project).animation is not None):
        app.commit(f"time warp x{state.warp_scale:g}", lambda p: posing.warp_keys(p, state.warp_scale)[0])
    imgui.same_line()
    models = list(BUILTIN_MODELS)
    imgui.set_next_item_width(120)
    changed, k = imgui.combo(
        "##retarget", models.index(state.retarget_model) if state.retarget_model in models else 0, models
    )
    if changed:
        app.set(retarget_model=models[k])
    imgui.same_line()
    if button(items, "Retarget", enabled=section_of(app.project).animation is not None):
        rename = ("r_", "l_") if state.retarget_model == "hand-left" else None
        app.commit(f"retargeted to {state.retarget_model}", lambda p: posing.retarget_keys(
            p, state.retarget_model, app.session.path, rename_prefix=rename)[0])  # fmt: skip


def _scene(app: Workbench) -> Path | None:
    """The project's render scene, written beside it (None, and the reason shown, where it cannot be)."""
    try:
        return write_scene(app.project, app.session.path, scene_folder(app))
    except AuthoringError as exc:
        app.say(f"render: {exc}", error=True)
        return None


def _preview(scene: Path, frame: int) -> Callable[[Progress], Any]:
    """The work of `authoring render SCENE --preview`: frame `frame` over its movie frame."""

    def work(progress: Progress) -> Any:
        job = prepare(load_scene(scene))
        pairs = render_frames(job, frame, min(frame + 1, job.frame_count), background=open_background(job, None))
        try:
            return next(pairs)
        finally:
            pairs.close()

    return work


def _export(scene: Path, catalog: Path, stimulus_id: str) -> Callable[[Progress], Any]:
    """The work of `authoring render SCENE --catalog DIR --id ID --overwrite`."""

    def work(progress: Progress) -> Any:
        job = prepare(load_scene(scene))
        return render_stimulus(
            job, catalog=catalog, stimulus_id=stimulus_id, overwrite=True, progress=progress
        ).summary()

    return work


def _render(app: Workbench) -> None:
    items, state = app.layout.items, app.state
    busy = any(not job.done for job in app.jobs.values())
    if button(items, "Render preview", enabled=not busy) and (scene := _scene(app)) is not None:
        app.jobs["preview"] = Job("preview", _preview(scene, state.frame))
    imgui.same_line()
    if button(items, "Close preview", enabled=app.preview is not None):
        app.preview = None
    imgui.same_line()
    imgui.set_next_item_width(180)
    changed, catalog = imgui.input_text("catalog", state.catalog)
    if changed:
        app.set(catalog=catalog)
    imgui.same_line()
    imgui.set_next_item_width(180)
    changed, stimulus = imgui.input_text("id", state.stimulus_id)
    if changed:
        app.set(stimulus_id=stimulus)
    imgui.same_line()
    if button(items, "Export to catalog", enabled=not busy) and (scene := _scene(app)) is not None:
        folder = Path(state.catalog) if Path(state.catalog).is_absolute() else app.session.path.parent / state.catalog
        app.jobs["export"] = Job("export", _export(scene, folder, state.stimulus_id))
    for name, job in list(app.jobs.items()):
        if not job.done:
            done, total = job.progress
            imgui.text(f"{name}: running {done}/{total}")
        elif job.error is not None:
            app.say(f"{name}: {job.error}", error=True)
            del app.jobs[name]
        else:
            if name == "preview":
                app.preview = job.result
                app.say(f"preview of frame {state.frame} rendered (shown in the eye views until closed)")
            else:
                app.say(f"exported {job.result}")
            del app.jobs[name]


def draw(app: Workbench) -> None:
    _transport(app)
    _strip(app)
    _keys(app)
    _render(app)
