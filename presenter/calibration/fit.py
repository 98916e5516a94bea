"""Fits of one channel's readings: a power-law gamma, or a monotone lookup table (the rig's `response`).

    gamma = fit_gamma(levels, luminance)       # levels (N,) in [0, 1], luminance (N,) >= 0
    gamma.gamma, gamma.black, gamma.peak       # luminance = black + (peak - black) * level ** gamma
    table = fit_response(levels, luminance)    # table.values (N,): 0 at level 0, 1 at 1, strictly increasing

The gamma fit is least squares of the readings against `black + gain * level ** gamma` over all three
numbers (scipy's trust-region solver), so the black level is subtracted as the fit finds it rather than
as one noisy reading says. Each reading is weighted by its expected error, a share of the reading plus a
floor (`NOISE_FLOOR` of the range), as a photometer's accuracy is given: unweighted, the bright readings'
absolute noise would swamp the dim ones, which carry the gamma. The loss is robust (soft L1 past
`ROBUST_SCALE`): a dim reading far off (the photometer's last digit at black) then moves the fit little
rather than bending it away from every other reading. Residuals are in shares of the fitted
range (peak - black). Readings that
fall as the level rises are found by `falls`: a fall of more than `FALL_REFUSED` of the range refuses the
gamma fit (the display is not a power law there: a clipping projector, a photometer out of range), a
smaller one (noise) is reported and fitted through.

The lookup table is the readings with the black reading subtracted, normalised by their range, made
monotone by isotonic regression (pool-adjacent-violators: a fall is averaged with its neighbours) and
then strictly increasing (a share `STRICT_SHARE` of the identity is mixed in, which moves no value by
more than that share), as the rig's `response` key requires.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from presenter.errors import CalibrationError

__all__ = ["FALL_REFUSED", "GammaFit", "ResponseFit", "falls", "fit_gamma", "fit_response", "isotonic"]

Array = NDArray[np.float64]

FALL_REFUSED = 0.10  # a reading this share of the range below an earlier one refuses the gamma fit
STRICT_SHARE = 1e-3  # of the identity mixed into the monotone table, so that it is strictly increasing
NOISE_FLOOR = 0.005  # of the range: the photometer's error at black, beside its share of each reading
ROBUST_SCALE = 0.03  # relative errors past this count linearly, not squared: one wild reading cannot steer
GAMMA_RANGE = (0.2, 6.0)  # gammas a display may have; the solver is bounded to it


@dataclass(frozen=True, slots=True, kw_only=True)
class GammaFit:
    gamma: float
    black: float
    peak: float
    residuals: Array  # (N,) readings minus the fit, as shares of (peak - black)

    def curve(self, levels: Array) -> Array:
        """The fitted luminance at `levels` (any shape, 0..1)."""
        return self.black + (self.peak - self.black) * np.power(np.clip(levels, 0.0, 1.0), self.gamma)


@dataclass(frozen=True, slots=True, kw_only=True)
class ResponseFit:
    levels: Array  # (N,) strictly increasing, 0 first, 1 last
    values: Array  # (N,) the normalised monotone response: 0 first, 1 last, strictly increasing
    black: float
    peak: float
    pooled: int  # readings the monotone regression moved (they fell against a lower level's)
    residuals: Array  # (N,) normalised readings minus the table

    def curve(self, levels: Array) -> Array:
        """The table's luminance at `levels`, linear between its rows."""
        return self.black + (self.peak - self.black) * np.interp(levels, self.levels, self.values)


def _checked(levels: Array, luminance: Array, what: str) -> tuple[Array, Array]:
    levels = np.asarray(levels, dtype=np.float64)
    luminance = np.asarray(luminance, dtype=np.float64)
    if levels.ndim != 1 or levels.shape != luminance.shape or levels.size < 3:
        raise CalibrationError(f"{what}: expected at least 3 levels with one reading each")
    if levels[0] != 0.0 or levels[-1] != 1.0 or np.any(np.diff(levels) <= 0):
        raise CalibrationError(f"{what}: levels must rise strictly from 0 to 1")
    if not np.all(np.isfinite(luminance)) or np.any(luminance < 0):
        raise CalibrationError(f"{what}: readings must be finite numbers >= 0")
    if luminance[-1] <= luminance[0]:
        raise CalibrationError(f"{what}: the full level ({luminance[-1]:g}) is no brighter than black "
                               f"({luminance[0]:g}): is the photometer reading this eye?")  # fmt: skip
    return levels, luminance


def falls(levels: Array, luminance: Array) -> list[tuple[float, float]]:
    """(level, fall as a share of the range) of each reading below the highest one before it."""
    luminance = np.asarray(luminance, dtype=np.float64)
    span = float(luminance.max() - luminance.min()) or 1.0
    highest = np.maximum.accumulate(luminance)
    return [(float(levels[i]), float((highest[i] - luminance[i]) / span))
            for i in range(1, luminance.size) if luminance[i] < highest[i]]  # fmt: skip


def fit_gamma(levels: Array, luminance: Array, *, what: str = "readings") -> GammaFit:
    """The least-squares power law through the readings (see the module docstring)."""
    levels, luminance = _checked(levels, luminance, what)
    fallen = [(level, share) for level, share in falls(levels, luminance) if share > FALL_REFUSED]
    if fallen:
        level, share = max(fallen, key=lambda item: item[1])
        raise CalibrationError(
            f"{what}: the reading at level {level:.3f} falls {share:.1%} of the range below a lower level's: "
            f"expected readings that rise (within {FALL_REFUSED:.0%}) for a gamma fit; use --fit lut, which makes "
            "them monotone, or measure again"
        )
    span = luminance[-1] - luminance[0]
    inside = (levels > 0.05) & (levels < 0.95) & (luminance > luminance[0] + 0.01 * span)
    start = 2.2
    if np.count_nonzero(inside) >= 2:
        slope = np.polyfit(np.log(levels[inside]), np.log((luminance[inside] - luminance[0]) / span), 1)[0]
        start = float(np.clip(slope, *GAMMA_RANGE))

    scale = luminance + NOISE_FLOOR * span  # a photometer's error is a share of its reading, and a floor

    def residual(p: Array) -> Array:
        black, gain, gamma = p
        fitted: Array = (black + gain * np.power(levels, gamma) - luminance) / scale
        return fitted

    solved = least_squares(
        residual, x0=[luminance[0], span, start], loss="soft_l1", f_scale=ROBUST_SCALE,
        bounds=([-span, 0.0, GAMMA_RANGE[0]], [luminance[-1], 10 * span, GAMMA_RANGE[1]]),
    )  # fmt: skip
    black, gain, gamma = (float(v) for v in solved.x)
    if not solved.success or gain <= 0:
        raise CalibrationError(f"{what}: the gamma fit did not converge ({solved.message})")
    return GammaFit(gamma=gamma, black=black, peak=black + gain, residuals=-residual(solved.x) * scale / gain)


def isotonic(values: Array) -> Array:
    """The non-decreasing sequence nearest `values` in least squares (pool adjacent violators)."""
    blocks: list[list[float]] = []  # [mean, count]
    for value in np.asarray(values, dtype=np.float64):
        blocks.append([float(value), 1.0])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            mean, count = blocks.pop()
            total = blocks[-1][1] + count
            blocks[-1] = [(blocks[-1][0] * blocks[-1][1] + mean * count) / total, total]
    return np.concatenate([np.full(int(count), mean) for mean, count in blocks])


def fit_response(levels: Array, luminance: Array, *, what: str = "readings") -> ResponseFit:
    """The monotone lookup table of the readings (see the module docstring)."""
    levels, luminance = _checked(levels, luminance, what)
    black, peak = float(luminance[0]), float(luminance[-1])
    normalised = (luminance - black) / (peak - black)
    monotone = isotonic(normalised)
    monotone = (monotone - monotone[0]) / (monotone[-1] - monotone[0])
    values = (1.0 - STRICT_SHARE) * monotone + STRICT_SHARE * levels
    pooled = int(np.count_nonzero(np.abs(isotonic(normalised) - normalised) > 1e-12))
    return ResponseFit(levels=levels, values=values, black=black, peak=peak, pooled=pooled,
                       residuals=normalised - values)  # fmt: skip
