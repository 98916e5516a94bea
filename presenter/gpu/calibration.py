"""The display calibration the buffer pass applies per displayed eye: colour and crosstalk (CPU side).

An `EyeCalibration` is one displayed eye's rig keys (presenter/rig/colour.py) in the shape the pass
takes; `pass_calibration(mode, left, right)` says which corrections a mode's pass compiles in (its defines:
none where the rig asks for none, so that the pass costs what it did), their uniforms and the
texels of the measured responses' texture. Per channel, for a stimulus value v in [0, 1]
(buffer.frag.glsl's `calibrated`, written out in docs/quickstart.md):

    d_e   = M_e · v_e^target_gamma_e                 M_e = matrix_e · diag(gain_rgb_e), linear light
    d'_e  = f_e + (1 - f_e) · d_e                     f: crosstalk_floor (crosstalk only)
    x_L   = (d'_L - c_L · d'_R) / (1 - c_L · c_R)     and x_R the same with L and R exchanged
    code  = response_e⁻¹(clamp(x_e, 0, 1))            x^(1/gamma_e), or the measured table inverted

Without crosstalk x_e = d_e. Mono output shows one eye: crosstalk and crosstalk_floor are ignored
there (the other projector shows nothing the presenter could cancel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from presenter.errors import RigError
from presenter.gpu.colour import glsl_mat3
from presenter.gpu.inverse_table import ENTRIES, TOLERANCE, gamma_table, response_table, table_error
from presenter.rig.colour import read_response

if TYPE_CHECKING:
    from presenter.rig import Rig

__all__ = ["ColourCorrection", "EyeCalibration", "PassCalibration", "eye_calibration", "pass_calibration"]

_IDENTITY3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_MONO = ("mono-left", "mono-right")


@dataclass(frozen=True, slots=True, kw_only=True)
class ColourCorrection:
    """[eyes.*.colour]: `display_gamma` per channel, or a measured `response` (codes (N,) and
    normalised luminance (N, 3) as tuples, both rising from 0 to 1) that replaces it."""

    target_gamma: float = 2.2
    display_gamma: tuple[float, float, float] = (2.2, 2.2, 2.2)
    gain_rgb: tuple[float, float, float] = (1.0, 1.0, 1.0)
    matrix: tuple[tuple[float, float, float], ...] = _IDENTITY3
    response_codes: tuple[float, ...] = ()
    response_luminance: tuple[tuple[float, float, float], ...] = ()

    @property
    def linear_matrix(self) -> np.ndarray:
        """matrix · diag(gain_rgb): (3, 3), linear light."""
        linear: np.ndarray = np.array(self.matrix, dtype=float) @ np.diag(self.gain_rgb)
        return linear

    def linear_light(self, value: np.ndarray) -> np.ndarray:
        """The linear light a stimulus value (3,) in [0, 1] asks for: M · v^target_gamma."""
        light: np.ndarray = self.linear_matrix @ np.asarray(value, dtype=float) ** self.target_gamma
        return light

    def display_code(self, light: np.ndarray) -> np.ndarray:
        """The code (3,) the display shows linear light (3,) with, clamped to [0, 1] first."""
        x = np.clip(light, 0.0, 1.0)
        if not self.response_codes:
            code: np.ndarray = x ** (1.0 / np.asarray(self.display_gamma))
            return code
        table = np.asarray(self.response_luminance)
        return np.array([np.interp(x[c], table[:, c], self.response_codes) for c in range(3)])


@dataclass(frozen=True, slots=True, kw_only=True)
class EyeCalibration:
    """One displayed eye's calibration: its colour (None: no colour table) and its crosstalk."""

    colour: ColourCorrection | None = None
    crosstalk: tuple[float, float, float] = (0.0, 0.0, 0.0)  # of the other eye's light, per channel
    crosstalk_floor: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("crosstalk", "crosstalk_floor"):
            values = getattr(self, name)
            if len(values) != 3 or not all(0.0 <= c < 0.5 and math.isfinite(c) for c in values):
                raise RigError(f"eye {name} {values}: expected three numbers, each 0 <= c < 0.5")

    @property
    def cancels_crosstalk(self) -> bool:
        return any(self.crosstalk) or any(self.crosstalk_floor)


def eye_calibration(rig: Rig, eye: str) -> EyeCalibration:
    """The calibration of display eye `eye` ('left' or 'right') that `rig` asks for (its response
    file read again: `load_rig` checked it)."""
    config = getattr(rig.eyes, eye)
    colour = None
    if config.colour is not None:
        table = config.colour
        codes: tuple[float, ...] = ()
        luminance: tuple[tuple[float, float, float], ...] = ()
        if table.response is not None:
            response = read_response(Path(table.response), rig_source=rig.source, key=f"eyes.{eye}.colour.response")
            error = table_error(response.codes, response.luminance)
            if error > TOLERANCE:
                raise RigError(
                    f"rig {rig.source!r} [eyes.{eye}.colour] response = '{table.response}': expected a response "
                    f"that the pass' {ENTRIES}-entry inverse table holds within 1 code of 16 bits; it is "
                    f"{error * 65535:.2f} codes off (measure more rows where the curve bends)"
                )
            codes = tuple(float(c) for c in response.codes)
            luminance = tuple((float(r), float(g), float(b)) for r, g, b in response.luminance)
        colour = ColourCorrection(
            target_gamma=table.target_gamma, display_gamma=table.display_gamma, gain_rgb=table.gain_rgb,
            matrix=table.matrix, response_codes=codes, response_luminance=luminance,
        )  # fmt: skip
    return EyeCalibration(colour=colour, crosstalk=config.crosstalk, crosstalk_floor=config.crosstalk_floor)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PassCalibration:
    """What the buffer pass compiles in for a mode's calibration (`defines`), its uniforms, and the
    texels of the inverse transfer's texture (RGBA float32, (6, ENTRIES, 4): row 3e + c holds display
    eye e's cells of channel c, `presenter.gpu.inverse_table`; None when no eye has a measured response)."""

    defines: tuple[str, ...] = ()
    uniforms: dict[str, Any] = field(default_factory=dict)
    response_texels: np.ndarray | None = None
    colours: tuple[ColourCorrection, ...] = ()  # per display eye (0 left, 1 right), where calibrated
    eyes: tuple[EyeCalibration, ...] = ()

    def shown(self, eye: int, own: tuple[float, ...], other: tuple[float, ...]) -> tuple[float, float, float]:
        """What the pass shows display eye `eye` for a flat colour: `own` its stimulus value (r, g, b),
        `other` the other eye's at the same place (the shader's `calibrated`, in float64)."""
        if not self.colours:
            return (float(own[0]), float(own[1]), float(own[2]))
        light = self.colours[eye].linear_light(np.asarray(own))
        if "CROSSTALK" in self.defines:
            c, c_other = np.asarray(self.eyes[eye].crosstalk), np.asarray(self.eyes[1 - eye].crosstalk)
            f, f_other = np.asarray(self.eyes[eye].crosstalk_floor), np.asarray(self.eyes[1 - eye].crosstalk_floor)
            wanted = f + (1.0 - f) * light
            leaking = f_other + (1.0 - f_other) * self.colours[1 - eye].linear_light(np.asarray(other))
            light = (wanted - c * leaking) / (1.0 - c * c_other)
        code = self.colours[eye].display_code(light)
        return (float(code[0]), float(code[1]), float(code[2]))


def _is_diagonal(matrix: np.ndarray) -> bool:
    return bool(np.all(matrix[~np.eye(3, dtype=bool)] == 0.0))


def pass_calibration(mode: str, left: EyeCalibration, right: EyeCalibration) -> PassCalibration:
    """The calibration of the displayed eyes in output `mode` (nothing: the pass as without one)."""
    eyes = (left, right)
    crosstalk = mode not in _MONO and any(eye.cancels_crosstalk for eye in eyes)
    if not crosstalk and all(eye.colour is None for eye in eyes):
        return PassCalibration()
    # an eye without a colour table takes the defaults (gamma = target_gamma = 2.2): unchanged but
    # for rounding, and in linear light for the crosstalk
    colours = [eye.colour or ColourCorrection() for eye in eyes]
    defines = ["CALIBRATED"]
    if crosstalk:
        defines.append("CROSSTALK")
    texels = None
    if any(colour.response_codes for colour in colours):  # then every eye's transfer is a table
        defines += ["RESPONSE", f"RESPONSE_ENTRIES {ENTRIES}"]
        rows = []
        for colour in colours:
            if colour.response_codes:
                codes, luminance = np.asarray(colour.response_codes), np.asarray(colour.response_luminance)
                rows.append(response_table(codes, luminance))
            else:
                rows.append(gamma_table(colour.display_gamma))
        texels = np.concatenate([table.transpose(1, 0, 2) for table in rows]).astype(np.float32)  # (6, ENTRIES, 4)
    zero = (0.0, 0.0, 0.0)
    separable = not crosstalk and texels is None and all(_is_diagonal(colour.linear_matrix) for colour in colours)
    if separable:  # per channel, min(1, (g v^tg)^(1/gamma)) = min(1, g^(1/gamma) v^(tg/gamma)): one power or none
        powers = [tuple(colour.target_gamma / g for g in colour.display_gamma) for colour in colours]
        defines.append("SEPARABLE" if any(p != 1.0 for power in powers for p in power) else "SEPARABLE_LINEAR")
    uniforms: dict[str, Any] = {
        "target_gamma": [colour.target_gamma for colour in colours],
        "colour_matrix": [glsl_mat3(colour.linear_matrix) for colour in colours],
        "inverse_gamma": [tuple(1.0 / g for g in colour.display_gamma) for colour in colours],
        "crosstalk": [eye.crosstalk if crosstalk else zero for eye in eyes],
        "crosstalk_floor": [eye.crosstalk_floor if crosstalk else zero for eye in eyes],
    }
    if separable:
        uniforms["code_scale"] = [
            tuple(float(np.diag(colour.linear_matrix)[c]) ** (1.0 / colour.display_gamma[c]) for c in range(3))
            for colour in colours
        ]
        uniforms["code_power"] = powers
    return PassCalibration(
        defines=tuple(defines), uniforms=uniforms, response_texels=texels, colours=tuple(colours), eyes=eyes
    )
