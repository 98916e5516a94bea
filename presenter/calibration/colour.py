"""The colour calibration of both eyes from the readings: fits per eye and channel, crosstalk, the rig keys.

    result = calibrate_colour(readings, channels=("white", "red", "green", "blue"), fit="gamma")
    changes, remove = result.rig_changes({"left": "lab-left-response.csv", ...})   # for rig_copy
    text = result.response_csv("left")                                             # --fit lut

The keys (the rig's agreed names): `[eyes.<eye>.colour] gamma = [g_r, g_g, g_b]` (one number where white
is the only channel) or `response = "FILE.csv"` (header `code,r,g,b`, code the drive level 0..1, each
column the normalised monotone response: 0 first, 1 last, strictly increasing), the other of the two
removed; and `[eyes.<eye>] crosstalk = [c_r, c_g, c_b]` (one number where white is the only channel).
`target_gamma` and every other key are left as the rig has them. White, when measured beside the
primaries, is fitted and drawn as a check (a display whose white is not the sum of its primaries shows
it), not written.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from presenter.calibration.crosstalk import measure_crosstalk
from presenter.calibration.fit import Array, GammaFit, ResponseFit, falls, fit_gamma, fit_response
from presenter.calibration.readings import PRIMARIES, Channel, Readings
from presenter.media.frames import EYES, Eye

__all__ = ["FITS", "ChannelFit", "ColourCalibration", "FitKind", "calibrate_colour"]

FitKind = Literal["gamma", "lut"]
FITS: tuple[FitKind, ...] = get_args(FitKind)


@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelFit:
    eye: Eye
    channel: Channel
    levels: Array
    luminance: Array
    gamma: GammaFit | None  # --fit gamma
    response: ResponseFit | None  # --fit lut
    falls: tuple[tuple[float, float], ...]  # (level, share of the range) of readings below a lower level's

    def curve(self, levels: Array) -> Array:
        fitted = self.gamma or self.response
        if fitted is None:
            raise ValueError("a channel fit has a gamma or a response")
        return fitted.curve(levels)

    @property
    def residuals(self) -> Array:
        fitted = self.gamma or self.response
        return np.zeros(0) if fitted is None else fitted.residuals

    def summary(self) -> str:
        fitted = f"gamma {self.gamma.gamma:.3f}" if self.gamma else f"table of {self.levels.size} levels"
        rms = float(np.sqrt(np.mean(self.residuals**2)))
        fell = f", {len(self.falls)} readings fell (most {max(s for _, s in self.falls):.1%})" if self.falls else ""
        return (f"{self.eye} {self.channel}: {fitted}, black {self.luminance[0]:g}, full {self.luminance[-1]:g}, "
                f"residual rms {rms:.2%}{fell}")  # fmt: skip


@dataclass(frozen=True, slots=True, kw_only=True)
class ColourCalibration:
    fit: FitKind
    channels: tuple[Channel, ...]
    fits: tuple[ChannelFit, ...]
    crosstalk: dict[Eye, tuple[float, ...]]

    def channel_fit(self, eye: Eye, channel: Channel) -> ChannelFit:
        return next(f for f in self.fits if f.eye == eye and f.channel == channel)

    @property
    def written_channels(self) -> tuple[Channel, ...]:
        """The channels the keys come from: the primaries, or white alone."""
        return tuple(c for c in self.channels if c in PRIMARIES) or ("white",)

    def _per_channel(self, eye: Eye, values: Sequence[float]) -> float | list[float]:
        if self.written_channels == ("white",):
            return values[0]
        by_channel = dict(zip(self.written_channels, values, strict=True))
        return [by_channel[c] for c in PRIMARIES]

    def gammas(self, eye: Eye) -> float | list[float]:
        return self._per_channel(eye, [round(self._gamma(eye, c), 4) for c in self.written_channels])

    def _gamma(self, eye: Eye, channel: Channel) -> float:
        fitted = self.channel_fit(eye, channel).gamma
        if fitted is None:
            raise ValueError("gammas of a --fit lut calibration")
        return fitted.gamma

    def crosstalk_key(self, eye: Eye) -> float | list[float]:
        return self._per_channel(eye, [round(share, 5) for share in self.crosstalk[eye]])

    def response_csv(self, eye: Eye) -> str:
        """The `response` CSV of `eye` (`code,r,g,b`; white alone fills all three)."""
        columns = []
        for channel in ("red", "green", "blue") if self.written_channels != ("white",) else ("white",) * 3:
            response = self.channel_fit(eye, channel).response
            if response is None:
                raise ValueError("a response table of a --fit gamma calibration")
            columns.append(response.values)
        levels = self.channel_fit(eye, self.written_channels[0]).levels
        rows = ["code,r,g,b"] + [
            f"{level:.9f},{r:.9f},{g:.9f},{b:.9f}" for level, r, g, b in zip(levels, *columns, strict=True)
        ]
        return "\n".join(rows) + "\n"

    def rig_changes(
        self, response_files: dict[Eye, str]
    ) -> tuple[dict[str, dict[str, Any]], dict[str, tuple[str, ...]]]:
        """(table -> keys to set, table -> keys to remove) for `presenter.calibration.rig_copy`;
        `response_files` names each eye's CSV as the rig copy refers to it (--fit lut)."""
        changes: dict[str, dict[str, Any]] = {}
        remove: dict[str, tuple[str, ...]] = {}
        for eye in EYES:
            colour = f"eyes.{eye}.colour"
            if self.fit == "gamma":
                changes[colour] = {"gamma": self.gammas(eye)}
                remove[colour] = ("response",)
            else:
                changes[colour] = {"response": response_files[eye]}
                remove[colour] = ("gamma",)
            changes[f"eyes.{eye}"] = {"crosstalk": self.crosstalk_key(eye)}
        return changes, remove

    def text(self) -> list[str]:
        lines = [fit.summary() for fit in self.fits]
        for eye in EYES:
            shares = ", ".join(f"{c} {s:.2%}" for c, s in zip(self.written_channels, self.crosstalk[eye], strict=True))
            lines.append(f"{eye} crosstalk (the other eye's light through the {eye} filter): {shares}")
        return lines


def calibrate_colour(readings: Readings, *, channels: Sequence[Channel], fit: FitKind) -> ColourCalibration:
    """Fit every eye and channel of the colour sweep and measure crosstalk (see the module docstring)."""
    fits = []
    for eye in EYES:
        for channel in channels:
            sweep = sorted((p.level, value) for p, value in readings.items()
                           if p.eye == eye and p.channel == channel and not p.crosstalk)  # fmt: skip
            levels = np.array([level for level, _ in sweep])
            luminance = np.array([value for _, value in sweep])
            what = f"{eye} eye {channel} readings"
            fits.append(ChannelFit(
                eye=eye, channel=channel, levels=levels, luminance=luminance,
                gamma=fit_gamma(levels, luminance, what=what) if fit == "gamma" else None,
                response=fit_response(levels, luminance, what=what) if fit == "lut" else None,
                falls=tuple(falls(levels, luminance)),
            ))  # fmt: skip
    return ColourCalibration(fit=fit, channels=tuple(channels), fits=tuple(fits),
                             crosstalk=measure_crosstalk(readings, channels))  # fmt: skip
