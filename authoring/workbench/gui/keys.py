"""The timeline's keys: the strip of a track's keys, selecting them, keying, and a track's interpolation.

The strip shows the chosen track's keys (all tracks, the root, or any DOF of the model) as ticks on
the movie's frames; the root's curves (`root x`, `root y`, `root z`, `root orientation`, drawn in the
curve view) are the root's track here: their keys are the root's keys. A click on a tick selects that key (shift: adds it, or takes it out) without
going to its frame; a click elsewhere goes to the frame under it and clears the selection; a shift-drag off the
ticks selects the keys under the box it draws. *Delete key* and *Move key to* act on the selected
keys (moved together, the first to the frame given), or on the key at the frame shown when none is
selected; *Scale keys x* spreads the selected keys that many times as far from the first of them. *Set key* keys every DOF and the root from the
pose being edited (`posing.set_key`); *Key track* keys the chosen track alone (`posing.key_channel`,
`authoring keyframes key --dof`). For a DOF track, its interpolation and its Kochanek-Bartels
tension, continuity and bias for every key (`posing.interpolate`, `authoring keyframes interpolate`)
are set in the row under it (a parameter whose keys differ shows their mean; the curve view sets
them per key); every edit is one undo step.
"""

from __future__ import annotations

from functools import reduce

import numpy as np
from imgui_bundle import imgui
from numpy.typing import NDArray

from authoring.animation.interpolate import INTERPOLATIONS
from authoring.animation.tracks import TCB
from authoring.project import Project
from authoring.workbench import posing
from authoring.workbench.animation_section import ROOT, key_times, section_of
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.widgets import button, choose, colour, record, strip_area
from authoring.workbench.root_curves import ROOT_CURVES, owner

__all__ = ["interpolation", "row", "strip"]

TICK_PICK_PX = 5.0


def _frames(editor: Editor) -> list[int]:
    """The frames where the chosen track (or any, for "all") has a key."""
    times, track = key_times(section_of(editor.project).animation), owner(editor.state.track)
    shown = times.get(track, ()) if track != "all" else [t for ts in times.values() for t in ts]
    fps = float(editor.cache.movie.info.fps)
    return sorted({round(t * fps) for t in shown})


def strip(editor: Editor) -> None:
    items, state = editor.layout.items, editor.state
    tracks = ["all", ROOT, *ROOT_CURVES, *editor.model.dofs.names]
    imgui.set_next_item_width(200)
    k = choose(items, "track", tracks, tracks.index(state.track) if state.track in tracks else 0)
    if k is not None:
        editor.set(track=tracks[k], selected=())
    imgui.same_line()
    low, width, height, draw = strip_area((0.12, 0.12, 0.15, 1.0))
    span = max(editor.frame_count - 1, 1)
    frames = _frames(editor)
    ticks = {f: low.x + width * min(f / span, 1.0) for f in frames}
    for f, x in ticks.items():
        rgba = (1.0, 0.3, 0.3, 1.0) if f in state.selected else (1.0, 0.85, 0.2, 1.0)
        draw.add_rect_filled((x - 2, low.y + 2), (x + 2, low.y + height - 2), colour(rgba))
    x = low.x + width * state.frame / span
    draw.add_line((x, low.y), (x, low.y + height), colour((0.3, 0.9, 1.0, 1.0)), 2.0)
    imgui.invisible_button("##keys", (max(width, 1.0), height))
    record(items, "key strip")
    for f, tx in ticks.items():  # where each key's tick can be clicked, inside the strip, for scripts ("key 12")
        items[f"key {f}"] = (
            max(tx - TICK_PICK_PX, low.x),
            low.y,
            min(tx + TICK_PICK_PX, low.x + width - 1),
            low.y + height,
        )
    if width <= 0:
        return
    mouse_x, shift = editor.mouse[0], imgui.get_io().key_shift
    if imgui.is_item_clicked(0):
        near = [f for f, tx in ticks.items() if abs(tx - mouse_x) <= TICK_PICK_PX]
        if near:
            hit = min(near, key=lambda f: abs(ticks[f] - mouse_x))
            editor.set(selected=tuple(sorted(set(state.selected) ^ {hit})) if shift else (hit,))
            return
        editor.box_from = mouse_x if shift else None  # shift-drag off the ticks: a box over keys
        editor.set(selected=())
    if editor.box_from is not None:
        lo, hi = sorted((editor.box_from, mouse_x))
        draw.add_rect((lo, low.y), (hi, low.y + height), colour((1.0, 1.0, 1.0, 0.8)))
        if not imgui.is_item_active():  # released: the keys whose ticks the box covers
            editor.set(selected=tuple(f for f, tx in ticks.items() if lo - TICK_PICK_PX <= tx <= hi + TICK_PICK_PX))
            editor.box_from = None
    elif imgui.is_item_active() and not editor.state.selected:  # a click or drag off the ticks scrubs
        editor.go_to(round((mouse_x - low.x) / width * span))


def row(editor: Editor) -> None:
    items, state = editor.layout.items, editor.state
    dof = None if state.track == "all" else owner(state.track)  # a root curve's keys are the root's
    at = list(state.selected) or [f for f in _frames(editor) if f == state.frame]
    if button(items, "Set key"):
        editor.commit(
            f"key at frame {state.frame}", lambda p: posing.set_key(p, editor.model, state.frame, editor.pose)
        )
    imgui.same_line()
    if button(items, "Key track", enabled=dof is not None):
        editor.commit(f"key of {dof} at frame {state.frame}",
                      lambda p: posing.key_channel(p, editor.model, state.frame, editor.pose, dof or ROOT))  # fmt: skip
    imgui.same_line()
    if button(items, "Delete key", enabled=bool(at)):

        def delete(p: Project) -> Project:
            return reduce(lambda q, f: posing.delete_key(q, f, dof), at, p)

        if editor.commit(f"deleted the key(s) at frame(s) {at}", delete):
            editor.set(selected=())
    imgui.same_line()
    imgui.set_next_item_width(110)
    changed, to = imgui.input_int("##move_to", state.move_to)
    record(items, "move to")
    if changed:
        editor.set(move_to=max(0, to))
    imgui.same_line()
    if button(items, "Move key to", enabled=bool(at)):
        offset = state.move_to - min(at)
        moves = {f: f + offset for f in at}
        if editor.commit(f"moved the key(s) at frame(s) {at} to {list(moves.values())}",
                         lambda p: posing.move_keys(p, moves, dof)):  # fmt: skip
            editor.set(selected=tuple(moves.values()) if state.selected else ())
    imgui.same_line()
    imgui.set_next_item_width(70)
    changed, factor = imgui.input_float("##key_scale", state.key_scale, 0.0, 0.0, "%.2f")
    record(items, "key scale")
    if changed:
        editor.set(key_scale=factor)
    imgui.same_line()
    if button(items, "Scale keys x", enabled=len(state.selected) > 1):
        chosen, scale = state.selected, state.key_scale
        first = min(chosen)
        if editor.commit(f"scaled the keys at frames {list(chosen)} x{scale:g} from frame {first}",
                         lambda p: posing.scale_keys(p, chosen, scale, dof)):  # fmt: skip
            editor.set(selected=tuple(sorted(first + round((f - first) * scale) for f in chosen)))


def interpolation(editor: Editor) -> None:
    """A DOF track's interpolation and tension, continuity, bias (for the chosen keyed DOF track)."""
    anim = section_of(editor.project).animation
    dof = editor.state.track
    if anim is None or dof not in anim.dofs:
        return
    items, track = editor.layout.items, anim.dofs[dof]
    kinds = list(INTERPOLATIONS)
    imgui.text(f"{dof}:")
    imgui.same_line()
    imgui.set_next_item_width(170)
    k = choose(items, "interpolation", kinds, kinds.index(track.interpolation))
    # a parameter whose keys differ shows their mean (~); typing one sets it at every key
    values: dict[str, float | NDArray[np.float64]] = {name: getattr(track, name) for name in TCB}
    typed_ones: dict[str, float] = {}
    for name, value in values.items():
        imgui.same_line()
        imgui.set_next_item_width(80)
        shown, fmt = (value, "%.2f") if isinstance(value, float) else (float(np.mean(value)), "~%.2f")
        changed, typed = imgui.input_float(name, shown, 0.0, 0.0, fmt, imgui.InputTextFlags_.enter_returns_true)
        record(items, name)
        if changed:
            typed_ones[name] = values[name] = min(max(typed, -1.0), 1.0)
            k = kinds.index(track.interpolation) if k is None else k
    if k is not None:
        kind = kinds[k]
        said = ", ".join(f"{n[0]} {v:g}" for n, v in typed_ones.items())
        editor.commit(f"{dof}: {kind}" + (f" ({said})" if said else ""),
                      lambda p: posing.interpolate(p, dof, kind, **values))  # fmt: skip
