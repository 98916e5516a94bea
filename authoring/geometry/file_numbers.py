"""A foreign calibration's own numbers, kept beside an imported camera so that export gives them back exactly.

`Camera` holds the paper's parameters (field of view, Euler angles, position), so K, R and t rebuilt from
it differ from a file's numbers in the last bits (about 1e-12 relative), and Rodrigues vectors and
translations in millimetres go through two conversions more. `authoring calibrate-import` therefore
writes, under CAMERA.json's ``imported_from``, the numbers the file held for that camera (`FileNumbers`:
the file's format, the camera's role in it, the length unit and each field in the file's own shape) and
the camera's parameters as imported. `authoring calibrate-export` writes those numbers instead of
recomputing them when the camera is unchanged (its parameters are still the imported ones, compared
exactly), the output has the same format and length unit, and, for an OpenCV pair's R and T, both cameras
are the left and right of one stereo file. Anything else (an edited or recalibrated camera, another
format, a pair put together from two files) is computed from the parameters as before.

``imported_from`` in CAMERA.json::

    {"file": "stereo.yml", "camera": "right", "length_unit": "m",
     "format": "opencv-stereo" | "opencv" | "anipose", "length_unit_m": 1.0,
     "numbers": {"K2": [[...]], "D2": [[...]], "R": [[...]], "T": [[...]]},
     "parameters": {"image_size": ..., "fov_deg": ..., ...}}
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from authoring.geometry.camera import Camera

__all__ = ["FileNumbers", "SourceFormat", "file_numbers_from_json", "file_numbers_json", "numbers_of"]

SourceFormat = Literal["opencv-stereo", "opencv", "anipose"]
_FORMATS: tuple[SourceFormat, ...] = ("opencv-stereo", "opencv", "anipose")
# The camera fields whose values decide "unchanged since import": everything `Camera` holds.
_PARAMETERS = ("image_size", "fov_deg", "principal_point", "euler_deg", "position", "pixel_aspect", "distortion")


@dataclass(frozen=True, slots=True, kw_only=True)
class FileNumbers:
    """One camera's numbers as its calibration file held them.

    ``kind`` is the file's format (an OpenCV stereo pair, one OpenCV camera, Anipose); ``file`` its name;
    ``role`` the camera's name in it (``left`` / ``right`` of a pair, Anipose's ``name``); ``length_unit_m``
    the metres per unit of its translations; ``numbers`` each field (``K1``, ``matrix``, ...) as nested
    lists of the file's shape; ``parameters`` the camera's CAMERA.json parameters as imported.
    """

    kind: SourceFormat
    file: str
    role: str
    length_unit_m: float
    numbers: dict[str, Any] = field(default_factory=dict)
    parameters: dict[str, Any] = field(default_factory=dict)

    def array(self, key: str) -> np.ndarray[Any, np.dtype[np.float64]]:
        """One field as a float array of the file's shape."""
        return np.asarray(self.numbers[key], dtype=float)

    def describes(self, camera: Camera) -> bool:
        """True where `camera` is still exactly the camera these numbers were imported as."""
        now = camera.to_json()
        return bool(self.parameters) and all(now[key] == self.parameters.get(key) for key in _PARAMETERS)


def numbers_of(
    kind: SourceFormat, file: str, role: str, length_unit_m: float, camera: Camera, **fields: Any
) -> FileNumbers:
    """The `FileNumbers` of a camera just read: each field kept as nested lists in its own shape."""
    parameters = camera.to_json()
    return FileNumbers(
        kind=kind,
        file=file,
        role=role,
        length_unit_m=length_unit_m,
        numbers={key: np.asarray(value, dtype=float).tolist() for key, value in fields.items() if value is not None},
        parameters={key: parameters[key] for key in _PARAMETERS},
    )


def file_numbers_json(numbers: FileNumbers) -> dict[str, Any]:
    """The ``imported_from`` fields these numbers add to CAMERA.json."""
    return {
        "format": numbers.kind,
        "role": numbers.role,
        "length_unit_m": numbers.length_unit_m,
        "numbers": numbers.numbers,
        "parameters": numbers.parameters,
    }


def file_numbers_from_json(obj: Any) -> FileNumbers | None:
    """A CAMERA.json object's `FileNumbers`, or None where it has none (or ones in a shape it never wrote:
    those are ignored, and export computes the numbers from the camera's parameters)."""
    record = obj.get("imported_from") if isinstance(obj, dict) else None
    if not isinstance(record, dict):
        return None
    kind, role, unit = record.get("format"), record.get("role"), record.get("length_unit_m")
    numbers, parameters = record.get("numbers"), record.get("parameters")
    if kind not in _FORMATS or not isinstance(role, str) or not isinstance(unit, float):
        return None
    if not isinstance(numbers, dict) or not isinstance(parameters, dict):
        return None
    return FileNumbers(
        kind=kind,
        file=str(record.get("file", "")),
        role=role,
        length_unit_m=unit,
        numbers=numbers,
        parameters=parameters,
    )
