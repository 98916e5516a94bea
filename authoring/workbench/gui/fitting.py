"""The hand fit in the window: *Fit hand* and *Re-fit neighbours* (pose panel), the residual strip (timeline).

The pose panel's *Hand fit* rows set the frames to fit (*fit from*, *fit to*; -1: the last frame),
the plate (the view without the hand; empty: the one the project's fit record names) and *Fit
hand*, which runs `authoring.workbench.fit_action.fit_range` in a worker thread (a `Job`, as the
render preview does): the window stays live and shows how many fits are done. *Re-fit
neighbours* re-fits frames f-k..f+k (*k*) around the frame shown from the pose being edited there
(after a tip or the wrist was dragged: `fit_action.refit_around`); with keys selected on the
timeline, around each selected key's frame instead, from its keyed pose (the pose being edited at
the frame shown), one after another (`fit_action.refit_corrections`). What is missing for either is
said in the status line, and nothing starts. When the fit ends its keys and residuals come into
the project in one commit (`fit_action.apply_fits`): undo takes them all back. *Stop fit* stops the fit
running at its next frame boundary (`Job.stop`); the frames fitted so far come into the project the
same way, as one undo step (none fitted: nothing changes). Closing the window stops a fit too, and
drops what it fitted (the project stays as it was before the fit).

The timeline's residual strip draws the fit record's per-frame residual as a curve over the
frames (scaled to the larger of the worst residual and twice *unsure px*), the *unsure px* level
as a line, and each unsure frame (over it, or where the optimiser failed) as a red bar; a click
on it goes to the frame under it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from imgui_bundle import imgui

from authoring.errors import AuthoringError
from authoring.tracking.handfit import HandTrack
from authoring.workbench import fit_action
from authoring.workbench.animation_section import section_of
from authoring.workbench.fit_action import Correction, FitInputs
from authoring.workbench.fit_record import DEFAULT_UNSURE_PX
from authoring.workbench.gui.editor import FIT_JOBS, Editor
from authoring.workbench.gui.pose_render import Job, Progress, ShouldStop
from authoring.workbench.gui.widgets import button, colour, record, strip_area
from authoring.workbench.posing import pose_at

__all__ = ["panel", "strip"]

CURVE = (0.35, 0.85, 0.45, 1.0)
UNSURE = (1.0, 0.25, 0.25, 1.0)
Fits = list[tuple[FitInputs, HandTrack]]
Work = Callable[[Progress, ShouldStop], tuple[str, Fits]]  # (what it did, each fit with its inputs)


def _start(editor: Editor, name: str, make: Callable[[], tuple[list[range], Work]]) -> None:
    """Start job `name` from what `make` checks and returns (the frames, the work); a refusal is the status line."""
    try:
        spans, work = make()
    except AuthoringError as exc:
        editor.say(str(exc), error=True)
        return
    editor.jobs[name] = Job(name, work, held=editor.scripted)  # a script holds it where a step acts on it
    frames = ", ".join(f"{f.start}..{f.stop - 1}" for f in spans)
    editor.say(f"{'fitting' if name == 'fit' else 're-fitting'} frames {frames}")


def _fit(editor: Editor) -> tuple[list[range], Work]:
    state = editor.state
    last = editor.frame_count - 1 if state.fit_to < 0 else state.fit_to
    inputs = fit_action.fit_inputs(editor.project, editor.session.path, editor.model, range(state.fit_from, last + 1),
                                   state.fit_plate or None)  # fmt: skip
    return [inputs.frames], lambda progress, stop: ("fitted", [(inputs, fit_action.fit_range(inputs, progress, stop))])


def _refit(editor: Editor) -> tuple[list[range], Work]:
    state, project, model = editor.state, editor.project, editor.model
    corrections = []
    for frame in sorted(state.selected) or [state.frame]:  # the selected keys' frames, or the frame shown
        frames = fit_action.neighbours(project, frame, state.refit_k)
        inputs = fit_action.fit_inputs(project, editor.session.path, model, frames, state.fit_plate or None,
                                       what="Re-fit neighbours", roots=False)  # fmt: skip
        pose = editor.pose if frame == state.frame else pose_at(project, model, frame)
        corrections.append(Correction(inputs=inputs, frame=frame, pose=pose))
    around = ", ".join(str(c.frame) for c in corrections)
    what = f"re-fitted around frame{'s' if len(corrections) > 1 else ''} {around}:"
    spans = [c.inputs.frames for c in corrections]
    return spans, lambda progress, stop: (what, fit_action.refit_corrections(corrections, progress, stop))


def panel(editor: Editor) -> None:
    """The pose panel's hand fit rows."""
    items, state = editor.layout.items, editor.state
    busy = any(not job.done for job in editor.jobs.values())
    imgui.separator_text("Hand fit")
    for label, value, key in (("fit from", state.fit_from, "fit_from"), ("fit to", state.fit_to, "fit_to")):
        imgui.set_next_item_width(60)
        changed, typed = imgui.input_int(label, value, 0, 0)  # no step buttons: a click types
        record(items, label)
        if changed:
            editor.set(**{key: max(typed, -1 if key == "fit_to" else 0)})
        imgui.same_line()
    imgui.new_line()
    fit = section_of(editor.project).fit
    imgui.set_next_item_width(160)
    changed, plate = imgui.input_text("plate", state.fit_plate)
    record(items, "plate")
    if changed:
        editor.set(fit_plate=plate)
    if not state.fit_plate and fit is not None and fit.plate:
        imgui.same_line()
        imgui.text_disabled(f"({fit.plate})")
    if button(items, "Fit hand", enabled=not busy):
        _start(editor, "fit", lambda: _fit(editor))
    imgui.same_line()
    if button(items, "Re-fit neighbours", enabled=not busy):
        _start(editor, "refit", lambda: _refit(editor))
    imgui.same_line()
    imgui.set_next_item_width(50)
    changed, k = imgui.input_int("k", state.refit_k, 0, 0)
    record(items, "k")
    if changed:
        editor.set(refit_k=max(k, 0))
    imgui.same_line()
    running = [job for name, job in editor.jobs.items() if name in FIT_JOBS and not job.done]
    if button(items, "Stop fit", enabled=any(not job.stopping for job in running)):
        for job in running:
            job.stop()
        editor.say("stopping the fit after the frame it is fitting")


def _finish(editor: Editor, name: str, job: Job) -> None:
    del editor.jobs[name]
    if job.error is not None:
        editor.say(f"{name}: {job.error}", error=True)
        return
    result: Any = job.result
    what, fits = result
    fitted = sorted({f.frame for _, track in fits for f in track.fits})
    stopped = any(track.stopped for _, track in fits)
    error = next((track.error for _, track in fits if track.error is not None), None)
    if stopped and not fitted:
        editor.say(f"{name} stopped before its first frame: the project is as it was")
        return
    label = f"{what} frames {fitted[0]}..{fitted[-1]}" if fitted else f"{name}: no frame fitted"
    label += " (stopped)" if stopped else ""
    editor.commit(label, lambda p: fit_action.apply_fits(p, fits))
    editor.load_pose()
    if error is not None:
        editor.say(f"{label}; stopped: {error}" if fitted else f"{name}: {error}", error=True)


def strip(editor: Editor) -> None:
    """The residual strip (and the end of a fit's job: its result committed)."""
    for name in FIT_JOBS:
        job = editor.jobs.get(name)
        if job is not None and job.done:
            _finish(editor, name, job)
    items = editor.layout.items
    fit = section_of(editor.project).fit
    threshold = DEFAULT_UNSURE_PX if fit is None else fit.unsure_px
    imgui.set_next_item_width(110)
    changed, px = imgui.input_float("unsure px", threshold, 0.0, 0.0, "%.2f", imgui.InputTextFlags_.enter_returns_true)
    record(items, "unsure px")
    if changed:
        editor.commit(f"unsure over {px:g} px", lambda p: fit_action.with_unsure_px(p, px))
    imgui.same_line()
    running = [(n, editor.jobs[n].progress) for n in FIT_JOBS if n in editor.jobs]
    if running:
        name, (done, total) = running[0]
        imgui.text(f"{name}: {done}/{total} fits{' (stopping)' if editor.jobs[name].stopping else ''}")
        imgui.same_line()
    low, width, height, draw = strip_area((0.10, 0.12, 0.12, 1.0))
    span = max(editor.frame_count - 1, 1)
    imgui.invisible_button("##residuals", (max(width, 1.0), height))
    record(items, "residual strip")
    if fit is None or width <= 0:
        return
    top = max([2.0 * threshold, *fit.residuals.values()])

    def at(frame: int, px: float) -> tuple[float, float]:
        return low.x + width * min(frame / span, 1.0), low.y + height - 2 - (height - 4) * min(px / top, 1.0)

    for f in fit.unsure():
        x = at(f, 0.0)[0]
        draw.add_rect_filled((x - 2, low.y + 1), (x + 2, low.y + height - 1), colour(UNSURE))
    level = at(0, threshold)[1]
    draw.add_line((low.x, level), (low.x + width, level), colour((0.9, 0.9, 0.9, 0.5)), 1.0)
    points: list[imgui.ImVec2Like] = [imgui.ImVec2(*at(f, r)) for f, r in sorted(fit.residuals.items())]
    if len(points) > 1:
        draw.add_polyline(points, colour(CURVE), 2.0, 0)
    for p in points:
        draw.add_circle_filled(p, 2.5, colour(CURVE))
    if imgui.is_item_active():
        editor.go_to(round((editor.mouse[0] - low.x) / width * span))
