"""Sampled feature trajectories as CSV or JSON files (metres, pixels, frames and seconds).

CSV: one row per feature and sample, columns `CSV_COLUMNS` (``t_s`` empty where no frame rate is
known). JSON::

    {"fps": 50.0 | null, "units": {...},
     "features": {"index_tip": {"spline": "pchip",
                                "marks_3d": {"frames": [...], "xyz_m": [[x, y, z], ...], "reprojection_px": [...]},
                                "samples": {"frames": [...], "t_s": [...] | null, "xyz_m": [...],
                                            "uv_left_px": [...], "uv_right_px": [...],
                                            "is_mark": [...], "extrapolated": [...]}}}}
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

from authoring.errors import ProjectError
from authoring.tracking.features import FeaturePoints, Trajectory
from protocol.util.atomic_files import write_atomic
from protocol.util.json_files import dumps

__all__ = ["CSV_COLUMNS", "TrajectoryFormat", "trajectories_csv", "trajectories_json", "write_trajectories"]

TrajectoryFormat = Literal["csv", "json"]
CSV_COLUMNS = (
    "feature",
    "frame",
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "u_left_px",
    "v_left_px",
    "u_right_px",
    "v_right_px",
    "is_mark",
    "extrapolated",
)


def trajectories_csv(trajectories: Sequence[Trajectory], fps: float | None) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for traj in trajectories:
        for k, frame in enumerate(traj.frames):
            writer.writerow(
                [
                    traj.feature,
                    f"{frame:g}",
                    "" if fps is None else f"{frame / fps:.6f}",
                    *(f"{v:.6f}" for v in traj.xyz[k]),
                    *(f"{v:.3f}" for v in traj.uv_left[k]),
                    *(f"{v:.3f}" for v in traj.uv_right[k]),
                    int(traj.is_mark[k]),
                    int(traj.extrapolated[k]),
                ]
            )
    return buffer.getvalue()


def trajectories_json(
    trajectories: Sequence[Trajectory], points: Sequence[FeaturePoints], fps: float | None
) -> dict[str, Any]:
    features: dict[str, Any] = {}
    for traj, pts in zip(trajectories, points, strict=True):
        features[traj.feature] = {
            "spline": traj.spline,
            "marks_3d": {
                "frames": pts.frames.tolist(),
                "xyz_m": pts.xyz.tolist(),
                "reprojection_px": pts.reprojection_px.tolist(),
            },
            "samples": {
                "frames": traj.frames.tolist(),
                "t_s": None if fps is None else (traj.frames / fps).tolist(),
                "xyz_m": traj.xyz.tolist(),
                "uv_left_px": traj.uv_left.tolist(),
                "uv_right_px": traj.uv_right.tolist(),
                "is_mark": traj.is_mark.tolist(),
                "extrapolated": traj.extrapolated.tolist(),
            },
        }
    return {
        "fps": fps,
        "units": {
            "xyz_m": "metres, calibration object frame",
            "uv_px": "pixels, origin top-left, v down",
            "frames": "0-based frame numbers (fractional between frames)",
            "t_s": "frame / fps",
        },
        "features": features,
    }


def write_trajectories(
    path: str | os.PathLike[str],
    trajectories: Sequence[Trajectory],
    points: Sequence[FeaturePoints],
    fps: float | None,
) -> TrajectoryFormat:
    """Write CSV or JSON by the file's suffix (atomically); returns the format written."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".csv", ".json"):
        raise ProjectError(f"trajectory file {str(path)!r}: suffix {suffix!r}: expected .csv or .json")
    try:
        if suffix == ".csv":
            write_atomic(path, trajectories_csv(trajectories, fps))
            return "csv"
        write_atomic(path, dumps(trajectories_json(trajectories, points, fps)) + "\n")
        return "json"
    except (OSError, ValueError) as exc:
        raise ProjectError(f"writing trajectory file {str(path)!r}: {exc}") from exc
