"""Calibrations of other tools in and out: OpenCV's FileStorage (YAML, JSON) and Anipose's calibration.toml.

- OpenCV FileStorage, as ``cv2.FileStorage`` writes it: a stereo pair after ``cv2.stereoCalibrate``
  (``K1``, ``D1``, ``K2``, ``D2``, ``R``, ``T``: the right camera is ``X_right = R X_left + T``, the left
  camera the world frame), or one camera (``camera_matrix``, ``distortion_coefficients``, optionally
  ``R`` (3x3, or a 3x1 Rodrigues vector) and ``T``, world to camera; without them the camera is the
  world frame). The image size is ``image_width`` / ``image_height`` or ``image_size`` [W, H] where the
  file has it, else the caller's (``--image-size``). What this module writes also keeps the left camera's
  own pose (``R_world_to_left``, ``T_world_to_left``) where it is not the world frame, so a pair goes out
  and comes back where it was.
- Anipose (aniposelib's ``CameraGroup.dump``): one table per camera, ``[cam_0]``, ``[cam_1]``, ... with
  ``name``, ``size`` [W, H], ``matrix`` (3x3), ``distortions`` (OpenCV's vector), ``rotation``
  (Rodrigues, world to camera) and ``translation``; a ``[metadata]`` table is kept out of the cameras.
  Anipose's fisheye cameras (``fisheye = true``) use another lens model and are refused.

Translations are in the file's length unit: ``length_unit_m`` metres each (1 for metres, 0.001 where the
calibration board was measured in millimetres, as Anipose's usually is). Every camera goes through
`Camera.from_krt`, which checks K (no skew, a pixel aspect fy / fx within bounds), R and the distortion.
Every refusal is a `CalibrationError` naming the file and the field and saying what is allowed.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import tomli_w
from numpy.typing import NDArray

from authoring.errors import CalibrationError
from authoring.geometry.camera import Camera
from authoring.geometry.checks import check_image_size
from authoring.geometry.file_numbers import FileNumbers, SourceFormat, numbers_of
from authoring.geometry.files import OPENCV_DISTORTION_LENGTHS, write_text_atomic

__all__ = [
    "FORMATS",
    "MAX_CALIBRATION_BYTES",
    "NamedCamera",
    "format_of",
    "read_foreign",
    "write_foreign",
]

Array = NDArray[np.float64]
MAX_CALIBRATION_BYTES = 1 << 20  # a calibration file of a few cameras is a few kB
MAX_CAMERAS = 64
FORMATS: dict[str, str] = {".yml": "opencv", ".yaml": "opencv", ".json": "opencv", ".toml": "anipose"}
_STEREO_KEYS = ("K1", "D1", "K2", "D2", "R", "T")
_SINGLE_KEYS = ("camera_matrix", "distortion_coefficients")


@dataclass(frozen=True, slots=True, kw_only=True)
class NamedCamera:
    """A camera and the name its file gives it (``left`` / ``right`` for an OpenCV pair), with the file's
    own numbers for it where it was read from one (`authoring.geometry.file_numbers`)."""

    name: str
    camera: Camera
    numbers: FileNumbers | None = None


def format_of(path: str | os.PathLike[str], what: str) -> str:
    """``"opencv"`` or ``"anipose"`` from the file's extension, or `CalibrationError` naming the allowed ones."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise CalibrationError(
            f"{what} {str(path)!r}: extension {suffix or '(none)'!r}: expected .yml, .yaml or .json (OpenCV "
            "FileStorage) or .toml (Anipose calibration.toml)"
        )
    return FORMATS[suffix]


def _read_text(path: Path, where: str) -> str:
    try:
        size = path.stat().st_size
        if size > MAX_CALIBRATION_BYTES:
            raise CalibrationError(f"{where}: {size} bytes: expected a calibration file of at most 1 MiB")
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise CalibrationError(f"{where}: not UTF-8 text: expected OpenCV FileStorage YAML or JSON") from None
    except OSError as exc:
        raise CalibrationError(f"{where}: cannot read ({exc.strerror or exc})") from None


def _matrix(value: Any, shapes: tuple[tuple[int, ...], ...], where: str, field: str, allowed: str) -> Array:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.ndim == 2 and 1 in arr.shape and (arr.size,) in shapes:  # OpenCV's column (or row) vector
        arr = arr.reshape(-1)
    if arr.shape not in shapes or not np.all(np.isfinite(arr)):
        raise CalibrationError(f"{where}: {field} = {_show(value)}: expected {allowed} (finite numbers)")
    return arr


def _show(value: Any) -> str:
    text = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    return text if len(text) <= 100 else text[:97] + "..."


def _distortion(value: Any, where: str, field: str) -> Array:
    lengths = tuple((n,) for n in OPENCV_DISTORTION_LENGTHS)
    return _matrix(value, lengths, where, field, "OpenCV's distortion vector of 4, 5 or 8 numbers (k1 k2 p1 p2 k3 ...)")


def _rotation(value: Any, where: str, field: str) -> Array:
    arr = _matrix(value, ((3, 3), (3,)), where, field, "a 3x3 rotation matrix or a Rodrigues vector of 3")
    return np.asarray(cv2.Rodrigues(arr)[0], dtype=float) if arr.shape == (3,) else arr


def _camera(k: Array, r: Array, t: Array, size: tuple[int, int], dist: Array, where: str, name: str) -> Camera:
    try:
        return Camera.from_krt(k, r, t, image_size=size, distortion=dist)
    except CalibrationError as exc:
        raise CalibrationError(f"{where}: camera {name!r}: {exc}") from None


# ---- OpenCV FileStorage -------------------------------------------------------------------------------
def _node(storage: cv2.FileStorage, key: str) -> Any:
    node = storage.getNode(key)
    if node.empty() or node.isNone():
        return None
    if node.isSeq():
        return [node.at(i).real() for i in range(node.size())]
    if node.isInt() or node.isReal():
        return node.real()
    return node.mat()


def _opencv_size(storage: cv2.FileStorage, image_size: tuple[int, int] | None, where: str) -> tuple[int, int]:
    width, height = _node(storage, "image_width"), _node(storage, "image_height")
    given = _node(storage, "image_size")
    if width is not None and height is not None:
        given = [width, height]
    if given is None:
        if image_size is None:
            raise CalibrationError(
                f"{where}: no image_width / image_height or image_size: give the cameras' size with --image-size W H"
            )
        return image_size
    values = np.asarray(given, dtype=float).reshape(-1).tolist()
    if len(values) != 2 or not all(math.isfinite(v) and v == int(v) for v in values):
        raise CalibrationError(f"{where}: image size = {_show(given)}: expected two integers W, H")
    return check_image_size([int(v) for v in values], where)


def _read_opencv(path: Path, image_size: tuple[int, int] | None, unit_m: float, where: str) -> list[NamedCamera]:
    text = _read_text(path, where)
    if not text.strip():
        raise CalibrationError(f"{where}: empty: expected OpenCV FileStorage YAML or JSON")
    try:
        storage = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    except (cv2.error, SystemError) as exc:  # OpenCV's parse error arrives as a SystemError caused by cv2.error
        cause = str(exc.__cause__ or exc).strip()
        reason = cause.splitlines()[-1].strip() if cause else "parse error"
        raise CalibrationError(f"{where}: OpenCV cannot read it as FileStorage YAML or JSON ({reason})") from None
    try:
        if not storage.root().isMap():
            raise CalibrationError(f"{where}: expected named entries (K1: ..., D1: ...), not a bare value or list")
        return _opencv_cameras(storage, image_size, unit_m, where, path.name)
    except cv2.error as exc:
        raise CalibrationError(f"{where}: OpenCV cannot read an entry ({str(exc).strip().splitlines()[-1]})") from None
    finally:
        storage.release()


def _opencv_cameras(
    storage: cv2.FileStorage, image_size: tuple[int, int] | None, unit_m: float, where: str, file: str
) -> list[NamedCamera]:
    if all(_node(storage, key) is not None for key in _STEREO_KEYS):
        size = _opencv_size(storage, image_size, where)
        r_world = _node(storage, "R_world_to_left")
        t_world = _node(storage, "T_world_to_left")
        r0 = np.eye(3) if r_world is None else _rotation(r_world, where, "R_world_to_left")
        t0 = np.zeros(3) if t_world is None else _matrix(t_world, ((3,),), where, "T_world_to_left", "3 numbers")
        r = _rotation(_node(storage, "R"), where, "R")
        t = _matrix(_node(storage, "T"), ((3,),), where, "T", "3 numbers")
        k1 = _matrix(_node(storage, "K1"), ((3, 3),), where, "K1", "a 3x3 camera matrix")
        k2 = _matrix(_node(storage, "K2"), ((3, 3),), where, "K2", "a 3x3 camera matrix")
        d1, d2 = _distortion(_node(storage, "D1"), where, "D1"), _distortion(_node(storage, "D2"), where, "D2")
        t0m = t0 * unit_m
        left = _camera(k1, r0, t0m, size, d1, where, "left")
        right = _camera(k2, r @ r0, r @ t0m + t * unit_m, size, d2, where, "right")
        raw = {key: _node(storage, key) for key in (*_STEREO_KEYS, "R_world_to_left", "T_world_to_left")}
        return [
            NamedCamera(name="left", camera=left, numbers=numbers_of(
                "opencv-stereo", file, "left", unit_m, left,
                K1=raw["K1"], D1=raw["D1"], R_world_to_left=r_world, T_world_to_left=t_world)),
            NamedCamera(name="right", camera=right, numbers=numbers_of(
                "opencv-stereo", file, "right", unit_m, right, K2=raw["K2"], D2=raw["D2"], R=raw["R"], T=raw["T"])),
        ]  # fmt: skip
    if all(_node(storage, key) is not None for key in _SINGLE_KEYS):
        size = _opencv_size(storage, image_size, where)
        k = _matrix(_node(storage, "camera_matrix"), ((3, 3),), where, "camera_matrix", "a 3x3 camera matrix")
        d = _distortion(_node(storage, "distortion_coefficients"), where, "distortion_coefficients")
        r_node, t_node = _node(storage, "R"), _node(storage, "T")
        r = np.eye(3) if r_node is None else _rotation(r_node, where, "R")
        t = np.zeros(3) if t_node is None else _matrix(t_node, ((3,),), where, "T", "3 numbers")
        camera = _camera(k, r, t * unit_m, size, d, where, "camera")
        numbers = numbers_of(
            "opencv", file, "camera", unit_m, camera, camera_matrix=_node(storage, "camera_matrix"),
            distortion_coefficients=_node(storage, "distortion_coefficients"), R=r_node, T=t_node,
        )  # fmt: skip
        return [NamedCamera(name="camera", camera=camera, numbers=numbers)]
    raise CalibrationError(
        f"{where}: expected OpenCV's stereo calibration ({', '.join(_STEREO_KEYS)}) or one camera "
        f"({', '.join(_SINGLE_KEYS)}[, R, T])"
    )


def _kept(named: NamedCamera, kind: SourceFormat, key: str, unit_m: float | None = None) -> Array | None:
    """The file's own value of `key` for a camera unchanged since it was imported from a file of this kind
    (and, for a translation, this length unit), else None: the caller computes it from the camera."""
    numbers = named.numbers
    if numbers is None or numbers.kind != kind or key not in numbers.numbers:
        return None
    if (unit_m is not None and numbers.length_unit_m != unit_m) or not numbers.describes(named.camera):
        return None
    try:
        value = numbers.array(key)
    except (TypeError, ValueError):
        return None
    return value if value.dtype == np.float64 and np.all(np.isfinite(value)) else None


def _exact_pair(left: NamedCamera, right: NamedCamera, unit_m: float) -> bool:
    """True where the two are the left and right cameras of one stereo file, both unchanged, same unit."""
    a, b = left.numbers, right.numbers
    return (
        a is not None and b is not None and a.file == b.file and (a.role, b.role) == ("left", "right")
        and _kept(left, "opencv-stereo", "K1", unit_m) is not None
        and _kept(right, "opencv-stereo", "T", unit_m) is not None
    )  # fmt: skip


def _write_opencv(path: Path, cameras: list[NamedCamera], unit_m: float) -> None:
    storage = cv2.FileStorage(path.name, cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    first = cameras[0].camera
    storage.write("image_width", first.image_size[0])
    storage.write("image_height", first.image_size[1])

    def either(named: NamedCamera, kind: SourceFormat, key: str, computed: Array, unit: float | None = None) -> None:
        kept = _kept(named, kind, key, unit)
        storage.write(key, computed if kept is None else kept)

    if len(cameras) == 1:
        one = cameras[0]
        either(one, "opencv", "camera_matrix", first.K)
        either(one, "opencv", "distortion_coefficients", first.to_opencv()["dist_coeffs"].reshape(-1, 1))
        either(one, "opencv", "R", first.R)
        either(one, "opencv", "T", (first.t / unit_m).reshape(3, 1), unit_m)
    else:
        left, right = first, cameras[1].camera
        either(cameras[0], "opencv-stereo", "K1", left.K)
        either(cameras[0], "opencv-stereo", "D1", left.to_opencv()["dist_coeffs"].reshape(-1, 1))
        either(cameras[1], "opencv-stereo", "K2", right.K)
        either(cameras[1], "opencv-stereo", "D2", right.to_opencv()["dist_coeffs"].reshape(-1, 1))
        if _exact_pair(cameras[0], cameras[1], unit_m):
            for named, key in ((cameras[1], "R"), (cameras[1], "T"), (cameras[0], "R_world_to_left"),
                               (cameras[0], "T_world_to_left")):  # fmt: skip
                kept = _kept(named, "opencv-stereo", key, unit_m)
                if kept is not None:
                    storage.write(key, kept)
        else:
            r = right.R @ left.R.T
            storage.write("R", r)
            storage.write("T", ((right.t - r @ left.t) / unit_m).reshape(3, 1))
            if np.abs(left.R - np.eye(3)).max() > 0.0 or np.abs(left.t).max() > 0.0:
                storage.write("R_world_to_left", left.R)
                storage.write("T_world_to_left", (left.t / unit_m).reshape(3, 1))
    write_text_atomic(path, storage.releaseAndGetString())


# ---- Anipose calibration.toml -------------------------------------------------------------------------
def _read_anipose(path: Path, unit_m: float, where: str) -> list[NamedCamera]:
    text = _read_text(path, where)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{where}: not valid TOML ({exc})") from None
    tables = [(key, value) for key, value in data.items() if key != "metadata"]
    if not tables or len(tables) > MAX_CAMERAS:
        raise CalibrationError(f"{where}: {len(tables)} camera tables: expected 1 to {MAX_CAMERAS} ([cam_0], ...)")
    out = []
    for key, table in tables:
        at = f"{where} [{key}]"
        if not isinstance(table, dict):
            raise CalibrationError(
                f"{at}: expected a table with name, size, matrix, distortions, rotation, translation"
            )
        missing = [f for f in ("size", "matrix", "distortions", "rotation", "translation") if f not in table]
        if missing:
            raise CalibrationError(f"{at}: missing {', '.join(missing)}: expected Anipose's camera table")
        if table.get("fisheye", False):
            raise CalibrationError(
                f"{at}: fisheye = true: expected a pinhole camera (Anipose's fisheye model is not this one)"
            )
        name = table.get("name", key)
        if not isinstance(name, str) or not name:
            raise CalibrationError(f"{at}: name = {_show(name)}: expected a non-empty string")
        size = check_image_size(table["size"], at)
        k = _matrix(table["matrix"], ((3, 3),), at, "matrix", "a 3x3 camera matrix")
        d = _distortion(table["distortions"], at, "distortions")
        r = _rotation(_matrix(table["rotation"], ((3,),), at, "rotation", "a Rodrigues vector of 3"), at, "rotation")
        t = _matrix(table["translation"], ((3,),), at, "translation", "3 numbers")
        camera = _camera(k, r, t * unit_m, size, d, where, name)
        numbers = numbers_of(
            "anipose", path.name, name, unit_m, camera, matrix=table["matrix"], distortions=table["distortions"],
            rotation=table["rotation"], translation=table["translation"],
        )  # fmt: skip
        out.append(NamedCamera(name=name, camera=camera, numbers=numbers))
    return out


def _write_anipose(path: Path, cameras: list[NamedCamera], unit_m: float) -> None:
    data: dict[str, Any] = {}
    for i, named in enumerate(cameras):
        cv = named.camera.to_opencv()
        computed = {
            "matrix": cv["camera_matrix"],
            "distortions": cv["dist_coeffs"],
            "rotation": cv["rvec"],
            "translation": cv["tvec"] / unit_m,
        }
        table: dict[str, Any] = {"name": named.name, "size": list(named.camera.image_size)}
        for key, value in computed.items():
            kept = _kept(named, "anipose", key, unit_m if key == "translation" else None)
            table[key] = (value if kept is None else kept).tolist()
        data[f"cam_{i}"] = table
    data["metadata"] = {"adjusted": False, "error": 0.0}
    write_text_atomic(path, tomli_w.dumps(data))


# ---- both ---------------------------------------------------------------------------------------------
def _check_unit(unit_m: float) -> None:
    if not (math.isfinite(unit_m) and unit_m > 0):
        raise CalibrationError(f"length unit = {unit_m!r} m: expected a positive number of metres")


def read_foreign(
    path: str | os.PathLike[str], *, image_size: tuple[int, int] | None = None, length_unit_m: float = 1.0
) -> list[NamedCamera]:
    """The cameras of an OpenCV FileStorage file or an Anipose calibration.toml (by extension), in file order."""
    _check_unit(length_unit_m)
    file = Path(path)
    kind = format_of(file, "calibration file")
    where = f"calibration file {str(file)!r}"
    if kind == "anipose":
        return _read_anipose(file, length_unit_m, where)
    return _read_opencv(file, image_size, length_unit_m, where)


def write_foreign(path: str | os.PathLike[str], cameras: list[NamedCamera], *, length_unit_m: float = 1.0) -> None:
    """Write cameras as OpenCV FileStorage (one camera, or a left-right pair) or Anipose (any number)."""
    _check_unit(length_unit_m)
    file = Path(path)
    kind = format_of(file, "calibration file")
    if not cameras:
        raise CalibrationError(f"calibration file {str(file)!r}: no cameras to write")
    try:
        if kind == "anipose":
            _write_anipose(file, cameras, length_unit_m)
        elif len(cameras) > 2:
            raise CalibrationError(
                f"calibration file {str(file)!r}: {len(cameras)} cameras: OpenCV's stereo file holds one or two "
                "(write .toml, Anipose's, for more)"
            )
        elif len(cameras) == 2 and cameras[0].camera.image_size != cameras[1].camera.image_size:
            raise CalibrationError(
                f"calibration file {str(file)!r}: image sizes {cameras[0].camera.image_size} and "
                f"{cameras[1].camera.image_size}: OpenCV's stereo file has one image size (write .toml for two)"
            )
        else:
            _write_opencv(file, cameras, length_unit_m)
    except OSError as exc:
        raise CalibrationError(f"writing calibration file {str(file)!r}: {exc.strerror or exc}") from None
