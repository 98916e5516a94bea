"""The curve view's fields above its plot (`curves`): the track's interpolation and per-key tension,
continuity and bias, the handle's parameter, *Offset values* and *Scale values x* on the selected keys,
*Frame all*, and the window's warps (*Warp by curve*, *Motion warp*, `authoring.workbench.warps`).
Each field is bound to the editor's `CurveSettings` and found by scripts by its name; every edit is
one undo step."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from imgui_bundle import imgui

from authoring.animation.tracks import TCB, TCBParameter, Track
from authoring.workbench import curve_edits
from authoring.workbench import warps as warping
from authoring.workbench.animation_section import section_of
from authoring.workbench.curve_view import key_frames
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.widgets import button, choose, record
from authoring.workbench.root_curves import ROOT_AXES, unit_of

__all__ = ["edits", "set_curves", "warps"]


def set_curves(editor: Editor, **changes: object) -> None:
    """The editor's curve view settings with `changes` (view state: no undo step)."""
    editor.set(curves=replace(editor.state.curves, **changes))  # type: ignore[arg-type]


def _field(editor: Editor, name: str, label: str, setting: str, width: float, *, hint: str = "") -> None:
    """A number or text field bound to a `CurveSettings` field, found by scripts as `name`."""
    value = getattr(editor.state.curves, setting)
    imgui.set_next_item_width(width)
    typed: float | str
    if isinstance(value, float):
        changed, typed = imgui.input_float(label, value, 0.0, 0.0, "%.2f")
    else:
        changed, typed = imgui.input_text_with_hint(label, hint, value)
    record(editor.layout.items, name)
    if changed:
        set_curves(editor, **{setting: typed})


def _parameters_text(track: Track) -> str:
    """`t 0.5, c 0, b 0`; a parameter whose keys differ shows its range (`t -0.2..0.5`)."""

    def one(name: TCBParameter) -> str:
        keys = track.per_key(name)
        return f"{keys[0]:.3g}" if isinstance(getattr(track, name), float) else f"{keys.min():.3g}..{keys.max():.3g}"

    return ", ".join(f"{name[0]} {one(name)}" for name in TCB)


def edits(editor: Editor, track: Track | None) -> None:
    items, state, dof = editor.layout.items, editor.state, editor.state.track
    settings, chosen = state.curves, state.selected
    about = "no track to edit" if track is None else f"{dof}: {track.interpolation} ({_parameters_text(track)})"
    if track is not None and dof in ROOT_AXES:
        about = f"{dof}: {track.interpolation} (the root's position: no tension, continuity or bias per key)"
    imgui.text(about)
    imgui.set_next_item_width(110)
    names = list(curve_edits.TANGENT_PARAMETERS)
    k = choose(items, "handle sets", names, names.index(settings.handle_parameter))
    if k is not None:
        set_curves(editor, handle_parameter=names[k])
    imgui.same_line()
    unit = unit_of(dof)
    _field(editor, "value offset", f"{unit.label}##value_offset", "value_offset", 80)
    imgui.same_line()
    if button(items, "Offset values", enabled=track is not None and bool(chosen)):
        delta = settings.value_offset / unit.per_stored
        editor.commit(f"moved {dof}'s keys at frames {list(chosen)} by {settings.value_offset:g} {unit.label}",
                      lambda p: curve_edits.offset_values(p, dof, chosen, delta))  # fmt: skip
    imgui.same_line()
    _field(editor, "value scale", "##value_scale", "value_scale", 70)
    imgui.same_line()
    if button(items, "Scale values x", enabled=track is not None and len(chosen) > 1):
        editor.commit(f"scaled {dof}'s keys at frames {list(chosen)} x{settings.value_scale:g} in value",
                      lambda p: curve_edits.scale_values(p, dof, chosen, settings.value_scale))  # fmt: skip
    imgui.same_line()
    if button(items, "Frame all", enabled=settings.span is not None):
        set_curves(editor, span=None)
    _key_parameters(editor, track)


def _key_parameters(editor: Editor, track: Track | None) -> None:
    """The selected keys' tension, continuity and bias, each typed (then enter) for all of them at once;
    a parameter on which they differ shows their mean (~). One undo step each."""
    items, dof, anim = editor.layout.items, editor.state.track, section_of(editor.project).animation
    keyed = [] if track is None or anim is None else key_frames(track, anim.fps).tolist()
    index = [i for i, f in enumerate(keyed) if f in editor.state.selected]
    cubic = track is not None and track.interpolation == "kochanek-bartels"
    typed_one: tuple[str, float] | None = None
    imgui.begin_disabled(not index or dof in ROOT_AXES)  # the root's position has none per key
    for name in curve_edits.TANGENT_PARAMETERS:
        values = track.per_key(name)[index] if track is not None and index and cubic else np.zeros(1)
        fmt = "%.2f" if np.ptp(values) == 0 else "~%.2f"  # another kind than kochanek-bartels draws as all zero
        imgui.set_next_item_width(70)
        changed, typed = imgui.input_float(f"key {name}", float(np.mean(values)), 0.0, 0.0, fmt,
                                           imgui.InputTextFlags_.enter_returns_true)  # fmt: skip
        record(items, f"key {name}")
        if changed and index:
            typed_one = (name, typed)
        imgui.same_line()
    imgui.end_disabled()
    imgui.new_line()
    if typed_one is not None:
        (what, value), frames = typed_one, [keyed[i] for i in index]
        editor.commit(f"{dof}: {what} {value:g} at the keys at frames {frames}",
                      lambda p: curve_edits.set_parameters(p, dof, frames, **{what: value}))  # fmt: skip


def warps(editor: Editor) -> None:
    items, settings = editor.layout.items, editor.state.curves
    keyed = section_of(editor.project).animation is not None
    _field(editor, "warp curve", "new:old s##warp_curve", "warp_curve", 220)
    imgui.same_line()
    changed, linear = imgui.checkbox("linear", settings.warp_linear)
    record(items, "linear")
    if changed:
        set_curves(editor, warp_linear=linear)
    imgui.same_line()
    if button(items, "Warp by curve", enabled=keyed):
        curve, straight = settings.warp_curve, settings.warp_linear
        editor.commit(f"time warp by the curve {curve}{' (linear)' if straight else ''}",
                      lambda p: warping.time_warp_keys(p, curve, linear=straight)[0])  # fmt: skip
    _field(editor, "motion dofs", "dofs##motion_dofs", "motion_dofs", 170, hint="the track shown")
    imgui.same_line()
    _field(editor, "motion offsets", "t:rad##motion_offsets", "motion_offsets", 170)
    imgui.same_line()
    typed = [name.strip() for name in settings.motion_dofs.split(",") if name.strip()]
    dofs = typed or ([editor.state.track] if editor.state.track in editor.model.dofs.names else [])
    if button(items, "Motion warp", enabled=keyed and bool(dofs)):
        offsets, model = settings.motion_offsets, editor.model
        editor.commit(f"motion warp of {', '.join(dofs)} by {offsets}",
                      lambda p: warping.motion_warp_keys(p, dofs, offsets, model)[0])  # fmt: skip
