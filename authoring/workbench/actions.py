"""The workbench's actions on a project: source movie, calibration matches and cameras, feature marks.

Each is a pure function `Project -> Project` (or a result beside it) that calls the library
functions the `authoring` commands call: the GUI adds no logic of its own, and every GUI action has
its command (named in each docstring). Pose and key actions are in `authoring.workbench.posing`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import AuthoringError, ProjectError
from authoring.geometry.calibration import Calibration, CalibrationOptions, calibrate
from authoring.geometry.camera import Camera
from authoring.geometry.files import covariance_from_json
from authoring.geometry.parameter_vector import ParameterCovariance
from authoring.geometry.stereo_error import StereoErrorPrediction, predicted_stereo_error
from authoring.media import StereoMovie, open_movie
from authoring.project import Correspondences, Project, SourceMovie
from authoring.tracking.features import Trajectory, feature_points, sample_trajectory
from authoring.tracking.frames import GrayFrameSource
from authoring.tracking.marks import EYES, Eye, Mark
from authoring.tracking.propagate import PropagationOptions, propagate_mark

__all__ = [
    "add_match",
    "calibrate_eye",
    "calibration_record",
    "cameras_of",
    "mark",
    "open_source",
    "other_eye",
    "propagate",
    "remove_match",
    "source_for",
    "stereo_prediction",
    "trajectories",
    "unmark",
]


def other_eye(eye: Eye) -> Eye:
    return "right" if eye == "left" else "left"


# ---- the source movie (authoring project source) --------------------------------------------------
def source_for(
    spec: str, *, catalog: str | None = None, layout: str | None = None,
    project_path: str | os.PathLike[str] = "project.json",
) -> tuple[SourceMovie, StereoMovie]:  # fmt: skip
    """The project's source entry for movie `spec` (an id with `catalog`), opened to read its facts.

    Paths are stored as given and read relative to the project file's folder.
    """
    base = Path(project_path).parent
    where = Path(spec) if Path(spec).is_absolute() or catalog is not None else base / spec
    folder = None if catalog is None else (Path(catalog) if Path(catalog).is_absolute() else base / catalog)
    movie = open_movie(spec if catalog is not None else where, catalog=folder, layout=layout)  # type: ignore[arg-type]
    info = movie.info
    source = SourceMovie(movie=spec, layout=layout, catalog=catalog, fps=float(info.fps), frame_count=info.frame_count,
                         image_size=info.eye_size)  # fmt: skip
    return source, movie


def open_source(project: Project, project_path: str | os.PathLike[str]) -> StereoMovie:
    """The project's source movie, opened (ProjectError where the project has none)."""
    if project.source is None or project.source.movie is None:
        raise ProjectError(f"project {str(project_path)!r} has no source movie: set one (authoring project source)")
    catalog = project.catalog_path(project_path)
    spec = project.source.movie if catalog is not None else project.source_path(project_path)
    return open_movie(spec, catalog=catalog, layout=project.source.layout)  # type: ignore[arg-type]


# ---- calibration (authoring project match / unmatch, authoring calibrate --project) ----------------
def _image_size(project: Project, eye: Eye, image_size: tuple[int, int] | None) -> tuple[int, int]:
    if image_size is not None:
        return image_size
    if eye in project.correspondences:
        return project.correspondences[eye].image_size
    if project.source is not None and project.source.image_size is not None:
        return project.source.image_size
    raise ProjectError(
        "a calibration match needs the image size: set the source movie first (authoring project source)"
    )


def add_match(
    project: Project, eye: Eye, xyz: ArrayLike, uv: ArrayLike, image_size: tuple[int, int] | None = None
) -> Project:
    """One more 2D-3D match (`xyz` metres, `uv` pixels) of `eye`'s calibration (`project match`)."""
    point, pixel = np.asarray(xyz, dtype=np.float64).reshape(3), np.asarray(uv, dtype=np.float64).reshape(2)
    if not (np.all(np.isfinite(point)) and np.all(np.isfinite(pixel))):
        raise ProjectError(f"match {point.tolist()} -> {pixel.tolist()}: expected finite metres and pixels")
    size = _image_size(project, eye, image_size)
    old = project.correspondences.get(eye)
    if old is not None and old.image_size != size:
        raise ProjectError(
            f"{eye} matches are of a {old.image_size[0]}x{old.image_size[1]} image, not {size[0]}x{size[1]}"
        )
    xyz_all = point[None] if old is None else np.vstack([old.xyz, point])
    uv_all = pixel[None] if old is None else np.vstack([old.uv, pixel])
    return project.with_correspondences(eye, Correspondences(image_size=size, xyz=xyz_all, uv=uv_all))


def remove_match(project: Project, eye: Eye, index: int) -> Project:
    """Without match `index` (0-based, in the order added) of `eye` (`project unmatch`)."""
    old = project.correspondences.get(eye)
    count = 0 if old is None else len(old.xyz)
    if old is None or not 0 <= index < count:
        raise ProjectError(f"{eye} match {index}: expected 0..{count - 1}" if count else f"{eye} has no matches")
    keep = np.arange(count) != index
    return project.with_correspondences(
        eye, Correspondences(image_size=old.image_size, xyz=old.xyz[keep], uv=old.uv[keep])
    )


def stereo_prediction(
    this: Calibration, other: Camera, other_cov: ParameterCovariance | None, eye: Eye, centre: NDArray[np.float64],
    noise_px: float,
) -> StereoErrorPrediction:  # fmt: skip
    """The pair's predicted 3D error at `centre` for clicks of `noise_px`, `this` being `eye`'s camera."""
    pair = (this.camera, other) if eye != "right" else (other, this.camera)
    covs = (this.parameter_covariance, other_cov) if eye != "right" else (other_cov, this.parameter_covariance)
    return predicted_stereo_error(pair[0], pair[1], centre, click_noise_px=noise_px,
                                  left_covariance=covs[0], right_covariance=covs[1])  # fmt: skip


def calibration_record(result: Calibration, prediction: StereoErrorPrediction | None = None) -> dict[str, Any]:
    """CAMERA.json of a calibration: the camera, its report, and the stereo prediction if any."""
    out: dict[str, Any] = {**result.camera.to_json(), **result.report_json()}
    if prediction is not None:
        out["stereo_prediction"] = prediction.to_json()
    return out


def calibrate_eye(
    project: Project, eye: Eye, options: CalibrationOptions | None = None, *, click_noise_px: float = 0.5
) -> tuple[Project, Calibration, StereoErrorPrediction | None]:
    """Calibrate `eye` from its stored matches into the project, as `authoring calibrate --project`
    does: with the other eye calibrated, the pair's predicted 3D error at the object's centre too."""
    corr = project.correspondences.get(eye)
    if corr is None or not len(corr.xyz):
        raise ProjectError(f"calibrating the {eye} camera: no matches yet (click points, or authoring project match)")
    result = calibrate(corr.xyz, corr.uv, corr.image_size, options)
    prediction = None
    other = other_eye(eye)
    other_camera = project.camera(other)
    if other_camera is not None:
        cov = covariance_from_json(project.cameras[other], f"project camera {other!r}")
        centre = 0.5 * (corr.xyz.min(axis=0) + corr.xyz.max(axis=0))
        prediction = stereo_prediction(result, other_camera, cov, eye, centre, click_noise_px)
    return project.with_camera(eye, calibration_record(result, prediction)), result, prediction


def cameras_of(project: Project) -> tuple[Camera, Camera] | None:
    """Both calibrated cameras (left, right), or None until both eyes are calibrated."""
    left, right = project.camera("left"), project.camera("right")
    return None if left is None or right is None else (left, right)


# ---- features (authoring features mark / unmark / propagate) --------------------------------------
def mark(project: Project, feature: str, frame: int, eye: Eye, uv: tuple[float, float]) -> Project:
    """A manual mark of `feature` at `frame` in `eye`, replacing one there (`features mark`)."""
    return project.with_marks(project.marks.with_marks([Mark(feature=feature, frame=frame, eye=eye, uv=uv)]))


def unmark(project: Project, feature: str, frame: int | None = None, eye: Eye | None = None) -> Project:
    """Without the feature's marks at `frame` (all if None) in `eye` (both if None) (`features unmark`)."""
    return project.with_marks(project.marks.without(feature, frame, eye))


def propagate(
    project: Project, feature: str, start: int, stop: int, frames: GrayFrameSource, *,
    cameras: tuple[Camera, Camera] | None = None, options: PropagationOptions | None = None,
) -> tuple[Project, tuple[Mark, ...]]:  # fmt: skip
    """Lucas-Kanade propagation of the feature's marks at `start` to frames up to `stop`
    (`features propagate`); a person's manual marks are never overwritten. Returns the marks kept."""
    start_uv: dict[Eye, tuple[float, float]] = {}
    for eye in EYES:
        m = project.marks.get(feature, start, eye)
        if m is not None:
            start_uv[eye] = m.uv
    if not start_uv:
        raise ProjectError(f"features propagate: {feature!r} is not marked at frame {start}: mark it first")
    new = propagate_mark(feature, start, start_uv, stop, frames, cameras=cameras, options=options)
    manual = {m.key for m in project.marks.of(feature) if m.source == "manual"}
    kept = tuple(m for m in new if m.key not in manual)  # never overwrite a person's click
    return project.with_marks(project.marks.with_marks(kept)), kept


def trajectories(project: Project, frames: ArrayLike) -> dict[str, Trajectory | str]:
    """Each feature's spline sampled at `frames` and reprojected, or why it cannot be (a message):
    too few marks in both eyes, or no cameras yet."""
    cams = cameras_of(project)
    out: dict[str, Trajectory | str] = {}
    for name in project.marks.features():
        if cams is None:
            out[name] = "calibrate both cameras to see its 3D trajectory"
            continue
        try:
            points = feature_points(project.marks, name, *cams)
            out[name] = sample_trajectory(points, frames, *cams, spline=project.spline_of(name))
        except AuthoringError as exc:
            out[name] = str(exc)
    return out
