"""The few numbers of a calibrated camera the presenter needs, read from authoring's CAMERA.json.

    camera = read_camera_intrinsics(Path("camera.json"))   # image_size, K (3x3), distortion (OpenCV's)

`authoring calibrate` (and `calibrate-import`) write CAMERA.json with, among much else, `image_size`
([W, H] pixels), `K` (the 3x3 camera matrix, (0, 0) the centre of the top-left pixel) and
`distortion` (OpenCV's vector k1 k2 p1 p2 [k3 [k4 k5 k6]], or an object of those names). The presenter
may not import authoring, and needs only these three, so it reads them here with its own checks
rather than moving authoring's whole camera schema (pose, covariance, the paper's parameters) into
protocol; the other keys are left unread. A file without `K` (only the paper's fov/principal-point
form) is refused with what to do.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from presenter.errors import CalibrationError
from protocol.util.json_files import read_json

__all__ = ["CameraIntrinsics", "read_camera_intrinsics"]

DISTORTION_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
_LENGTHS = (4, 5, 8)


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraIntrinsics:
    image_size: tuple[int, int]
    K: NDArray[np.float64]  # noqa: N815 - the camera matrix's own name
    distortion: NDArray[np.float64]  # (8,) k1 k2 p1 p2 k3 k4 k5 k6


def _numbers(value: Any, shape: tuple[int, ...], where: str) -> NDArray[np.float64]:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise CalibrationError(f"{where}: expected numbers of shape {list(shape)}") from None
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise CalibrationError(f"{where}: expected finite numbers of shape {list(shape)}")
    return array


def read_camera_intrinsics(path: Path) -> CameraIntrinsics:
    """image_size, K and distortion of a CAMERA.json (see the module docstring)."""
    where = f"camera file '{path}'"
    data = read_json(path, "camera file", error=CalibrationError)
    if not isinstance(data, dict):
        raise CalibrationError(f"{where}: expected a JSON object (authoring calibrate's CAMERA.json)")
    if "K" not in data:
        raise CalibrationError(f"{where}: no 'K' (the 3x3 camera matrix): expected a file `authoring calibrate` "
                               "wrote (it writes K beside the paper's parameters)")  # fmt: skip
    size = _numbers(data.get("image_size"), (2,), f"{where} image_size")
    if np.any(size < 1) or np.any(size != np.round(size)):
        raise CalibrationError(f"{where} image_size: expected [W, H], whole numbers of pixels >= 1")
    matrix = _numbers(data["K"], (3, 3), f"{where} K")
    if matrix[0, 0] <= 0 or matrix[1, 1] <= 0 or not np.allclose(matrix[2], [0.0, 0.0, 1.0]):
        raise CalibrationError(f"{where} K: expected [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")
    raw = data.get("distortion", [])
    if isinstance(raw, dict):
        unknown = sorted(set(raw) - set(DISTORTION_NAMES))
        if unknown:
            raise CalibrationError(
                f"{where} distortion: unknown {unknown[0]!r}: expected {', '.join(DISTORTION_NAMES)}"
            )
        raw = [raw.get(name, 0.0) for name in DISTORTION_NAMES]
    elif not isinstance(raw, list) or (raw and len(raw) not in _LENGTHS):
        raise CalibrationError(f"{where} distortion: expected OpenCV's vector of 4, 5 or 8 numbers or an object "
                               f"of {', '.join(DISTORTION_NAMES)}")  # fmt: skip
    distortion = np.zeros(8)
    distortion[: len(raw)] = _numbers(raw, (len(raw),), f"{where} distortion")
    return CameraIntrinsics(image_size=(int(size[0]), int(size[1])), K=matrix, distortion=distortion)
