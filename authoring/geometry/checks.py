"""Refusals: 2D-3D matches that cannot calibrate a camera, with messages saying what is needed.

Every check raises `CalibrationError` naming the attempt, the bad value and what would be accepted.
Geometry is judged from singular values of the centred points, relative to the largest, so the checks
do not depend on units or on where the object sits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from authoring.errors import CalibrationError

__all__ = ["MIN_POINTS", "check_image_size", "check_matches", "first_non_finite", "is_planar"]

Array = NDArray[np.float64]

MIN_POINTS = 7  # the paper's minimum per camera
# Relative thickness below which points count as on one line / in one plane.
_FLAT = 1e-3
# Points closer than this fraction of the object's size (3D) or this many pixels (2D) are duplicates.
_SAME_3D = 1e-6
_SAME_PX = 1e-3


def check_image_size(image_size: ArrayLike, where: str = "calibration") -> tuple[int, int]:
    """(W, H) as two integers >= 2, or `CalibrationError`."""
    rule = f"{where}: image_size = {image_size!r}: expected [W, H], two integers >= 2"
    try:
        arr = np.asarray(image_size, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):  # not numbers at all ({}, "", ["a", 1], ...)
        raise CalibrationError(rule) from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)) or np.any(arr < 2):
        raise CalibrationError(rule)
    return int(arr[0]), int(arr[1])


def _singular_ratios(points: Array) -> Array:
    centred = points - points.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    return s / s[0] if s[0] > 0 else np.zeros_like(s)


def first_non_finite(*arrays: Array) -> int | None:
    """The first row index where any of the (N, k) arrays holds a NaN or infinity, or None."""
    good = np.logical_and.reduce([np.all(np.isfinite(a), axis=1) for a in arrays])
    bad = np.flatnonzero(~good)
    return int(bad[0]) if bad.size else None


def is_planar(xyz: Array) -> bool:
    """Whether the 3D points lie (nearly) in one plane."""
    return bool(_singular_ratios(xyz)[2] < _FLAT)


def _first_duplicate(points: Array, tolerance: float) -> tuple[int, int] | None:
    pairs = cKDTree(points).query_pairs(tolerance)
    return min((min(p), max(p)) for p in pairs) if pairs else None


MAX_COORDINATE_M = 1000.0  # a calibration object's points lie within a kilometre of its origin


def check_matches(
    xyz: ArrayLike, uv: ArrayLike, image_size: tuple[int, int], *, planar_ok: bool = False
) -> tuple[Array, Array]:
    """Validate N 2D-3D matches: xyz (N, 3) metres, uv (N, 2) pixels; returns them as float arrays.

    ``planar_ok`` allows a planar object (only when the principal point is fixed: one view of a plane
    fixes the focal length but not the principal point as well).
    """
    pts = np.asarray(xyz, dtype=float)
    pix = np.asarray(uv, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or pix.ndim != 2 or pix.shape[1] != 2 or len(pts) != len(pix):
        raise CalibrationError(
            f"calibration: xyz shape {pts.shape} and uv shape {pix.shape}: expected (N, 3) and (N, 2), same N"
        )
    n = len(pts)
    if n < MIN_POINTS:
        raise CalibrationError(
            f"calibration: {n} point(s) given: at least {MIN_POINTS} 2D-3D matches per camera are needed "
            f"(the model has 9 parameters); click {MIN_POINTS - n} more"
        )
    bad = first_non_finite(pts, pix)
    if bad is not None:
        raise CalibrationError(
            f"calibration: point {bad} has a non-finite coordinate (xyz {pts[bad].tolist()}, "
            f"uv {pix[bad].tolist()}): every xyz and uv must be a finite number"
        )
    far = np.flatnonzero(np.any(np.abs(pts) > MAX_COORDINATE_M, axis=1))
    if far.size:
        raise CalibrationError(
            f"calibration: point {int(far[0])} xyz = {pts[far[0]].tolist()}: expected coordinates within "
            f"+-{MAX_COORDINATE_M:g} m (metres, in the calibration object's frame)"
        )
    w, h = image_size
    outside = np.flatnonzero((pix[:, 0] < -0.5) | (pix[:, 0] > w - 0.5) | (pix[:, 1] < -0.5) | (pix[:, 1] > h - 0.5))
    if outside.size:
        raise CalibrationError(
            f"calibration: point {int(outside[0])} uv = {pix[outside[0]].tolist()} lies outside the "
            f"{w}x{h} image: clicks must be within [-0.5, {w - 0.5}] x [-0.5, {h - 0.5}] pixels"
        )
    size = float(np.ptp(pts, axis=0).max())
    dup = _first_duplicate(pts, _SAME_3D * size)
    if dup is not None:
        raise CalibrationError(
            f"calibration: points {dup[0]} and {dup[1]} have the same xyz {pts[dup[0]].tolist()}: each match "
            "must be a distinct point of the object"
        )
    dup = _first_duplicate(pix, _SAME_PX)
    if dup is not None:
        raise CalibrationError(
            f"calibration: points {dup[0]} and {dup[1]} were clicked at the same uv {pix[dup[0]].tolist()}: "
            "each match needs its own click"
        )
    ratios = _singular_ratios(pts)
    if ratios[1] < _FLAT:
        raise CalibrationError(
            f"calibration: all {n} 3D points lie on one line: they cannot fix the camera's orientation about "
            "it; use points spread over the object in all three dimensions"
        )
    if ratios[2] < _FLAT and not planar_ok:
        raise CalibrationError(
            f"calibration: all {n} 3D points lie in one plane: one view of a planar object cannot fix the "
            "focal length and the principal point together; use a non-planar object (points at several "
            "depths) or fix the principal point"
        )
    if _singular_ratios(pix)[1] < _FLAT:
        raise CalibrationError(
            f"calibration: all {n} image points lie on one line (the object is seen edge-on): move the "
            "camera or the object so that the points spread over the image"
        )
    return pts, pix
