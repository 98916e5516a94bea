"""Prior knowledge a lab can supply about its cameras, as extra residuals of a calibration.

Eq. (1) of the paper trusts only the clicks. With a 12-point object that leaves the principal point
and the pair's scale loosely determined, and those errors reach the triangulated 3D points. Three
facts are cheap to know independently, and each becomes one Gaussian prior (a residual row added to
the least-squares cost, weighted so that it counts as much as the stated sigma says):

- **principal point** near a stated point (default: the image centre), standard deviation
  ``principal_point_sigma_px`` per axis. Assumes a lens mounted without shift: the principal point of a
  machine-vision camera is typically within ~1 % of the image width of the centre; say so with the sigma
  (e.g. 10 px on a 768 px sensor). Wrong when the lens has shift, or the image is cropped off-centre.
- **baseline** ``baseline_m`` +- ``baseline_sigma_m``: the distance between the two camera centres,
  measured with a ruler or calliper. Assumes the measurement is between the optical centres (entrance
  pupils), not between the camera bodies' fronts; include that uncertainty in the sigma.
- **equal focal length** of the two cameras within ``equal_focal_sigma_px``: the same camera model with
  the same lens at the same zoom and focus. Wrong for different lenses, zooms or focus distances.

Noise model: clicks are independent, isotropic Gaussian with standard deviation ``click_noise_px``;
a prior residual is ``(value - prior) * click_noise_px / sigma``, so that in the pixel cost (eq. (1)
plus these rows) one prior counts as a measurement with the stated sigma. All residuals are linear or
nearly so; their Jacobians are analytic, over the full parameter vectors of
`authoring.geometry.parameter_vector`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from authoring.errors import CalibrationError
from authoring.geometry import projection as pj
from authoring.geometry.parameter_vector import N_PARAMS

__all__ = ["CalibrationPriors", "prior_residuals"]

Array = NDArray[np.float64]


def _positive(name: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0.0):
        raise CalibrationError(f"calibration prior {name} = {value!r}: expected a positive finite number")


@dataclass(frozen=True, slots=True, kw_only=True)
class CalibrationPriors:
    """Optional priors (None = not used) and the click noise that weighs them; see the module docstring."""

    click_noise_px: float = 0.5
    principal_point_sigma_px: float | None = None
    principal_point: tuple[float, float] | None = None  # None: the image centre
    baseline_m: float | None = None
    baseline_sigma_m: float | None = None
    equal_focal_sigma_px: float | None = None

    def __post_init__(self) -> None:
        for name in (
            "click_noise_px",
            "principal_point_sigma_px",
            "baseline_m",
            "baseline_sigma_m",
            "equal_focal_sigma_px",
        ):
            _positive(name, getattr(self, name))
        if (self.baseline_m is None) != (self.baseline_sigma_m is None):
            raise CalibrationError(
                f"calibration prior baseline_m = {self.baseline_m!r}, baseline_sigma_m = {self.baseline_sigma_m!r}: "
                "expected both (the measured baseline and its standard deviation) or neither"
            )
        pp = self.principal_point
        if pp is not None and (len(pp) != 2 or not all(math.isfinite(c) for c in pp)):
            raise CalibrationError(f"calibration prior principal_point = {pp!r}: expected two finite pixel coordinates")
        if pp is not None and self.principal_point_sigma_px is None:
            raise CalibrationError(
                f"calibration prior principal_point = {pp!r} without principal_point_sigma_px: "
                "give the sigma too (how far the true principal point may be from it)"
            )

    @property
    def any_pair_prior(self) -> bool:
        """Whether a prior couples the two cameras (baseline, equal focal length)."""
        return self.baseline_m is not None or self.equal_focal_sigma_px is not None

    def to_json(self) -> dict[str, Any]:
        return {
            "click_noise_px": self.click_noise_px,
            "principal_point_sigma_px": self.principal_point_sigma_px,
            "principal_point": None if self.principal_point is None else list(self.principal_point),
            "baseline_m": self.baseline_m,
            "baseline_sigma_m": self.baseline_sigma_m,
            "equal_focal_sigma_px": self.equal_focal_sigma_px,
        }


def prior_residuals(
    priors: CalibrationPriors, fulls: list[Array], image_sizes: list[tuple[int, int]]
) -> tuple[Array, Array]:
    """Prior residuals (k,) and their Jacobian (k, N_PARAMS * len(fulls)) over the cameras' full parameter
    vectors (fov, cx, cy and position are the same in the Euler and rotation-vector modes)."""
    n_cam = len(fulls)
    rows: list[Array] = []
    jac: list[Array] = []
    s = priors.click_noise_px
    if priors.principal_point_sigma_px is not None:
        w = s / priors.principal_point_sigma_px
        for k, (full, size) in enumerate(zip(fulls, image_sizes, strict=True)):
            pp0 = (
                np.array([(size[0] - 1) / 2.0, (size[1] - 1) / 2.0])
                if priors.principal_point is None
                else np.asarray(priors.principal_point, dtype=float)
            )
            rows.append(w * (full[1:3] - pp0))
            block = np.zeros((2, N_PARAMS * n_cam))
            block[0, N_PARAMS * k + 1] = block[1, N_PARAMS * k + 2] = w
            jac.append(block)
    if n_cam == 2 and priors.baseline_m is not None and priors.baseline_sigma_m is not None:
        w = s / priors.baseline_sigma_m
        d = fulls[0][6:9] - fulls[1][6:9]
        length = float(np.linalg.norm(d))
        unit = d / length if length > 0 else np.zeros(3)
        rows.append(np.array([w * (length - priors.baseline_m)]))
        block = np.zeros((1, 2 * N_PARAMS))
        block[0, 6:9], block[0, N_PARAMS + 6 : N_PARAMS + 9] = w * unit, -w * unit
        jac.append(block)
    if n_cam == 2 and priors.equal_focal_sigma_px is not None:
        w = s / priors.equal_focal_sigma_px
        f = [pj.focal_from_fov(float(full[0]), size[0]) for full, size in zip(fulls, image_sizes, strict=True)]
        df = [
            -size[0] / (4.0 * math.sin(float(full[0]) / 2.0) ** 2)
            for full, size in zip(fulls, image_sizes, strict=True)
        ]
        rows.append(np.array([w * (f[0] - f[1])]))
        block = np.zeros((1, 2 * N_PARAMS))
        block[0, 0], block[0, N_PARAMS] = w * df[0], -w * df[1]
        jac.append(block)
    if not rows:
        return np.zeros(0), np.zeros((0, N_PARAMS * n_cam))
    return np.concatenate(rows), np.vstack(jac)
