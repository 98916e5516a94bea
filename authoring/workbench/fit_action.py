"""The workbench's hand fit: the model fitted to both eyes over frames, and a re-fit around a correction.

*Fit hand* is `authoring track` on the project: its calibrated cameras, its marks of the model's tips
(anchors: `authoring.tracking.handfit.keyframes_from_marks`), its source movie and the plate its fit
record names (`authoring.workbench.fit_record`), from the animation's pose at the first frame
fitted, with the animation's root keys in the range as the animator's roots (`--root-keys`).
`fit_inputs` checks that the project has all that (a ProjectError naming the first thing missing,
in one line); `fit_range` runs the fit (it decodes its own frames, so the window runs it in a
worker thread); `apply_fit` brings it into the project: the keys in the frames fitted replaced by
the fit reduced to keys (every frame within `TOLERANCE_DEG` / `TOLERANCE_MM` of it, as `authoring
track` reduces it; keys outside the range are kept, and a track keeps its interpolation), and the
record's residuals and failures of those frames replaced by the fit's.

*Re-fit neighbours*, after the animator corrected the pose at frame f (dragged a tip or the wrist):
`refit_around` fits frame f from the corrected pose (held to its root as at a keyframe, with the
marks of f), then frames f+1..f+k and f-1..f-k outward from it, each from the fit of its neighbour
nearer f (`fit_frame` with the temporal prior and the features tracked from that neighbour; the
old root keys there are what is being corrected, so they do not pull); `apply_fit` then replaces
the keys and residuals of the frames re-fitted. A sweep that fails stops at that frame: the record
marks it failed and keeps the frames fitted before it. Several corrected frames (`Correction`s) are
re-fitted one after another by `refit_corrections`, and `apply_fits` brings them all in (one undo
step in the window); where two neighbourhoods overlap, the later correction's re-fit is kept there.

Both take `should_stop`, asked before each frame is fitted (the window's *Stop fit*): when it answers
True the fit ends there (`HandTrack.stopped`), and `apply_fit` brings in the frames fitted so far
(their keys and residuals, no frame marked failed; the record's other frames as they were).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from authoring.animation.tracks import TCB, Animation, RootTrack, Track
from authoring.errors import ProjectError, TrackingError
from authoring.geometry.camera import Camera
from authoring.media import open_movie
from authoring.model.model import Model, Pose
from authoring.model.rotations import rigid_transform
from authoring.project import Project
from authoring.tracking.handfit import (
    EVALUATIONS,
    KEY_EVALUATIONS,
    FrameFit,
    HandSurface,
    HandTrack,
    Keyframe,
    RootPose,
    TakeViews,
    fit_frame,
    fits_to_animation,
    frame_input,
    keyframes_from_marks,
    track_hand,
)
from authoring.workbench.actions import cameras_of, open_source
from authoring.workbench.animation_section import section_of, with_section
from authoring.workbench.fit_record import FitRecord
from authoring.workbench.posing import pose_at

__all__ = ["DEFAULT_NEIGHBOURS", "TOLERANCE_DEG", "TOLERANCE_MM", "Correction", "FitInputs", "Progress", "ShouldStop",
           "apply_fit", "apply_fits", "fit_inputs", "fit_range", "merge_keys", "neighbours", "refit_around",
           "refit_corrections", "with_unsure_px"]  # fmt: skip

Progress = Callable[[int, int], None]
ShouldStop = Callable[[], bool]
TOLERANCE_DEG, TOLERANCE_MM = 0.5, 0.5  # the keys: every frame within these of the fit (authoring track's defaults)
DEFAULT_NEIGHBOURS = 3  # Re-fit neighbours: frames f-k..f+k
_SAME_S = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FitInputs:
    """What a fit of `frames` needs from the project, checked (`fit_inputs`)."""

    project: Project
    project_path: Path
    model: Model
    cameras: tuple[Camera, Camera]
    frames: range
    plate: str
    start: Pose  # the animation's pose at the first frame
    keyframes: tuple[Keyframe, ...]  # the marks (and the animation's root keys) in `frames`


def _missing(what: str, message: str) -> ProjectError:
    return ProjectError(f"{what}: {message}")


def fit_inputs(project: Project, project_path: str | os.PathLike[str], model: Model, frames: range,
               plate: str | None, *, what: str = "Fit hand", roots: bool = True) -> FitInputs:  # fmt: skip
    """The project's inputs of a fit of `frames` with `plate` (None: the fit record's), or a
    ProjectError naming the first that is missing; `roots`: the animation's root keys as anchors."""
    source = project.source
    if source is None or source.movie is None or not source.frame_count:
        raise _missing(what, "no source movie: open the take first (Open movie, authoring project source)")
    for eye in ("left", "right"):
        if project.camera(eye) is None:
            raise _missing(what, f"the {eye} camera is not calibrated: calibrate it first (Calibrate {eye})")
    last = source.frame_count - 1
    if not 0 <= frames.start < frames.stop <= last + 1 or frames.step != 1:
        raise _missing(what, f"frames {frames.start}..{frames.stop - 1}: expected FROM <= TO within 0..{last}")
    section = section_of(project)
    record = section.fit or FitRecord()
    plate = plate or record.plate
    if not plate:
        raise _missing(
            what, "no plate: type the view without the hand (a stimulus id of the source's catalog, or a movie)"
        )
    animation = section.animation
    if animation is None:
        raise _missing(what, f"no pose to start from: pose the hand at frame {frames.start} and Set key")
    start = pose_at(project, model, frames.start)
    found: dict[int, RootPose] = {}
    if roots and animation.root is not None:
        root = animation.root
        for t, p, q in zip(root.times_s, root.positions_m, root.quaternions_wxyz, strict=True):
            if round(t * animation.fps) in frames:
                found[round(t * animation.fps)] = RootPose.from_matrix(rigid_transform(p, q))
    if roots:
        found.setdefault(frames.start, RootPose.from_matrix(start.world_from_model()))
    cams = cameras_of(project)
    assert cams is not None  # both checked above
    return FitInputs(project=project, project_path=Path(project_path), model=model, cameras=cams, frames=frames,
                     plate=plate, start=start, keyframes=tuple(keyframes_from_marks(model, project.marks, found, frames)))  # fmt: skip


def _views(inputs: FitInputs) -> TakeViews:
    """Both eyes of the frames against the plate (a still, or a take as long as the source)."""
    frames, project = inputs.frames, inputs.project
    movie = open_source(project, inputs.project_path)
    catalog = project.catalog_path(inputs.project_path)
    plate_spec = (
        inputs.plate
        if catalog is not None or Path(inputs.plate).is_absolute()
        else inputs.project_path.parent / inputs.plate
    )
    try:
        take = [(np.asarray(a), np.asarray(b)) for a, b in movie.pairs(frames.start, frames.stop)]
    finally:
        movie.close()
    plate = open_movie(plate_spec, catalog=catalog)
    try:
        still = plate.info.frame_count == 1
        pairs = plate.pairs(0, 1) if still else plate.pairs(frames.start, min(frames.stop, plate.info.frame_count))
        back = [(np.asarray(a), np.asarray(b)) for a, b in pairs]
    finally:
        plate.close()
    return TakeViews(take, back, first=frames.start)


def _ticker(progress: Progress, total: int) -> Callable[[], None]:
    done = [0]

    def tick() -> None:
        done[0] += 1
        progress(done[0], total)

    return tick


def fit_range(inputs: FitInputs, progress: Progress = lambda done, total: None,
              should_stop: ShouldStop = lambda: False) -> HandTrack:  # fmt: skip
    """*Fit hand*: `authoring track`'s fit of the frames (forward and backward sweeps, blended)."""
    frames = inputs.frames
    total = 2 * len(frames) - 1
    progress(0, total)
    views = _views(inputs)
    start = inputs.start
    return track_hand(HandSurface(inputs.model), inputs.cameras, views, frames, start.dofs_rad,
                      RootPose.from_matrix(start.world_from_model()), inputs.keyframes, tick=_ticker(progress, total), should_stop=should_stop)  # fmt: skip


def refit_around(inputs: FitInputs, frame: int, pose: Pose, progress: Progress = lambda done, total: None,
                 should_stop: ShouldStop = lambda: False) -> HandTrack:  # fmt: skip
    """*Re-fit neighbours*: frame `frame` from the corrected `pose`, then outward (module docstring)."""
    frames = inputs.frames
    if frame not in frames:
        raise _missing("Re-fit neighbours", f"frame {frame} is not among frames {frames.start}..{frames.stop - 1}")
    tick = _ticker(progress, len(frames))
    progress(0, len(frames))
    views, surface, cams = _views(inputs), HandSurface(inputs.model), inputs.cameras
    marks = {k.frame: k for k in inputs.keyframes}
    corrected = RootPose.from_matrix(pose.world_from_model())
    here = Keyframe(frame=frame, anchors=marks[frame].anchors if frame in marks else (), root=corrected)
    seed = FrameFit(frame=frame, dofs_rad=np.asarray(pose.dofs_rad, dtype=np.float64),
                    world_from_model=pose.world_from_model(), residual_px=0.0, unsure=False, evaluations=0)  # fmt: skip
    if should_stop():
        return HandTrack(fits=(), stopped=True)
    try:
        centre_views = views(frame)
        data = frame_input(surface, frame, centre_views, seed, None, cams, here, corrected)
        centre = fit_frame(surface, cams, data, max_evaluations=KEY_EVALUATIONS)
    except TrackingError as exc:
        return HandTrack(fits=(), error=str(exc))
    tick()
    fits, error, stopped = {frame: centre}, None, False
    for order in (range(frame + 1, frames.stop), range(frame - 1, frames.start - 1, -1)):
        previous, before = centre, centre_views
        for f in order:
            if stopped or should_stop():
                stopped = True
                break
            try:
                now = views(f)
                data = frame_input(surface, f, now, previous, before, cams, marks.get(f), None)
                fit = fit_frame(surface, cams, data, max_evaluations=EVALUATIONS)
            except TrackingError as exc:
                error = error or str(exc)
                break
            fits[f], previous, before = fit, fit, now
            tick()
    return HandTrack(fits=tuple(fits[f] for f in sorted(fits)), error=error, stopped=stopped)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Correction:
    """A frame the animator corrected (`pose`: as corrected), with the inputs of its neighbours' re-fit."""

    inputs: FitInputs
    frame: int
    pose: Pose


def refit_corrections(corrections: Sequence[Correction], progress: Progress = lambda done, total: None,
                      should_stop: ShouldStop = lambda: False) -> list[tuple[FitInputs, HandTrack]]:  # fmt: skip
    """`refit_around` each correction in turn (progress counted over all); one that stops or fails
    ends the list there, with what it fitted."""
    total = sum(len(c.inputs.frames) for c in corrections)
    done, out = 0, []
    for c in corrections:

        def counted(d: int, _total: int, offset: int = done) -> None:
            progress(offset + d, total)

        track = refit_around(c.inputs, c.frame, c.pose, counted, should_stop)
        out.append((c.inputs, track))
        done += len(c.inputs.frames)
        if track.stopped or track.error is not None:
            break
    return out


def _merged_track(old: Track | None, new: Track | None, t0: float, t1: float) -> Track | None:
    """`old`'s keys outside [t0, t1] (each with its tension, continuity and bias) and `new`'s inside, in
    `old`'s interpolation; the new keys get the mean of the parameters of the kept keys beside the range
    (`Track.new_key_tcb`), or of all of `old`'s where none is kept."""
    if old is None:
        return new
    outside = (old.times_s < t0 - _SAME_S) | (old.times_s > t1 + _SAME_S)
    if not outside.any():
        if new is None:
            return None
        t, c, b = (float(np.mean(old.per_key(n))) for n in TCB)
        return replace(new, interpolation=old.interpolation, tension=t, continuity=c, bias=b)
    kept = merged = old.take(outside)
    if new is not None:
        for t_s, v in zip(new.times_s, new.values_rad, strict=True):
            merged = merged.with_key(float(t_s), float(v), kept.new_key_tcb(float(t_s)))
    return merged


def _merged_root(old: RootTrack | None, new: RootTrack | None, t0: float, t1: float) -> RootTrack | None:
    if old is None or new is None:
        return new or old
    outside = (old.times_s < t0 - _SAME_S) | (old.times_s > t1 + _SAME_S)
    times = np.concatenate([old.times_s[outside], new.times_s])
    order = np.argsort(times)
    return replace(old, times_s=times[order],
                   positions_m=np.concatenate([old.positions_m[outside], new.positions_m])[order],
                   quaternions_wxyz=np.concatenate([old.quaternions_wxyz[outside], new.quaternions_wxyz])[order])  # fmt: skip


def merge_keys(animation: Animation, fitted: Animation, first: int, last: int) -> Animation:
    """`animation` with its keys in frames `first..last` replaced by `fitted`'s (same fps)."""
    t0, t1 = first / animation.fps, last / animation.fps
    tracks = {}
    for name in dict.fromkeys([*animation.dofs, *fitted.dofs]):
        track = _merged_track(animation.dofs.get(name), fitted.dofs.get(name), t0, t1)
        if track is not None:
            tracks[name] = track
    return replace(animation, dofs=tracks, root=_merged_root(animation.root, fitted.root, t0, t1),
                   frame_count=max(animation.frame_count, fitted.frame_count))  # fmt: skip


def _failed_frame(track: HandTrack, frames: range) -> int:
    """The frame the fit stopped at: the one its error names, else the first not fitted."""
    found = re.match(r"frame (\d+)", track.error or "")
    if found and int(found.group(1)) in frames:
        return int(found.group(1))
    fitted = {f.frame for f in track.fits}
    return next((f for f in frames if f not in fitted), frames.stop - 1)


def apply_fit(project: Project, inputs: FitInputs, track: HandTrack) -> Project:
    """The fit's keys and residuals brought into the project (see the module docstring); the plate
    fitted against is kept in the fit record (a fit that failed at once changes only the record; one
    stopped by `should_stop` replaces the record's entries of the frames it fitted alone)."""
    section = section_of(project)
    record = replace(section.fit or FitRecord(), plate=inputs.plate)
    failed = {} if track.error is None else {_failed_frame(track, inputs.frames): track.error}
    replaced = [f.frame for f in track.fits] if track.stopped else inputs.frames
    record = record.with_frames(replaced, {f.frame: f.residual_px for f in track.fits}, failed)
    if not track.fits:  # the failure is recorded; the keys stay as they were
        return with_section(project, replace(section, fit=record))
    old = section.animation
    assert old is not None  # fit_inputs needs keys to start from
    fitted = fits_to_animation(inputs.model, track.fits, fps=old.fps, tolerance_rad=math.radians(TOLERANCE_DEG),
                               tolerance_m=TOLERANCE_MM * 1e-3)  # fmt: skip
    animation = merge_keys(old, fitted, track.fits[0].frame, track.fits[-1].frame)
    return with_section(project, replace(section, animation=animation, fit=record))


def apply_fits(project: Project, fits: Sequence[tuple[FitInputs, HandTrack]]) -> Project:
    """`apply_fit` of each (inputs, track) in turn: a later one's keys and residuals over an earlier's."""
    for inputs, track in fits:
        project = apply_fit(project, inputs, track)
    return project


def neighbours(project: Project, frame: int, k: int) -> range:
    """Frames `frame - k .. frame + k` within the source's frames (ProjectError for k < 0)."""
    if k < 0:
        raise _missing("Re-fit neighbours", f"k = {k}: expected a number of frames >= 0 on each side")
    count = project.source.frame_count if project.source is not None and project.source.frame_count else frame + 1
    return range(max(0, frame - k), min(count - 1, frame + k) + 1)


def with_unsure_px(project: Project, unsure_px: float) -> Project:
    """The residual over which a fitted frame is unsure (pixels > 0), kept in the fit record."""
    if not (math.isfinite(unsure_px) and unsure_px > 0):
        raise ProjectError(f"unsure px = {unsure_px:g}: expected a number of pixels > 0")
    section = section_of(project)
    return with_section(project, replace(section, fit=replace(section.fit or FitRecord(), unsure_px=float(unsure_px))))
