"""The feature spline: through every mark, no overshoot, held outside the range, every refusal."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.errors import TrackingError
from authoring.tracking.spline import SPLINE_KINDS, FeatureSpline

# Unevenly spaced marks: a long approach, then a quick grasp (the case that makes C2 splines overshoot).
FRAMES = np.array([0.0, 30.0, 34.0, 36.0, 60.0])
XYZ = np.array([[0.0, 0.0, 0.0], [0.10, 0.02, 0.0], [0.11, 0.05, 0.01], [0.11, 0.06, 0.01], [0.12, 0.06, 0.0]])


@pytest.mark.parametrize("kind", SPLINE_KINDS)
def test_passes_through_every_mark(kind: str) -> None:
    spline = FeatureSpline(frames=FRAMES, xyz=XYZ, kind=kind)  # type: ignore[arg-type]
    np.testing.assert_allclose(spline(FRAMES), XYZ, atol=1e-12)
    assert not spline.extrapolated(FRAMES).any()


def _overshoot_m(kind: str) -> float:
    """How far the spline leaves the interval of its two neighbouring marks (per axis, worst case)."""
    spline = FeatureSpline(frames=FRAMES, xyz=XYZ, kind=kind)  # type: ignore[arg-type]
    worst = 0.0
    for i in range(len(FRAMES) - 1):
        inside = spline(np.linspace(FRAMES[i], FRAMES[i + 1], 200))
        lo, hi = np.minimum(XYZ[i], XYZ[i + 1]), np.maximum(XYZ[i], XYZ[i + 1])
        worst = max(worst, float(np.max(np.maximum(inside - hi, lo - inside))))
    return worst


def test_the_default_stays_between_neighbouring_marks_where_others_overshoot() -> None:
    assert FeatureSpline(frames=FRAMES, xyz=XYZ).kind == "pchip"
    assert _overshoot_m("pchip") < 1e-12
    assert _overshoot_m("makima") > 0.005  # the docstring's figures: 14 mm and 120 mm
    assert _overshoot_m("cubic") > 0.05


@pytest.mark.parametrize("kind", ["pchip", "makima"])
def test_local_kinds_are_local(kind: str) -> None:
    frames = np.arange(0.0, 80.0, 10.0)
    xyz = np.column_stack([np.sin(frames / 20), np.cos(frames / 20), frames / 100])
    moved = xyz.copy()
    moved[-1] += 0.5
    dense = np.linspace(0, 30, 31)
    before = FeatureSpline(frames=frames, xyz=xyz, kind=kind)(dense)  # type: ignore[arg-type]
    np.testing.assert_allclose(before, FeatureSpline(frames=frames, xyz=moved, kind=kind)(dense))  # type: ignore[arg-type]


def test_samples_outside_the_range_are_held_and_flagged() -> None:
    spline = FeatureSpline(frames=FRAMES, xyz=XYZ)
    out = spline([-5.0, 70.0])
    np.testing.assert_allclose(out, XYZ[[0, -1]], atol=1e-15)
    assert spline.extrapolated([-5.0, 10.0, 70.0]).tolist() == [True, False, True]


def test_one_and_two_marks() -> None:
    one = FeatureSpline(frames=[4.0], xyz=XYZ[:1])
    np.testing.assert_allclose(one([0.0, 4.0, 9.0]), np.repeat(XYZ[:1], 3, axis=0))
    two = FeatureSpline(frames=[0.0, 10.0], xyz=XYZ[:2], kind="cubic")
    np.testing.assert_allclose(two([5.0]), [(XYZ[0] + XYZ[1]) / 2])


@pytest.mark.parametrize(
    ("frames", "xyz", "kind", "message"),
    [
        ([0.0, 0.0], XYZ[:2], "makima", "must be strictly increasing"),
        ([0.0, 1.0], XYZ[:3], "makima", r"expected at least one point, \(M, 3\)"),
        ([], np.zeros((0, 3)), "makima", "expected at least one point"),
        ([0.0, np.nan], XYZ[:2], "makima", "must be finite"),
        ([0.0, 1.0], XYZ[:2], "bezier", "spline kind = 'bezier': expected one of pchip, makima, cubic, linear"),
    ],
)
def test_refusals(frames: list[float], xyz: np.ndarray, kind: str, message: str) -> None:
    with pytest.raises(TrackingError, match=message):
        FeatureSpline(frames=np.array(frames), xyz=xyz, kind=kind)  # type: ignore[arg-type]
