"""The timeline: frame scrubbing and stepping, play, keys per track, warp, retarget (and, from
`renders`, the render preview and the export to a catalog).

Keys are set from the pose being edited (`posing.set_key`: every DOF and the root), deleted and
moved per track or all together (`posing.delete_key`, `posing.move_key`); the strip shows the
chosen track's keys as ticks on the movie's frames.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from imgui_bundle import imgui

from authoring.model.library import BUILTIN_MODELS
from authoring.workbench import posing
from authoring.workbench.animation_section import ROOT, key_times, section_of
from authoring.workbench.gui import renders
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.widgets import button, colour, record

__all__ = ["advance", "draw", "toggle_play"]

Progress = Callable[[int, int], None]


def toggle_play(editor: Editor) -> None:
    editor.set(playing=not editor.state.playing)
    editor.play_from = (time.monotonic(), editor.state.frame)


def advance(editor: Editor) -> None:
    """While playing: on to the next frame once it is decoded (scripted: one a frame; else at the fps)."""
    if not editor.state.playing:
        return
    if editor.state.frame >= editor.frame_count - 1:
        editor.set(playing=False)
        return
    if editor.scripted:
        target = editor.state.frame + 1
    else:
        started, first = editor.play_from
        target = first + int((time.monotonic() - started) * float(editor.cache.movie.info.fps))
    if target > editor.state.frame and editor.cache.ready(min(target, editor.frame_count - 1)):
        editor.go_to(target)


def _transport(editor: Editor) -> None:
    items, state = editor.layout.items, editor.state
    for label, frame in (("|<", 0), ("<", state.frame - 1)):
        if button(items, label):
            editor.go_to(frame)
        imgui.same_line()
    if button(items, "Pause" if state.playing else "Play"):
        toggle_play(editor)
    imgui.same_line()
    for label, frame in ((">", state.frame + 1), (">|", editor.frame_count - 1)):
        if button(items, label):
            editor.go_to(frame)
        imgui.same_line()
    fps = float(editor.cache.movie.info.fps)
    imgui.text(f"t = {state.frame / fps:.3f} s")
    imgui.same_line()
    imgui.set_next_item_width(-1)
    changed, frame = imgui.slider_int("##frame", state.frame, 0, editor.frame_count - 1)
    record(items, "frame slider")
    if changed:
        editor.go_to(frame)


def _strip(editor: Editor) -> None:
    section = section_of(editor.project)
    times = key_times(section.animation)
    tracks = ["all", ROOT, *[n for n in times if n != ROOT]]
    current = tracks.index(editor.state.track) if editor.state.track in tracks else 0
    imgui.set_next_item_width(200)
    changed, k = imgui.combo("track", current, tracks)
    if changed:
        editor.set(track=tracks[k])
    shown = (
        sorted({t for ts in times.values() for t in ts})
        if editor.state.track == "all"
        else list(times.get(editor.state.track, ()))
    )
    fps = float(editor.cache.movie.info.fps)
    imgui.same_line()
    low, avail = imgui.get_cursor_screen_pos(), imgui.get_content_region_avail()
    width, height = avail.x, imgui.get_frame_height()
    draw = imgui.get_window_draw_list()
    draw.add_rect_filled((low.x, low.y), (low.x + width, low.y + height), colour((0.12, 0.12, 0.15, 1.0)))
    span = max(editor.frame_count - 1, 1)
    for t in shown:
        x = low.x + width * min(t * fps / span, 1.0)
        draw.add_rect_filled((x - 2, low.y + 2), (x + 2, low.y + height - 2), colour((1.0, 0.85, 0.2, 1.0)))
    x = low.x + width * editor.state.frame / span
    draw.add_line((x, low.y), (x, low.y + height), colour((0.3, 0.9, 1.0, 1.0)), 2.0)
    imgui.invisible_button("##keys", (max(width, 1.0), height))
    record(editor.layout.items, "key strip")
    if imgui.is_item_active() and width > 0:  # a click or drag on the strip goes to that frame (and its key)
        editor.go_to(round((editor.mouse[0] - low.x) / width * span))


def _keys(editor: Editor) -> None:
    items, state = editor.layout.items, editor.state
    frame, dof = state.frame, None if state.track == "all" else state.track
    keyed = any(
        abs(t * float(editor.cache.movie.info.fps) - frame) < 1e-3
        for ts in key_times(section_of(editor.project).animation).values()
        for t in ts
    )
    if button(items, "Set key"):
        editor.commit(f"key at frame {frame}", lambda p: posing.set_key(p, editor.model, frame, editor.pose))
    imgui.same_line()
    if button(items, "Delete key", enabled=keyed):
        editor.commit(f"deleted the key at frame {frame}", lambda p: posing.delete_key(p, frame, dof))
    imgui.same_line()
    imgui.set_next_item_width(110)
    changed, to = imgui.input_int("##move_to", state.move_to)
    record(items, "move to")
    if changed:
        editor.set(move_to=max(0, to))
    imgui.same_line()
    if button(items, "Move key to", enabled=keyed):
        editor.commit(
            f"moved the key at frame {frame} to {state.move_to}",
            lambda p: posing.move_key(p, frame, state.move_to, dof),
        )
    imgui.same_line()
    imgui.set_next_item_width(90)
    changed, scale = imgui.input_float("##warp", state.warp_scale, 0.0, 0.0, "%.2f")
    if changed:
        editor.set(warp_scale=scale)
    imgui.same_line()
    if button(items, "Time warp x", enabled=section_of(editor.project).animation is not None):
        editor.commit(f"time warp x{state.warp_scale:g}", lambda p: posing.warp_keys(p, state.warp_scale)[0])
    imgui.same_line()
    models = list(BUILTIN_MODELS)
    imgui.set_next_item_width(120)
    changed, k = imgui.combo(
        "##retarget", models.index(state.retarget_model) if state.retarget_model in models else 0, models
    )
    if changed:
        editor.set(retarget_model=models[k])
    imgui.same_line()
    if button(items, "Retarget", enabled=section_of(editor.project).animation is not None):
        rename = ("r_", "l_") if state.retarget_model == "hand-left" else None
        editor.commit(f"retargeted to {state.retarget_model}", lambda p: posing.retarget_keys(
            p, state.retarget_model, editor.session.path, rename_prefix=rename)[0])  # fmt: skip


def draw(editor: Editor) -> None:
    _transport(editor)
    _strip(editor)
    _keys(editor)
    renders.draw(editor)
