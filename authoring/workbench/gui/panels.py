"""The mode panels on the right of the window: calibration, features, pose.

Each widget that changes the project calls one action of `authoring.workbench.actions` or
`.posing` through `Editor.commit` (the command doing the same is named in the action's
docstring); widgets that change only what is shown set the `ViewState`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from imgui_bundle import imgui

from authoring.errors import AuthoringError
from authoring.geometry.calibration import METHODS
from authoring.project import Project
from authoring.tracking.marks import EYES, Eye
from authoring.tracking.spline import SPLINE_KINDS
from authoring.workbench import actions, posing
from authoring.workbench.gui import fitting
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.widgets import button, choose, record

__all__ = ["draw"]


def draw(editor: Editor) -> None:
    imgui.push_item_width(-150)  # room for the labels on the right
    {"calibration": _calibration, "features": _features, "pose": _pose}[editor.state.mode](editor)
    imgui.pop_item_width()


def _calibration(editor: Editor) -> None:
    items, project, target = editor.layout.items, editor.project, editor.target
    if target is None:
        imgui.text_wrapped("No calibration object: start the workbench with --object OBJECT.json "
                           "(its known 3D points) to click matches.")  # fmt: skip
    else:
        imgui.text_wrapped(f"Object {target.source} ({len(target.names)} points). Select a point, then click it "
                           "in an eye view; the selection moves on to the next point.")  # fmt: skip
        imgui.begin_child("points", (0, 170), imgui.ChildFlags_.borders)
        for i, (name, xyz) in enumerate(zip(target.names, target.xyz, strict=True)):
            done = "".join(eye[0].upper() if _has(project, eye, xyz) else "-" for eye in EYES)
            label = f"{name:<6} ({xyz[0]:+.3f}, {xyz[1]:+.3f}, {xyz[2]:+.3f})  {done}##point{i}"
            if imgui.selectable(label, i == editor.state.point)[0]:
                editor.set(point=i)
            record(items, f"point {name}")
        imgui.end_child()
    for eye in EYES:
        corr = project.correspondences.get(eye)
        count = 0 if corr is None else len(corr.xyz)
        record_ = project.cameras.get(eye)
        rms = f"rms {record_['rms_px']:.3f} px" if record_ is not None and "rms_px" in record_ else "not calibrated"
        imgui.text(f"{eye}: {count} matches, {rms}")
        if button(items, f"Calibrate {eye}", enabled=count >= 7):
            how = editor.state.calibration
            editor.commit(f"calibrated the {eye} camera ({how.method})",
                          lambda p, e=eye, o=how: actions.calibrate_eye(p, e, o)[0])  # type: ignore[misc]  # fmt: skip
        imgui.same_line()
        index, name = _selected_match(editor, eye, count)
        if button(items, f"Remove {eye} match", enabled=index is not None):
            editor.commit(f"removed the {eye} match of {name}", lambda p, e=eye, i=index: actions.remove_match(p, e, i))  # type: ignore[misc]
    _options(editor)
    changed, scale = imgui.slider_float("residual x", editor.state.residual_scale, 1.0, 100.0, "%.0f")
    if changed:
        editor.set(residual_scale=scale)
    for eye in EYES:
        record_ = project.cameras.get(eye)
        if record_ is None or "residuals_px" not in record_:
            continue
        residuals = ", ".join(f"{r:.2f}" for r in record_["residuals_px"])
        imgui.text_wrapped(f"{eye} residuals (px): {residuals}")
        prediction = record_.get("stereo_prediction")
        if prediction:
            imgui.text_wrapped(f"predicted 3D error at the object's centre: {1000 * prediction['rms_m']:.2f} mm rms")


def _match_of(project: Project, eye: Eye, xyz: np.ndarray) -> int | None:
    """The number of `eye`'s match of object point `xyz` (None: not matched in that eye)."""
    corr = project.correspondences.get(eye)
    if corr is None:
        return None
    hit = np.flatnonzero(np.all(np.abs(corr.xyz - xyz) < 1e-12, axis=1))
    return int(hit[-1]) if hit.size else None


def _has(project: Project, eye: Eye, xyz: np.ndarray) -> bool:
    return _match_of(project, eye, xyz) is not None


def _selected_match(editor: Editor, eye: Eye, count: int) -> tuple[int | None, str]:
    """The match *Remove* takes away: the selected object point's (the last one without an object)."""
    if editor.target is None:
        return (count - 1 if count else None), f"match {count}"
    name = editor.target.names[editor.state.point]
    return _match_of(editor.project, eye, editor.target.xyz[editor.state.point]), name


def _features(editor: Editor) -> None:
    items, project, state = editor.layout.items, editor.project, editor.state
    imgui.text_wrapped("Click the feature in one view, then its match on the epipolar line in the other.")
    changed, name = imgui.input_text("Feature name", state.feature)
    record(items, "Feature name")
    if changed:
        editor.set(feature=name.strip(), pending=None)
    imgui.begin_child("features", (0, 110), imgui.ChildFlags_.borders)
    for feature in project.marks.features():
        count = len(project.marks.of(feature))
        if imgui.selectable(f"{feature}  ({count} marks)##feature_{feature}", feature == state.feature)[0]:
            editor.set(feature=feature, pending=None)
        record(items, f"feature {feature}")
    imgui.end_child()
    here = {eye: project.marks.get(state.feature, state.frame, eye) for eye in EYES}
    imgui.text(f"frame {state.frame}: " + ", ".join(f"{e} {'marked' if m else '-'}" for e, m in here.items()))
    if state.pending is not None:
        imgui.text_colored(
            imgui.ImVec4(1.0, 0.4, 1.0, 1.0), f"now click it in the {actions.other_eye(state.pending[0])} view"
        )
    changed, n = imgui.input_int("frames ahead", state.propagate_frames)
    if changed:
        editor.set(propagate_frames=max(1, n))
    stop = min(state.frame + state.propagate_frames, editor.frame_count - 1)
    if button(items, "Track ahead (LK)", enabled=any(here.values()) and stop > state.frame):

        def track(p: object) -> object:
            movie = actions.open_source(p, editor.session.path)  # type: ignore[arg-type]
            try:
                return actions.propagate(p, state.feature, state.frame, stop, movie, cameras=actions.cameras_of(p))[0]  # type: ignore[arg-type]
            finally:
                movie.close()

        editor.commit(f"tracked {state.feature} from frame {state.frame} to {stop}", track)  # type: ignore[arg-type]
    if button(items, "Unmark frame", enabled=any(here.values())):
        editor.commit(
            f"unmarked {state.feature} at frame {state.frame}", lambda p: actions.unmark(p, state.feature, state.frame)
        )
    imgui.same_line()
    if button(items, "Delete feature", enabled=state.feature in project.marks.features()):
        editor.commit(f"deleted {state.feature}", lambda p: actions.unmark(p, state.feature))
    kinds: list[str] = list(SPLINE_KINDS)
    current = kinds.index(project.spline_of(state.feature))
    changed, k = imgui.combo("spline", current, kinds)
    if changed and state.feature in project.marks.features():
        editor.commit(f"{state.feature}: {kinds[k]} spline", lambda p: p.with_spline(state.feature, kinds[k]))  # type: ignore[arg-type]
    traj = editor.trajectories.get(state.feature)
    if isinstance(traj, str):
        imgui.text_wrapped(traj)
    elif traj is not None:
        xyz = traj.xyz[min(state.frame, len(traj.xyz) - 1)]
        imgui.text(f"3D at frame {state.frame}: ({xyz[0]:+.4f}, {xyz[1]:+.4f}, {xyz[2]:+.4f}) m")


def _pose(editor: Editor) -> None:
    items, project, model = editor.layout.items, editor.project, editor.model
    imgui.text(f"model {model.name}: {len(model.dofs)} DOFs")
    imgui.text_wrapped(
        f"6-DOF device: {editor.six_dof.name if editor.six_dof else 'none (optional: pip install pyspacemouse)'}"
    )
    if actions.cameras_of(project) is None:
        imgui.text_colored(imgui.ImVec4(1.0, 0.6, 0.3, 1.0), "calibrate both cameras to see the model over the movie")
    p = editor.pose.position_m
    imgui.text(f"wrist at ({1000 * p[0]:+.1f}, {1000 * p[1]:+.1f}, {1000 * p[2]:+.1f}) mm")
    imgui.text_wrapped("drag: move (shift: depth); right drag: turn (shift: roll); drag a tip: its goal")
    changed, live = imgui.checkbox("Live IK", editor.state.live_ik)
    if changed:
        editor.set(live_ik=live)
    imgui.same_line()
    if button(items, "Solve IK"):
        goals = {**posing.goals_at(project, editor.state.frame), **editor.goals}
        editor.pose, result = posing.solve_in(project, model, editor.pose, goals)
        editor.say("IK: no goals (snap tips or drag them)" if result is None else f"IK cost {result.cost:.3f}")
    imgui.same_line()
    if button(items, "Reset pose"):
        editor.load_pose()
    features = ["(none)", *project.marks.features()]
    snaps = dict(posing.section_of(project).snaps)
    for tip in model.tips:
        current = features.index(snaps[tip]) if snaps.get(tip) in features else 0
        changed, k = imgui.combo(f"{tip}##snap", current, features)
        record(items, f"snap {tip}")
        if changed:
            feature = None if k == 0 else features[k]
            editor.commit(
                f"{tip} snapped to {feature or 'nothing'}",
                lambda p, t=tip, f=feature: posing.snap(p, model, t, f),  # type: ignore[misc]
            )
    _ik(editor)
    fitting.panel(editor)
    imgui.begin_child("dofs", (0, 0), imgui.ChildFlags_.borders)
    dofs = editor.pose.dofs_rad.copy()
    locks = posing.section_of(project).locks
    for j, d in enumerate(model.dofs.dofs):
        changed, locked = imgui.checkbox(f"##lock_{d.name}", d.name in locks)
        record(items, f"lock {d.name}")
        if changed:
            editor.commit(f"{'locked' if locked else 'unlocked'} {d.name} (live IK)",
                          lambda p, n=d.name, on=locked: posing.lock(p, model, n, on))  # type: ignore[misc]  # fmt: skip
        imgui.same_line()
        changed, value = imgui.slider_float(
            d.name, math.degrees(dofs[j]), math.degrees(d.min_rad), math.degrees(d.max_rad), "%.1f deg"
        )
        record(items, d.name)
        if changed:
            dofs[j] = math.radians(value)
            editor.pose = replace(editor.pose, dofs_rad=dofs.copy())
    imgui.end_child()


def _ik(editor: Editor) -> None:
    """The IK cost's prior weight and reference length (a checked box beside a DOF keeps it out)."""
    items, ik = editor.layout.items, posing.section_of(editor.project).ik
    flags = imgui.InputTextFlags_.enter_returns_true
    imgui.set_next_item_width(90)
    changed, weight = imgui.input_float("prior weight", ik.get("prior_weight", 1.0), 0.0, 0.0, "%.3f", flags)
    record(items, "prior weight")
    if changed:
        editor.commit(f"IK prior weight {weight:g}", lambda p: posing.with_ik(p, prior_weight=weight))
    imgui.same_line()
    imgui.set_next_item_width(90)
    changed, mm = imgui.input_float("length mm", 1000 * ik.get("length_m", 0.01), 0.0, 0.0, "%.1f", flags)
    record(items, "length mm")
    if changed:
        editor.commit(f"IK reference length {mm:g} mm", lambda p: posing.with_ik(p, length_m=mm / 1000))


def _options(editor: Editor) -> None:
    """How *Calibrate* fits, as `authoring calibrate`'s options: --method, --fix-principal-point,
    --distortion, --pixel-aspect, --fit-pixel-aspect (shown under a header, closed at first)."""
    items, options = editor.layout.items, editor.state.calibration
    opened = imgui.collapsing_header("Calibration options")
    record(items, "Calibration options")
    if not opened:
        return
    changes: dict[str, object] = {}
    methods = list(METHODS)
    imgui.set_next_item_width(120)
    k = choose(items, "method", methods, methods.index(options.method))
    if k is not None:
        changes["method"] = methods[k]
    for name, label in (("fix_principal_point", "fix principal point"), ("distortion", "distortion k1 k2"),
                        ("fit_pixel_aspect", "fit pixel aspect")):  # fmt: skip
        changed, on = imgui.checkbox(label, getattr(options, name))
        record(items, label)
        if changed:
            changes[name] = on
    imgui.set_next_item_width(90)
    flags = imgui.InputTextFlags_.enter_returns_true
    changed, aspect = imgui.input_float("pixel aspect", options.pixel_aspect, 0.0, 0.0, "%.4f", flags)
    record(items, "pixel aspect")
    if changed:
        changes["pixel_aspect"] = aspect
    if changes:
        try:
            editor.set(calibration=replace(options, **changes))  # type: ignore[arg-type]
        except AuthoringError as exc:
            editor.say(f"calibration options: {exc}", error=True)
