"""The calibration object: the known 3D points a person pairs clicks with, read from OBJECT.json.

    {"points": [{"name": "A1", "xyz": [x, y, z]}, ...]}      metres, in the world frame

A point's name is optional (default: its 1-based number, "1", "2", ...) and must be unique. The
workbench lists the points; clicking one and then its image pixel makes a match
(`authoring project match P.json --eye left --object OBJECT.json --point A1 --uv U V`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from authoring.errors import CalibrationError
from protocol.util.json_files import read_json

__all__ = ["CalibrationObject", "read_object"]

MAX_POINTS = 10_000


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class CalibrationObject:
    """Named points `xyz` (N, 3) metres; `source` is the file they came from."""

    names: tuple[str, ...]
    xyz: NDArray[np.float64]
    source: str = ""

    def point(self, name: str) -> NDArray[np.float64]:
        if name not in self.names:
            raise CalibrationError(
                f"calibration object {self.source!r}: no point {name!r}; points are {', '.join(self.names)}"
            )
        return np.asarray(self.xyz[self.names.index(name)], dtype=np.float64)

    def index_of(self, xyz: NDArray[np.float64], tolerance_m: float = 1e-9) -> int | None:
        """Which point is at `xyz` (None: none), to tell which object point a stored match uses."""
        distances = np.linalg.norm(self.xyz - np.asarray(xyz, dtype=np.float64), axis=1)
        hit = int(np.argmin(distances)) if len(distances) else -1
        return hit if hit >= 0 and distances[hit] <= tolerance_m else None


def read_object(path: str | os.PathLike[str]) -> CalibrationObject:
    """OBJECT.json -> a `CalibrationObject`; CalibrationError naming the file, point and key."""
    where = f"calibration object {str(path)!r}"
    obj = read_json(path, "calibration object", error=CalibrationError)
    if not isinstance(obj, dict) or set(obj) != {"points"} or not isinstance(obj["points"], list):
        raise CalibrationError(f'{where}: expected {{"points": [{{"name": ..., "xyz": [x, y, z]}}, ...]}}')
    items = obj["points"]
    if not 1 <= len(items) <= MAX_POINTS:
        raise CalibrationError(f"{where}: {len(items)} points: expected 1 to {MAX_POINTS}")
    names: list[str] = []
    xyz: list[list[float]] = []
    for i, item in enumerate(items):
        here = f"{where} point {i}"
        if not isinstance(item, dict) or set(item) - {"name", "xyz"} or "xyz" not in item:
            raise CalibrationError(f'{here}: expected {{"name": ..., "xyz": [x, y, z]}}, got {item!r}')
        value = item["xyz"]
        ok = isinstance(value, list) and len(value) == 3
        ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) for v in value)
        if not ok:
            raise CalibrationError(f"{here}: xyz = {value!r}: expected [x, y, z], three finite numbers in metres")
        name = item.get("name", str(i + 1))
        if not isinstance(name, str) or not name.strip():
            raise CalibrationError(f"{here}: name = {name!r}: expected a non-empty string")
        if name in names:
            raise CalibrationError(f"{here}: name {name!r} is used by point {names.index(name)}: expected unique names")
        names.append(name)
        xyz.append([float(v) for v in value])
    return CalibrationObject(names=tuple(names), xyz=np.array(xyz, dtype=np.float64), source=str(path))
