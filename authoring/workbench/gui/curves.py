"""The curve view (the toolbar's *Curves*, in place of the eye views): the timeline's DOF track as its
curve over the frames, its keys as points and their tangent handles, and the window's warps. With
the track "all" it draws every DOF track that moves, named, to look at (`curve_view.moving_tracks`).
With `root x`, `root y` or `root z` it edits that axis of the root's position in millimetres, as a
DOF's curve but with its handles drawn, not dragged (the root has no per-key tension, continuity or
bias); with `root orientation` it draws the root's Euler angles, to look at (`root_curves`).

A click on a key selects it (shift: adds it, or takes it out), with the timeline's selection; a drag
on a key moves the selected keys (or that key) in value and by whole frames in time; a drag on a
handle's end sets that key's tangent by its own tension, continuity or bias (*handle sets*,
`curve_edits.set_tangent`; the other keys keep theirs); a drag off the keys selects those in the box
it draws (shift: adds them). *Offset values* moves the selected keys by the degrees given, *Scale
values x* spreads them from their mean; *key tension*, *key continuity* and *key bias* set the
selected keys' own values, typed (`curve_edits.set_parameters`). *Warp by curve* and *Motion warp* warp the project's animation
(`authoring.workbench.warps`) with the points typed. Geometry and hit-testing are
`authoring.workbench.curve_view`, the edits `curve_edits`; every edit is one undo step, committed
when the drag ends. Values are shown in degrees (millimetres for a root axis: `root_curves.unit_of`).

The wheel over the view zooms in frames about the pointer (ctrl: in value), a middle drag pans, and
*Frame all* (or home, the pointer over the view) fits the curves again (`curve_view.zoom`, `.pan`).
What the view shows is the editor's view state (`CurveSettings.span`), not the project: no undo step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import replace

import numpy as np
from imgui_bundle import imgui
from numpy.typing import NDArray

from authoring.animation.tracks import RootTrack, Track
from authoring.errors import AuthoringError
from authoring.project import Project
from authoring.workbench import curve_edits
from authoring.workbench.animation_section import section_of
from authoring.workbench.curve_view import (
    DEGREES,
    CurveDrag,
    CurveFrame,
    CurveSpan,
    CurveUnit,
    handles,
    has_handles,
    key_frames,
    keys_in_box,
    moving_tracks,
    nice_step,
    pan,
    pick,
    zoom,
)
from authoring.workbench.gui import curve_panel
from authoring.workbench.gui.curve_panel import set_curves
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.widgets import colour, record
from authoring.workbench.labels import place_labels
from authoring.workbench.root_curves import (
    EULER_AXES,
    ROOT_AXES,
    ROOT_CURVES,
    ROOT_ORIENTATION,
    axis_track,
    euler_curves,
    unit_of,
)
from authoring.workbench.views import Rect

__all__ = ["draw", "hovered", "toggle"]

Edit = Callable[[Project], Project]

AXIS_W, AXIS_H = 56.0, 20.0  # the value labels' margin on the left, the frame labels' under the curve
KEY_PX = 4.0
COLOURS = {
    "back": (0.05, 0.06, 0.08, 1.0), "grid": (0.25, 0.25, 0.3, 1.0), "curve": (0.4, 0.85, 1.0, 1.0),
    "key": (1.0, 0.85, 0.2, 1.0), "selected": (1.0, 0.3, 0.3, 1.0), "handle": (0.75, 0.75, 0.8, 1.0),
    "frame": (0.3, 0.9, 1.0, 0.6), "text": (0.8, 0.8, 0.8, 1.0), "box": (1.0, 1.0, 1.0, 0.8),
}  # fmt: skip
OVERVIEW = ((0.4, 0.85, 1.0, 1.0), (1.0, 0.6, 0.3, 1.0), (0.6, 1.0, 0.5, 1.0), (0.9, 0.5, 1.0, 1.0),
            (1.0, 0.9, 0.4, 1.0), (0.5, 0.7, 1.0, 1.0))  # fmt: skip


def toggle(editor: Editor) -> None:
    editor.set(curves=replace(editor.state.curves, shown=not editor.state.curves.shown))
    editor.curve_drag = editor.curve_pan = None


def hovered(editor: Editor) -> bool:
    """Whether the pointer is over the curve view as the last frame drew it."""
    area = editor.layout.panels.get("curves")
    return editor.state.curves.shown and area is not None and area.contains(*editor.mouse)


def draw(editor: Editor) -> bool:
    """The curve view in the current window, if shown (True then: the eye views are not drawn)."""
    if not editor.state.curves.shown:
        editor.curve_frame = None
        editor.layout.panels.pop("curves", None)
        return False
    anim = section_of(editor.project).animation
    name = editor.state.track
    root = None if anim is None else anim.root
    track = None if anim is None else _track(anim.dofs, root, name)
    curve_panel.edits(editor, track)
    curve_panel.warps(editor)
    moving = {} if anim is None or track is not None or name in ROOT_CURVES else moving_tracks(anim.dofs)
    looking = name == ROOT_ORIENTATION and root is not None
    if anim is None or (track is None and not moving and not looking):
        editor.curve_frame = None
        imgui.text_wrapped("Choose a keyed track on the timeline (track: a DOF, or the root's x, y, z or "
                           "orientation) to see its curve here.")  # fmt: skip
        return True
    avail, origin = imgui.get_content_region_avail(), imgui.get_cursor_screen_pos()
    area = Rect(x=origin.x, y=origin.y, w=max(avail.x, 2 * AXIS_W), h=max(avail.y, 4 * AXIS_H))
    plot = Rect(x=area.x + AXIS_W, y=area.y + 8.0, w=area.w - AXIS_W - 8.0, h=area.h - AXIS_H - 16.0)
    editor.layout.panels["curves"] = area
    frames = max(editor.frame_count, anim.frame_count)
    imgui.invisible_button("##curves", (area.w, area.h))
    if looking and root is not None:
        _orientation(editor, area, root, anim.fps, frames, plot)
        return True
    shown = list(moving.values()) if track is None else track
    unit = unit_of(name)
    _navigate(editor, _view(editor, shown, anim.fps, frames, plot, unit))
    view = _view(editor, shown, anim.fps, frames, plot, unit)
    if track is None:  # every DOF that moves, to look at; choosing one of them edits it
        editor.curve_frame = view
        _draw(editor, area, view, _lines(view, moving), "every DOF that moves (deg) over frames")
        return True
    drag = editor.curve_drag
    frame = drag.frame if drag is not None else view
    editor.curve_frame = frame
    edited = _interact(editor, name, track, frame)
    _draw(editor, area, frame, edited, f"{name} ({unit.label}) over frames", dragged=name not in ROOT_AXES)
    return True


def _track(dofs: Mapping[str, Track], root: RootTrack | None, name: str) -> Track | None:
    """The track the curve view edits: a DOF's, or a root axis's (metres); None for another choice."""
    if name in ROOT_AXES:
        return None if root is None else axis_track(root, name)
    return dofs.get(name)


def _fitted_or_span(editor: Editor, fitted: CurveFrame) -> CurveFrame:
    """What the view shows: its span where zoomed or panned (in the fitted view's unit), else `fitted`."""
    span = editor.state.curves.span
    if span is None or span.unit != fitted.unit:
        return fitted
    return CurveFrame.of(span, fps=fitted.fps, rect=fitted.rect)


def _view(
    editor: Editor, tracks: Track | list[Track], fps: float, frames: int, plot: Rect, unit: CurveUnit
) -> CurveFrame:
    """The view of `tracks`: its span, else the curves fitted."""
    return _fitted_or_span(editor, CurveFrame.around(tracks, fps=fps, frame_count=frames, rect=plot, unit=unit))


def _orientation(editor: Editor, area: Rect, root: RootTrack, fps: float, frames: int, plot: Rect) -> None:
    """The root's orientation as its three Euler angles (`root_curves.euler_curves`), to look at:
    zoomed and panned as any curve, its keys drawn but not picked."""
    keyed_frames = key_frames(axis_track(root, "root x"), fps)
    last = max(frames - 1, int(keyed_frames.max()), 1)
    fitted = CurveFrame.fitting(euler_curves(root, fps=fps, last_frame=last)[1], last_frame=last, fps=fps, rect=plot,
                                unit=DEGREES)  # fmt: skip
    _navigate(editor, _fitted_or_span(editor, fitted))
    view = _fitted_or_span(editor, fitted)
    editor.curve_frame = view
    sampled, angles = euler_curves(root, fps=fps, last_frame=max(view.last_frame, last), first_frame=view.first_frame)
    keyed = np.isin(sampled, keyed_frames)
    curves = [view.to_window(sampled, angles[:, k]) for k in range(3)]
    lines = {f"{axis} ({EULER_AXES})": (xy, xy[keyed]) for axis, xy in zip(EULER_AXES, curves, strict=True)}
    _draw(editor, area, view, lines, f"{ROOT_ORIENTATION} (deg, Euler {EULER_AXES}) over frames: to look at")


def _navigate(editor: Editor, frame: CurveFrame) -> None:
    """The wheel (zoom; ctrl: in value), a middle drag (pan) and home over the view (fit the curves)."""
    io, mouse = imgui.get_io(), editor.mouse
    span: CurveSpan | None = editor.state.curves.span
    if imgui.is_item_hovered() and io.mouse_wheel:
        span = zoom(frame, mouse, io.mouse_wheel, values=io.key_ctrl)
    if imgui.is_item_hovered() and imgui.is_mouse_clicked(2):
        editor.curve_pan = (mouse, frame)
    if editor.curve_pan is not None:
        if imgui.is_mouse_down(2):
            span = pan(editor.curve_pan[1], editor.curve_pan[0], mouse)
        else:
            editor.curve_pan = None
    if hovered(editor) and not io.want_text_input and imgui.is_key_pressed(imgui.Key.home, False):
        span = None
    if span != editor.state.curves.span:
        set_curves(editor, span=span)


def _interact(editor: Editor, dof: str, track: Track, frame: CurveFrame) -> Track:
    """Presses, drags and releases over the curve view; the track to draw (the drag's preview while one is under way)."""
    state, mouse, shift = editor.state, editor.mouse, imgui.get_io().key_shift
    if imgui.is_item_clicked(0):
        grabbed = pick(frame, track, mouse, handles_too=dof not in ROOT_AXES)
        if grabbed is not None and grabbed.kind == "key" and shift:
            editor.set(selected=tuple(sorted(set(state.selected) ^ {grabbed.frame})))
            return track
        if grabbed is not None and grabbed.kind == "key" and grabbed.frame not in state.selected:
            editor.set(selected=(grabbed.frame,))
        editor.curve_drag = CurveDrag(grabbed=grabbed, start_xy=mouse, frame=frame, add=shift)
    drag = editor.curve_drag
    if drag is None:
        return track
    change = _change(editor, dof, drag)
    if imgui.is_item_active():
        if change is None:
            return track
        try:
            return curve_edits.track_of(change(editor.project), dof)
        except AuthoringError:
            return track  # shown as it is; the release says why
    editor.curve_drag = None
    if drag.grabbed is None:
        boxed = keys_in_box(frame, track, (*drag.start_xy, *mouse))
        editor.set(selected=tuple(sorted(set(boxed) | (set(state.selected) if drag.add else set()))))
    elif change is not None:
        _commit(editor, dof, drag, change)
    return track


def _change(editor: Editor, dof: str, drag: CurveDrag) -> Edit | None:
    grabbed = drag.grabbed
    moved = math.hypot(editor.mouse[0] - drag.start_xy[0], editor.mouse[1] - drag.start_xy[1])
    if grabbed is None or moved < 1.0:  # a box, or a click that did not drag
        return None
    selected, end, parameter = editor.state.selected, editor.mouse, editor.state.curves.handle_parameter
    return lambda p: curve_edits.drag_edit(p, dof, drag.frame, grabbed, selected, drag.start_xy, end, parameter)


def _commit(editor: Editor, dof: str, drag: CurveDrag, change: Edit) -> None:
    grabbed = drag.grabbed
    if grabbed is None:
        return
    if grabbed.kind != "key":
        what = editor.state.curves.handle_parameter
        editor.commit(f"the {grabbed.kind} handle of {dof} at frame {grabbed.frame} (by {what})", change)
        return
    chosen = editor.state.selected if grabbed.frame in editor.state.selected else (grabbed.frame,)
    (f0, _), (f1, _) = drag.frame.to_data(drag.start_xy), drag.frame.to_data(editor.mouse)
    if editor.commit(f"moved {dof}'s keys at frames {list(chosen)} on the curve", change):
        editor.set(selected=tuple(sorted(f + round(f1 - f0) for f in chosen)))


Lines = dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]  # name -> (M, 2) curve, (K, 2) keys, pixels


def _lines(frame: CurveFrame, tracks: Mapping[str, Track]) -> Lines:
    """Each track's curve and keys in window pixels (the overview of every DOF that moves)."""
    return {
        name: (frame.curve(t), frame.to_window(key_frames(t, frame.fps), t.values_rad)) for name, t in tracks.items()
    }


def _draw(editor: Editor, area: Rect, frame: CurveFrame, shown: Track | Lines, title: str, *,
          dragged: bool = True) -> None:  # fmt: skip
    """The curves over the grid: one track with its keys and handles (to edit; `dragged`: its
    handles too), or several lines named by labels at their last keys, to look at."""
    draw, plot, items = imgui.get_window_draw_list(), frame.rect, editor.layout.items
    draw.add_rect_filled((area.x, area.y), (area.x + area.w, area.y + area.h), colour(COLOURS["back"]))
    texts = _grid(draw, frame)
    draw.push_clip_rect((plot.x, plot.y), (plot.x + plot.w, plot.y + plot.h), True)
    x = float(frame.to_window([editor.state.frame], [0.0])[0, 0])
    draw.add_line((x, plot.y), (x, plot.y + plot.h), colour(COLOURS["frame"]), 2.0)
    if isinstance(shown, Track):
        curve = frame.curve(shown)
        draw.add_polyline([imgui.ImVec2(float(a), float(b)) for a, b in curve], colour(COLOURS["curve"]), 2.0, 0)
        _keys(editor, draw, frame, shown, dragged)
    for k, (name, (curve, keys)) in enumerate(shown.items() if isinstance(shown, dict) else ()):
        rgba = OVERVIEW[k % len(OVERVIEW)]
        draw.add_polyline([imgui.ImVec2(float(a), float(b)) for a, b in curve], colour(rgba), 2.0, 0)
        for kx, ky in keys:
            draw.add_rect_filled((kx - 2, ky - 2), (kx + 2, ky + 2), colour(rgba))
        texts.append((name, (float(keys[-1, 0]), float(keys[-1, 1])), "name"))
    drag = editor.curve_drag
    if drag is not None and drag.grabbed is None:
        draw.add_rect(drag.start_xy, editor.mouse, colour(COLOURS["box"]))
    draw.pop_clip_rect()
    texts.append((title, (plot.x + 8.0, plot.y + 4.0), "title"))
    record(items, "curve view")
    _labels(editor, draw, texts, area)


def _keys(editor: Editor, draw: imgui.ImDrawList, frame: CurveFrame, track: Track, dragged: bool) -> None:
    """One track's keys (the selected ones red) and handles, each listed for scripts (the handles
    only where `dragged`: the root position's are drawn, not dragged)."""
    items, area = editor.layout.items, editor.layout.panels["curves"]  # what the view's button covers
    frames = key_frames(track, frame.fps)
    keys = frame.to_window(frames, track.values_rad)
    if has_handles(track):
        for side, ends in handles(frame, track).items():
            for f, key, end in zip(frames, keys, ends, strict=True):
                draw.add_line(tuple(key), tuple(end), colour(COLOURS["handle"]), 1.0)
                draw.add_circle_filled(tuple(end), 3.0, colour(COLOURS["handle"]))
                if dragged and area.contains(*end):  # zoomed or panned out of the view: not there to click
                    items[f"curve {side} {f}"] = (end[0] - KEY_PX, end[1] - KEY_PX, end[0] + KEY_PX, end[1] + KEY_PX)
    for f, (kx, ky) in zip(frames, keys, strict=True):
        rgba = COLOURS["selected" if int(f) in editor.state.selected else "key"]
        draw.add_rect_filled((kx - KEY_PX, ky - KEY_PX), (kx + KEY_PX, ky + KEY_PX), colour(rgba))
        if area.contains(kx, ky):
            items[f"curve key {f}"] = (kx - KEY_PX, ky - KEY_PX, kx + KEY_PX, ky + KEY_PX)


def _grid(draw: imgui.ImDrawList, frame: CurveFrame) -> list[tuple[str, tuple[float, float], str]]:
    """Grid lines at round values (of the unit shown: degrees, millimetres) and frames; their labels'
    texts and where each goes (left or under)."""
    plot, texts, per = frame.rect, [], frame.unit.per_stored
    line_h = imgui.get_text_line_height()
    low, high = frame.low * per, frame.high * per
    step = nice_step((high - low) * (2.2 * line_h) / plot.h)
    for value in np.arange(math.ceil(low / step) * step, high, step):
        y = float(frame.to_window([0.0], [value / per])[0, 1])
        draw.add_line((plot.x, y), (plot.x + plot.w, y), colour(COLOURS["grid"]), 1.0)
        texts.append((f"{value:g}", (plot.x - 4.0, y), "value"))
    width = imgui.calc_text_size("0000").x
    every = max(1, round(nice_step((frame.last_frame - frame.first_frame) * (2.0 * width) / plot.w)))
    for f in range(int(math.ceil(frame.first_frame)), int(frame.last_frame) + 1, every):
        x = float(frame.to_window([f], [0.0])[0, 0])
        draw.add_line((x, plot.y), (x, plot.y + plot.h), colour(COLOURS["grid"]), 1.0)
        texts.append((str(f), (x, plot.y + plot.h + 2.0), "frame"))
    return texts


def _labels(editor: Editor, draw: imgui.ImDrawList, texts: list[tuple[str, tuple[float, float], str]],
            area: Rect) -> None:  # fmt: skip
    """The axis and title labels, each at its place (value labels right-aligned left of the curve,
    frame labels centred under it), and placed clear of one another; listed in the layout."""
    anchors, sizes = [], []
    for text, (x, y), kind in texts:
        size = imgui.calc_text_size(text)
        sizes.append((size.x, size.y))
        # place_labels puts a box up-right of its anchor first: anchor it so that box is where the text belongs
        shift = {"value": (-size.x - 12.0, size.y / 2 + 6.0), "frame": (-size.x / 2 - 6.0, size.y + 6.0),
                 "title": (-6.0, size.y + 6.0), "name": (0.0, 0.0)}[kind]  # fmt: skip
        anchors.append((x + shift[0], y + shift[1]))
    boxes = place_labels(anchors, sizes, area)
    for (text, _, _), box in zip(texts, boxes, strict=True):
        draw.add_text((box[0], box[1]), colour(COLOURS["text"]), text)
    editor.layout.labels["curves"] = [(text, box) for (text, _, _), box in zip(texts, boxes, strict=True)]
