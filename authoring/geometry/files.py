"""JSON files of the geometry tools: POINTS.json, CAMERA.json, MATCHES.json and the triangulated XYZ.

Formats (metres and pixels; image origin top-left, v down):

- POINTS.json: ``{"image_size": [W, H], "points": [{"xyz": [x, y, z], "uv": [u, v]}, ...]}``
- CAMERA.json: the camera (`Camera.to_json`: image_size, fov_deg, principal_point, euler_deg, position,
  pixel_aspect (fy / fx; 1 where absent), distortion, K, R, t, opencv) plus, after calibration, its report (`Calibration.report_json`: rms_px,
  residuals_px, uncertainty, covariance, ...), or after `calibrate-import` its file's own numbers
  (``imported_from``: `authoring.geometry.file_numbers`). Reading uses the paper's parameters when present (and
  checks that K, R, t agree with them), otherwise K, R, t and image_size (fy / fx of K is the pixel
  aspect). ``distortion`` is OpenCV's vector (k1, k2, p1, p2[, k3[, k4, k5, k6]]: 4, 5 or 8 numbers) or
  an object of those names ({"k1": ..., "k2": ...}; absent ones are 0).
- MATCHES.json: ``{"matches": [{"left": [u, v], "right": [u, v]}, ...]}``
- XYZ.json: ``{"points": [{"xyz": [x, y, z], "reprojection_px": [el, er]}, ...]}``

Writes are atomic (temporary file in the same folder, fsync, rename): `write_text_atomic`.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from authoring.errors import CalibrationError
from authoring.geometry.camera import Camera
from authoring.geometry.checks import check_image_size
from authoring.geometry.parameter_vector import DISPLAY_NAMES, ParameterCovariance
from authoring.geometry.projection import DISTORTION_NAMES
from protocol.schema import load_json, show_value

__all__ = [
    "OPENCV_DISTORTION_LENGTHS",
    "camera_from_json",
    "covariance_from_json",
    "read_camera",
    "read_json",
    "read_matches",
    "read_points",
    "write_json",
    "write_json_atomic",
    "write_text_atomic",
]

Array = NDArray[np.float64]

# K, R, t written next to the paper's parameters must agree with them to this tolerance.
_AGREE = 1e-6
# The lengths of OpenCV's distortion vector this model holds (OpenCV's 12- and 14-coefficient thin-prism
# and tilt models it does not).
OPENCV_DISTORTION_LENGTHS = (4, 5, 8)


def read_json(path: str | os.PathLike[str], what: str) -> Any:
    """Parse a JSON file, or `CalibrationError` naming the file and the problem (bounded as
    `protocol.schema.files.load_json` reads: size, UTF-8, nesting, finite numbers)."""
    return load_json(Path(path), f"reading {what}", error=CalibrationError)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write a text file so that a crash leaves either the old file or the new one, never half of one:
    a temporary file in the same folder, fsync, rename over the target, fsync of the folder."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def write_json_atomic(path: str | os.PathLike[str], obj: Any) -> None:
    """`write_text_atomic` of indented JSON (NaN and infinity refused: they are not JSON)."""
    write_text_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def write_json(path: str | os.PathLike[str], obj: Any, what: str) -> None:
    """`write_json_atomic`, with failures as `CalibrationError` naming the file."""
    try:
        write_json_atomic(path, obj)
    except (OSError, ValueError) as exc:
        raise CalibrationError(f"writing {what} {str(path)!r}: {exc}") from exc


def _array(obj: Any, key: str, shape: tuple[int, ...], where: str) -> Array:
    if not isinstance(obj, dict) or key not in obj:
        raise CalibrationError(f"{where}: missing {key!r}")
    try:
        arr = np.asarray(obj[key], dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise CalibrationError(
            f"{where}: {key} = {show_value(obj[key])}: expected numbers of shape {list(shape)}"
        ) from exc
    if arr.shape != shape:
        raise CalibrationError(f"{where}: {key} has shape {list(arr.shape)}: expected {list(shape)}")
    return arr


def _list_of_objects(obj: Any, key: str, where: str) -> list[Any]:
    if not isinstance(obj, dict) or not isinstance(obj.get(key), list):
        raise CalibrationError(f"{where}: expected an object with a list {key!r}")
    items: list[Any] = obj[key]
    return items


def _known_keys(obj: Any, allowed: frozenset[str], where: str) -> None:
    """CalibrationError naming a key the file format does not have (a misspelt key is never ignored)."""
    if isinstance(obj, dict):
        unknown = sorted(set(obj) - allowed)
        if unknown:
            raise CalibrationError(f"{where}: unknown key {unknown[0]!r}; allowed keys: {', '.join(sorted(allowed))}")


def read_points(path: str | os.PathLike[str]) -> tuple[tuple[int, int], Array, Array]:
    """POINTS.json -> (image_size, xyz (N, 3), uv (N, 2))."""
    where = f"points file {str(path)!r}"
    obj = read_json(path, "points file")
    if not isinstance(obj, dict) or "image_size" not in obj:
        raise CalibrationError(f"{where}: missing 'image_size' ([W, H] in pixels)")
    _known_keys(obj, frozenset({"image_size", "points"}), where)
    size = check_image_size(obj["image_size"], where)
    items = _list_of_objects(obj, "points", where)
    for i, item in enumerate(items):
        _known_keys(item, frozenset({"name", "xyz", "uv"}), f"{where} point {i}")
    xyz = np.array([_array(p, "xyz", (3,), f"{where} point {i}") for i, p in enumerate(items)]).reshape(-1, 3)
    uv = np.array([_array(p, "uv", (2,), f"{where} point {i}") for i, p in enumerate(items)]).reshape(-1, 2)
    return size, xyz, uv


def read_matches(path: str | os.PathLike[str]) -> tuple[Array, Array]:
    """MATCHES.json -> (uv_left (N, 2), uv_right (N, 2))."""
    where = f"matches file {str(path)!r}"
    obj = read_json(path, "matches file")
    _known_keys(obj, frozenset({"matches"}), where)
    items = _list_of_objects(obj, "matches", where)
    for i, item in enumerate(items):
        _known_keys(item, frozenset({"name", "left", "right"}), f"{where} match {i}")
    if not items:
        raise CalibrationError(
            f"{where}: 'matches' is empty: expected at least one {{'left': [u, v], 'right': [u, v]}}"
        )
    left = np.array([_array(m, "left", (2,), f"{where} match {i}") for i, m in enumerate(items)])
    right = np.array([_array(m, "right", (2,), f"{where} match {i}") for i, m in enumerate(items)])
    return left, right


def _distortion(obj: dict[str, Any], where: str) -> dict[str, float]:
    """CAMERA.json's ``distortion``: OpenCV's vector (4, 5 or 8 numbers: k1 k2 p1 p2 [k3 [k4 k5 k6]]) or an
    object of named coefficients (the older {"k1", "k2"} among them); missing coefficients are 0."""
    distortion = obj.get("distortion", {})
    allowed = "OpenCV's vector [k1, k2, p1, p2, k3] (4, 5 or 8 numbers, k4 k5 k6 last) or {'k1': ..., 'k2': ...}"
    if isinstance(distortion, list):
        if len(distortion) not in OPENCV_DISTORTION_LENGTHS:
            raise CalibrationError(f"{where}: distortion has {len(distortion)} numbers: expected {allowed}")
        values = _array(obj, "distortion", (len(distortion),), where)
        named = dict(zip(DISTORTION_NAMES, values.tolist(), strict=False))
    elif isinstance(distortion, dict) and not set(distortion) - set(DISTORTION_NAMES):
        named = {name: float(_array(distortion, name, (), f"{where} distortion")) for name in distortion}
    else:
        raise CalibrationError(f"{where}: distortion = {show_value(distortion)}: expected {allowed}")
    for name, value in named.items():
        if not np.isfinite(value):
            raise CalibrationError(f"{where}: distortion {name} = {value!r}: expected a finite number")
    return named


def camera_from_json(obj: Any, where: str) -> Camera:
    """A `Camera` from a CAMERA.json object (see the module docstring)."""
    if not isinstance(obj, dict) or "image_size" not in obj:
        raise CalibrationError(f"{where}: missing 'image_size' ([W, H] in pixels)")
    size = check_image_size(obj["image_size"], where)
    distortion = _distortion(obj, where)
    paper_keys = ("fov_deg", "principal_point", "euler_deg", "position")
    if all(key in obj for key in paper_keys):
        aspect = float(_array(obj, "pixel_aspect", (), where)) if "pixel_aspect" in obj else 1.0
        camera = Camera(
            image_size=size,
            fov_deg=float(_array(obj, "fov_deg", (), where)),
            principal_point=tuple(_array(obj, "principal_point", (2,), where)),
            euler_deg=tuple(_array(obj, "euler_deg", (3,), where)),
            position=tuple(_array(obj, "position", (3,), where)),
            pixel_aspect=aspect,
            **distortion,
        )
        for key, value in (("K", camera.K), ("R", camera.R), ("t", camera.t)):
            if key in obj:
                given = _array(obj, key, value.shape, where)
                if np.abs(given - value).max() > _AGREE * max(1.0, float(np.abs(value).max())):
                    raise CalibrationError(
                        f"{where}: {key} = {given.tolist()} disagrees with fov_deg, principal_point, euler_deg, "
                        f"pixel_aspect and position (which give {np.round(value, 9).tolist()}): remove one or make "
                        "them agree"
                    )
        return camera
    if all(key in obj for key in ("K", "R", "t")):
        camera = Camera.from_krt(
            _array(obj, "K", (3, 3), where),
            _array(obj, "R", (3, 3), where),
            _array(obj, "t", (3,), where),
            image_size=size,
            distortion=[distortion.get(name, 0.0) for name in DISTORTION_NAMES],
        )
        if "pixel_aspect" in obj and abs(float(_array(obj, "pixel_aspect", (), where)) - camera.pixel_aspect) > _AGREE:
            raise CalibrationError(
                f"{where}: pixel_aspect = {obj['pixel_aspect']!r} disagrees with K's fy / fx = "
                f"{camera.pixel_aspect:.9g}: remove one or make them agree"
            )
        return camera
    raise CalibrationError(f"{where}: expected either {', '.join(paper_keys)} or K, R, t (with image_size)")


def covariance_from_json(obj: Any, where: str) -> ParameterCovariance | None:
    """The calibration's parameter covariance of a CAMERA.json object, or None where it has none."""
    cov = obj.get("covariance") if isinstance(obj, dict) else None
    if cov is None:
        return None
    names = cov.get("parameters") if isinstance(cov, dict) else None
    if not isinstance(names, list) or not names or any(name not in DISPLAY_NAMES for name in names):
        raise CalibrationError(
            f"{where}: covariance.parameters = {names!r}: expected names from {', '.join(DISPLAY_NAMES)}"
        )
    matrix = _array(cov, "matrix", (len(names), len(names)), f"{where} covariance")
    return ParameterCovariance(names=tuple(names), matrix=matrix)


def read_camera(path: str | os.PathLike[str]) -> tuple[Camera, ParameterCovariance | None]:
    """CAMERA.json -> (camera, its parameter covariance or None)."""
    where = f"camera file {str(path)!r}"
    obj = read_json(path, "camera file")
    return camera_from_json(obj, where), covariance_from_json(obj, where)
