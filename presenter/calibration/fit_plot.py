"""The picture of a colour calibration: per eye (rows) and channel (columns), the readings, the fit, the residuals.

    image = draw_fits(calibration)                   # (H, W, 3) uint8, RGB
    write_fit_png(Path("lab-calibrated-fits.png"), calibration)

Each panel plots luminance against the drive level (0 to 1 across; black to the panel's highest
reading up): the readings as open circles, the fitted curve as a line (the power law, or the monotone
table drawn linearly between its rows), its title naming the eye, the channel and the fit. Below it, the
residuals (reading minus fit, as a share of the fitted range) as bars about a zero line, the band's
limits written at its left. A last line says each eye's crosstalk. Drawn with OpenCV (no plotting
library), written atomically.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from presenter.calibration.colour import ChannelFit, ColourCalibration
from presenter.errors import CalibrationError
from presenter.media.frames import EYES
from protocol.util.atomic_files import write_file

__all__ = ["draw_fits", "write_fit_png"]

PANEL_W, CURVE_H, RESIDUAL_H, TITLE_H, MARGIN = 380, 240, 90, 28, 46
FOOTER_H = 40
_INK = (235, 235, 235)
_GRID = (70, 70, 70)
_PAPER = (24, 24, 24)
_CHANNEL_RGB = {"white": (235, 235, 235), "red": (255, 90, 80), "green": (90, 220, 110), "blue": (110, 150, 255)}
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _text(
    image: np.ndarray, text: str, at: tuple[int, int], scale: float = 0.45, colour: tuple[int, ...] = _INK
) -> None:
    cv2.putText(image, text, at, _FONT, scale, colour, 1, cv2.LINE_AA)


def _panel(fit: ChannelFit) -> np.ndarray:
    height = TITLE_H + CURVE_H + RESIDUAL_H + 2 * 8
    panel = np.full((height, PANEL_W, 3), _PAPER, np.uint8)
    colour = _CHANNEL_RGB[fit.channel]
    title = f"{fit.eye} {fit.channel}: " + (f"gamma {fit.gamma.gamma:.3f}" if fit.gamma else "monotone table")
    _text(panel, title, (MARGIN, 19), 0.5)
    x0, x1 = MARGIN, PANEL_W - 12
    top, bottom = TITLE_H + 4, TITLE_H + 4 + CURVE_H
    low, high = min(0.0, float(fit.luminance.min())), float(fit.luminance.max()) * 1.05 or 1.0

    def px(level: np.ndarray, value: np.ndarray, y_low: float, y_high: float, y0: int, y1: int) -> np.ndarray:
        x = x0 + level * (x1 - x0)
        y = y1 - (value - y_low) / (y_high - y_low) * (y1 - y0)
        points: np.ndarray = np.round(np.stack([x, y], axis=-1) * 16).astype(np.int32)  # 4 fractional bits
        return points

    cv2.rectangle(panel, (x0, top), (x1, bottom), _GRID, 1)
    for tick in (0.25, 0.5, 0.75):
        x = round(x0 + tick * (x1 - x0))
        cv2.line(panel, (x, top), (x, bottom), _GRID, 1)
    grid = np.linspace(0.0, 1.0, 256)
    curve = px(grid, fit.curve(grid), low, high, top, bottom)
    cv2.polylines(panel, [curve.reshape(-1, 1, 2)], False, colour, 2, cv2.LINE_AA, shift=4)
    for point in px(fit.levels, fit.luminance, low, high, top, bottom):
        cv2.circle(panel, (int(point[0]), int(point[1])), 4 * 16, _INK, 1, cv2.LINE_AA, shift=4)
    _text(panel, f"{high / 1.05:.4g}", (2, top + 12), 0.38)
    _text(panel, f"{low:.3g}", (2, bottom), 0.38)
    _text(panel, "0", (x0 - 4, bottom + 14), 0.38)
    _text(panel, "1", (x1 - 8, bottom + 14), 0.38)
    r_top, r_bottom = bottom + 20, bottom + 20 + RESIDUAL_H - 20
    residuals = fit.residuals
    limit = max(0.01, float(np.abs(residuals).max()) * 1.1) if residuals.size else 0.01
    cv2.rectangle(panel, (x0, r_top), (x1, r_bottom), _GRID, 1)
    zero = round((r_top + r_bottom) / 2)
    cv2.line(panel, (x0, zero), (x1, zero), _INK, 1)
    for level, residual in zip(fit.levels, residuals, strict=True):
        x = round(x0 + level * (x1 - x0))
        y = round(zero - residual / limit * (r_bottom - r_top) / 2)
        cv2.line(panel, (x, zero), (x, y), colour, 3)
    _text(panel, f"+{limit:.1%}", (2, r_top + 10), 0.33)
    _text(panel, f"-{limit:.1%}", (2, r_bottom), 0.33)
    _text(panel, "residual", (x0 + 4, r_top + 12), 0.33, _GRID)
    return panel


def draw_fits(calibration: ColourCalibration) -> np.ndarray:
    """The picture (see the module docstring) as an (H, W, 3) uint8 RGB array."""
    rows = [np.concatenate([_panel(calibration.channel_fit(eye, c)) for c in calibration.channels], axis=1)
            for eye in EYES]  # fmt: skip
    image = np.concatenate(rows, axis=0)
    footer = np.full((FOOTER_H, image.shape[1], 3), _PAPER, np.uint8)
    for row, eye in enumerate(EYES):
        shares = ", ".join(f"{c} {s:.2%}" for c, s in zip(calibration.written_channels, calibration.crosstalk[eye],
                                                          strict=True))  # fmt: skip
        _text(footer, f"{eye} eye crosstalk (the other eye's light through its filter): {shares}", (8, 16 + 18 * row))
    return np.concatenate([image, footer], axis=0)


def write_fit_png(path: Path, calibration: ColourCalibration) -> None:
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(draw_fits(calibration), cv2.COLOR_RGB2BGR))
    if not ok:
        raise CalibrationError(f"encoding the fit picture '{path}' as PNG failed")
    write_file(path, encoded.tobytes(), "fit picture", error=CalibrationError)
