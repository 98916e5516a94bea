"""The timeline: frame scrubbing and stepping, play, warp, retarget (the keys' strip, row and
interpolation from `keys`; the hand fit's residual strip from `fitting`; the render preview and the
export to a catalog from `renders`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from imgui_bundle import imgui

from authoring.model.library import BUILTIN_MODELS
from authoring.workbench import posing
from authoring.workbench.animation_section import section_of
from authoring.workbench.gui import fitting, keys, renders
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.widgets import button, record
from authoring.workbench.playback import Playback

__all__ = ["advance", "draw", "toggle_play"]

Progress = Callable[[int, int], None]


def toggle_play(editor: Editor) -> None:
    if editor.state.playing:
        _stop(editor)
        return
    editor.set(playing=True)
    editor.playback = Playback(started_s=time.monotonic(), first=editor.state.frame,
                               fps=float(editor.cache.movie.info.fps))  # fmt: skip
    editor.playback.show(editor.state.frame)


def _stop(editor: Editor) -> None:
    editor.set(playing=False)
    if editor.playback is not None:
        editor.say(editor.playback.report())
        editor.playback = None


def advance(editor: Editor) -> None:
    """While playing: on to the frame due by the clock at the movie's rate once it is decoded (the
    frames passed over are reported when playing stops); scripted: one frame a window frame."""
    playback = editor.playback
    if not editor.state.playing or playback is None:
        return
    if editor.state.frame >= editor.frame_count - 1:
        _stop(editor)
        return
    due = editor.state.frame + 1 if editor.scripted else playback.due(time.monotonic())
    target = min(due, editor.frame_count - 1)
    if target > editor.state.frame and editor.cache.ready(target):
        editor.go_to(target)
        playback.show(target)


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


def _variants(editor: Editor) -> None:
    items, state = editor.layout.items, editor.state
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
    keys.strip(editor)
    fitting.strip(editor)
    keys.row(editor)
    imgui.same_line()
    _variants(editor)
    keys.interpolation(editor)
    renders.draw(editor)
