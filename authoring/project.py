"""The authoring project file: everything a person did, in one versioned JSON file saved atomically.

Schema (``schema_version`` 1)::

    {
      "format": "mirrorstim-authoring-project",
      "schema_version": 1,
      "source": {"movie": "take3.mkv", "layout": "separate", "catalog": null, "fps": 50.0,
                 "frame_count": 500, "image_size": [768, 288]} | null,
      "cameras": {"left": CAMERA.json object, "right": ...},              # either may be absent
      "correspondences": {"left": {"image_size": [W, H], "points": [{"xyz": [...], "uv": [...]}]}, ...},
      "features": {"index_tip": {"spline": "pchip",
                                 "marks": [{"frame": 12, "eye": "left", "uv": [u, v],
                                            "source": "manual", "trusted": true, "note": ""}]}},
      "animation": {}                                                   # opaque, see below
    }

Paths (``source.movie``, ``source.catalog``) are stored as given; relative ones are relative to the
project file's folder (`Project.source_path`). With ``catalog`` set, ``movie`` is a stimulus id in it. ``animation`` is reserved for the keyframing and animation tools (keyframes,
DOF tracks, warps): this module keeps it as an opaque JSON object, round-tripped unchanged, so those
tools can define its content without a schema change here.

Versions: a file of a newer ``schema_version`` than this code knows is refused (upgrade mirrorstim);
an older one is upgraded in memory through `MIGRATIONS` (version n -> n + 1 functions) and saved in
the current version on the next save; a version with no migration path is refused. Version 2 added
``source.catalog`` (version 1 files read unchanged). Unknown keys are
errors naming the key, so a typo is never silently dropped.

Saving writes a temporary file next to the target, fsyncs it, renames it over the target and fsyncs
the folder: a crash leaves the old file or the new one, never a half-written one.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from authoring.errors import AuthoringError, ProjectError
from authoring.geometry.camera import Camera
from authoring.geometry.files import camera_from_json
from authoring.tracking.marks import EYES, Eye, Mark, MarkSet
from authoring.tracking.spline import SPLINE_KINDS, SplineKind
from protocol.util.atomic_files import write_atomic
from protocol.util.json_files import dumps, read_json

__all__ = [
    "CURRENT_VERSION",
    "FORMAT",
    "MIGRATIONS",
    "Correspondences",
    "Project",
    "SourceMovie",
    "from_json",
    "load",
    "load_or_new",
    "save",
    "to_json",
]

logger = logging.getLogger(__name__)

FORMAT = "mirrorstim-authoring-project"
CURRENT_VERSION = 2
# schema_version n -> a function turning a version-n object into a version n + 1 object.
MIGRATIONS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {
    1: lambda obj: obj,  # 2 added the optional source.catalog
}

_TOP_KEYS = {"format", "schema_version", "source", "cameras", "correspondences", "features", "animation"}
_SOURCE_KEYS = {"movie", "layout", "catalog", "fps", "frame_count", "image_size"}
_MARK_KEYS = {"frame", "eye", "uv", "source", "trusted", "note"}


@dataclass(frozen=True, slots=True, kw_only=True)
class SourceMovie:
    """The stereo recording the project works on: a movie or manifest, or an id in ``catalog``."""

    movie: str | None = None
    layout: str | None = None
    catalog: str | None = None
    fps: float | None = None
    frame_count: int | None = None
    image_size: tuple[int, int] | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Correspondences:
    """One camera's clicked calibration matches: xyz (N, 3) metres <-> uv (N, 2) pixels."""

    image_size: tuple[int, int]
    xyz: NDArray[np.float64]
    uv: NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class Project:
    """An authoring project. ``cameras`` maps an eye to its CAMERA.json object (camera and report);
    ``animation`` is opaque here. Treat the mappings as read-only: use the ``with_*`` methods."""

    source: SourceMovie | None = None
    cameras: Mapping[Eye, Mapping[str, Any]] = field(default_factory=dict)
    correspondences: Mapping[Eye, Correspondences] = field(default_factory=dict)
    marks: MarkSet = field(default_factory=MarkSet)
    splines: Mapping[str, SplineKind] = field(default_factory=dict)
    animation: Mapping[str, Any] = field(default_factory=dict)

    def camera(self, eye: Eye) -> Camera | None:
        obj = self.cameras.get(eye)
        return None if obj is None else camera_from_json(obj, f"project camera {eye!r}")

    def spline_of(self, feature: str) -> SplineKind:
        return self.splines.get(feature, "pchip")

    def with_camera(self, eye: Eye, camera_json: Mapping[str, Any]) -> Project:
        camera_from_json(camera_json, f"project camera {eye!r}")
        return replace(self, cameras={**self.cameras, eye: dict(camera_json)})

    def with_source(self, source: SourceMovie | None) -> Project:
        return replace(self, source=source)

    def with_correspondences(self, eye: Eye, value: Correspondences) -> Project:
        return replace(self, correspondences={**self.correspondences, eye: value})

    def with_marks(self, marks: MarkSet) -> Project:
        return replace(self, marks=marks)

    def with_spline(self, feature: str, kind: SplineKind) -> Project:
        return replace(self, splines={**self.splines, feature: kind})

    def source_path(self, project_path: str | os.PathLike[str]) -> Path | None:
        """The source movie's path (None for none, or for a catalog id: see `catalog_path`)."""
        if self.source is None or self.source.movie is None or self.source.catalog is not None:
            return None
        movie = Path(self.source.movie)
        return movie if movie.is_absolute() else Path(project_path).parent / movie

    def catalog_path(self, project_path: str | os.PathLike[str]) -> Path | None:
        """The catalog folder the source movie's id is in (None where the source is a file)."""
        if self.source is None or self.source.catalog is None:
            return None
        folder = Path(self.source.catalog)
        return folder if folder.is_absolute() else Path(project_path).parent / folder


def _need(cond: bool, where: str, message: str) -> None:
    if not cond:
        raise ProjectError(f"{where}: {message}")


def _keys(obj: Any, allowed: set[str], where: str) -> dict[str, Any]:
    _need(isinstance(obj, dict), where, f"expected an object, got {type(obj).__name__}")
    unknown = sorted(set(obj) - allowed)
    _need(not unknown, where, f"unknown key {unknown[0]!r}: expected {', '.join(sorted(allowed))}" if unknown else "")
    return dict(obj)


def _eye_map(obj: Any, where: str) -> dict[Eye, Any]:
    return cast(dict[Eye, Any], _keys({} if obj is None else obj, set(EYES), where))


def _source_from_json(obj: Any, where: str) -> SourceMovie | None:
    if obj is None:
        return None
    d = _keys(obj, _SOURCE_KEYS, where)
    size = d.get("image_size")
    size_ok = isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) and v > 0 for v in size)
    _need(size is None or size_ok, where, f"image_size = {size!r}: expected [W, H], two positive integers")
    fps = d.get("fps")
    _need(
        fps is None or (isinstance(fps, (int, float)) and fps > 0), where, f"fps = {fps!r}: expected a positive number"
    )
    count = d.get("frame_count")
    _need(
        count is None or (isinstance(count, int) and count >= 0),
        where,
        f"frame_count = {count!r}: expected an integer >= 0",
    )
    for key in ("movie", "layout", "catalog"):
        _need(d.get(key) is None or isinstance(d[key], str), where, f"{key} = {d.get(key)!r}: expected a string")
    return SourceMovie(
        movie=d.get("movie"),
        layout=d.get("layout"),
        catalog=d.get("catalog"),
        fps=None if fps is None else float(fps),
        frame_count=count,
        image_size=None if size is None else (size[0], size[1]),
    )


def _correspondences_from_json(obj: Any, where: str) -> Correspondences:
    d = _keys(obj, {"image_size", "points"}, where)
    size: Any = d.get("image_size")
    _need(
        isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) for v in size),
        where,
        f"image_size = {size!r}: expected [W, H]",
    )
    points: Any = d.get("points")
    _need(isinstance(points, list), where, "points: expected a list of {'xyz': [x, y, z], 'uv': [u, v]}")
    try:
        xyz = np.array([p["xyz"] for p in points], dtype=np.float64).reshape(-1, 3)
        uv_all = np.array([p["uv"] for p in points], dtype=np.float64).reshape(-1, 2)
    except (KeyError, TypeError, ValueError) as exc:
        raise ProjectError(f"{where}: points: expected a list of {{'xyz': [x, y, z], 'uv': [u, v]}} ({exc})") from exc
    _need(len(xyz) == len(uv_all) == len(points), where, "every point needs 3 xyz and 2 uv numbers")
    return Correspondences(image_size=(size[0], size[1]), xyz=xyz, uv=uv_all)


def _features_from_json(obj: Any, where: str) -> tuple[MarkSet, dict[str, SplineKind]]:
    _need(isinstance(obj, dict), where, "expected an object of features")
    marks: list[Mark] = []
    splines: dict[str, SplineKind] = {}
    for name, entry in obj.items():
        here = f"{where} {name!r}"
        d = _keys(entry, {"spline", "marks"}, here)
        kind = d.get("spline", "pchip")
        _need(kind in SPLINE_KINDS, here, f"spline = {kind!r}: expected one of {', '.join(SPLINE_KINDS)}")
        splines[name] = kind
        _need(isinstance(d.get("marks", []), list), here, "marks: expected a list")
        for i, m in enumerate(d.get("marks", [])):
            md = _keys(m, _MARK_KEYS, f"{here} mark {i}")
            uv: Any = md.get("uv")
            frame: Any = md.get("frame")
            eye: Any = md.get("eye")
            _need(isinstance(uv, list) and len(uv) == 2, f"{here} mark {i}", f"uv = {uv!r}: expected [u, v]")
            try:
                marks.append(
                    Mark(
                        feature=name,
                        frame=frame,
                        eye=eye,
                        uv=(uv[0], uv[1]),
                        source=md.get("source", "manual"),
                        trusted=bool(md.get("trusted", True)),
                        note=str(md.get("note", "")),
                    )
                )
            except AuthoringError as exc:
                raise ProjectError(f"{here} mark {i}: {exc}") from exc
    try:
        return MarkSet(marks=tuple(marks)), splines
    except AuthoringError as exc:
        raise ProjectError(f"{where}: {exc}") from exc


def _upgrade(obj: dict[str, Any], where: str) -> dict[str, Any]:
    version: Any = obj.get("schema_version")
    _need(
        isinstance(version, int) and not isinstance(version, bool),
        where,
        f"schema_version = {version!r}: expected an integer (this mirrorstim writes {CURRENT_VERSION})",
    )
    _need(
        version <= CURRENT_VERSION,
        where,
        f"schema_version {version} is newer than this mirrorstim reads (up to {CURRENT_VERSION}): upgrade mirrorstim",
    )
    while version < CURRENT_VERSION:
        _need(
            version in MIGRATIONS,
            where,
            f"schema_version {version} cannot be read: this mirrorstim upgrades versions "
            f"{sorted(MIGRATIONS) or 'none'} to {CURRENT_VERSION}",
        )
        obj = MIGRATIONS[version](obj)
        version += 1
        obj["schema_version"] = version
        logger.info("%s: upgraded in memory to schema_version %d", where, version)
    return obj


def from_json(obj: Any, where: str = "project") -> Project:
    """A `Project` from its JSON object (any supported version)."""
    _need(isinstance(obj, dict), where, "expected a JSON object")
    _need(
        obj.get("format") == FORMAT, where, f"format = {obj.get('format')!r}: expected {FORMAT!r} (not a project file?)"
    )
    obj = _upgrade(dict(obj), where)
    d = _keys(obj, _TOP_KEYS, where)
    cameras = _eye_map(d.get("cameras"), f"{where} cameras")
    for eye, cam in cameras.items():
        try:
            camera_from_json(cam, f"{where} camera {eye!r}")
        except AuthoringError as exc:
            raise ProjectError(str(exc)) from exc
    corr = {
        eye: _correspondences_from_json(c, f"{where} correspondences {eye!r}")
        for eye, c in _eye_map(d.get("correspondences"), f"{where} correspondences").items()
    }
    marks, splines = _features_from_json(d.get("features", {}), f"{where} features")
    animation = d.get("animation", {})
    _need(isinstance(animation, dict), where, f"animation: expected an object, got {type(animation).__name__}")
    return Project(
        source=_source_from_json(d.get("source"), f"{where} source"),
        cameras=cameras,
        correspondences=corr,
        marks=marks,
        splines=splines,
        animation=animation,
    )


def to_json(project: Project) -> dict[str, Any]:
    """The current-version JSON object of a project."""
    features: dict[str, Any] = {}
    for name in sorted(set(project.marks.features()) | set(project.splines)):
        features[name] = {
            "spline": project.spline_of(name),
            "marks": [
                {
                    "frame": m.frame,
                    "eye": m.eye,
                    "uv": list(m.uv),
                    "source": m.source,
                    "trusted": m.trusted,
                    "note": m.note,
                }
                for m in project.marks.of(name)
            ],
        }
    src = project.source
    return {
        "format": FORMAT,
        "schema_version": CURRENT_VERSION,
        "source": None
        if src is None
        else {
            "movie": src.movie,
            "layout": src.layout,
            "catalog": src.catalog,
            "fps": src.fps,
            "frame_count": src.frame_count,
            "image_size": None if src.image_size is None else list(src.image_size),
        },
        "cameras": {eye: dict(obj) for eye, obj in sorted(project.cameras.items())},
        "correspondences": {
            eye: {
                "image_size": list(c.image_size),
                "points": [{"xyz": x.tolist(), "uv": u.tolist()} for x, u in zip(c.xyz, c.uv, strict=True)],
            }
            for eye, c in sorted(project.correspondences.items())
        },
        "features": features,
        "animation": dict(project.animation),
    }


def load(path: str | os.PathLike[str]) -> Project:
    """Read a project file, or `ProjectError` saying what is wrong with it."""
    obj = read_json(path, "project file", error=ProjectError)
    return from_json(obj, f"project {str(path)!r}")


def load_or_new(path: str | os.PathLike[str]) -> tuple[Project, bool]:
    """The project at ``path``, or a new empty one where no file exists; the flag says it is new."""
    if not Path(path).exists():
        return Project(), True
    return load(path), False


def save(project: Project, path: str | os.PathLike[str]) -> None:
    """Write the project atomically (temporary file, fsync, rename, fsync of the folder)."""
    try:
        write_atomic(path, dumps(to_json(project)) + "\n")
    except (OSError, ValueError) as exc:
        raise ProjectError(f"saving project {str(path)!r}: {exc}") from exc
