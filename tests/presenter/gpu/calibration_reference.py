"""Test helpers: rigs of display calibrations, and what each buffer must show, computed in numpy.

The reference is written from the rig keys' documented meaning (docs/quickstart.md), not from the
presenter's code: per channel, d = matrix · gain · v^target_gamma in linear light; with crosstalk
d' = f + (1 - f) d and x_L = (d'_L - c_L d'_R) / (1 - c_L c_R); the code shown is the display's
transfer inverted at clamp(x, 0, 1) (x^(1/gamma), or np.interp over the measured table).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from presenter.gpu.screen_regions import COMBINED_MODES, eye_regions
from presenter.gpu.settings import CompositorSettings

OTHER = {"left": "right", "right": "left"}


def _rows(gammas: tuple[float, float, float], count: int, black: float, scale: float) -> str:
    codes = np.linspace(0.0, 1.0, count)
    lines = ["code,r,g,b"]
    for code in codes:
        lines.append(",".join(f"{v:.9g}" for v in (code, *(black + scale * code**g for g in gammas))))
    return "\n".join(lines) + "\n"


RESPONSE_FILES = {  # measured in "cd/m2": a black level, then a power law per channel
    "left.csv": _rows((2.2, 2.0, 2.5), 33, 0.2, 100.0),
    "right.csv": _rows((2.6, 2.3, 1.9), 9, 0.5, 40.0),
}

CORRECTIONS: dict[str, dict[str, dict[str, Any]]] = {
    "gamma": {"left": {"colour": {"gamma": [2.0, 2.4, 1.8]}}, "right": {"colour": {"gamma": 2.6, "target_gamma": 1.0}}},
    "response": {"left": {"colour": {"response": "left.csv"}},
                 "right": {"colour": {"response": "right.csv", "target_gamma": 2.4}}},
    "gain": {"left": {"colour": {"gain_rgb": [0.8, 0.9, 0.7]}}, "right": {"colour": {"gain_rgb": [1.0, 0.6, 0.9]}}},
    "matrix": {"left": {"colour": {"matrix": [[0.9, 0.05, 0.02], [0.03, 0.85, 0.04], [0.01, 0.02, 0.8]]}},
               "right": {"colour": {"matrix": [[0.7, 0.1, 0.0], [0.0, 0.95, 0.0], [0.05, 0.0, 0.9]]}}},
    "crosstalk": {"left": {"crosstalk": [0.03, 0.05, 0.02], "crosstalk_floor": 0.06},
                  "right": {"crosstalk": 0.04, "crosstalk_floor": [0.05, 0.0, 0.1]}},
    # the same for both eyes: the eyes' backgrounds are alike (the compositor's clear colour, not the pass)
    "alike": {eye: {"colour": {"gamma": 2.4, "gain_rgb": [0.8, 0.9, 0.7]}, "crosstalk": 0.03, "crosstalk_floor": 0.04}
              for eye in ("left", "right")},
    "all": {"left": {"colour": {"response": "left.csv", "target_gamma": 2.0, "gain_rgb": [0.8, 0.9, 0.7],
                                "matrix": [[0.9, 0.05, 0.02], [0.03, 0.85, 0.04], [0.01, 0.02, 0.8]]},
                     "crosstalk": [0.03, 0.05, 0.02], "crosstalk_floor": 0.06},
            "right": {"colour": {"gamma": [2.6, 2.1, 2.3], "gain_rgb": [1.0, 0.6, 0.9],
                                 "matrix": [[0.7, 0.1, 0.0], [0.0, 0.95, 0.0], [0.05, 0.0, 0.9]]},
                      "crosstalk": 0.04, "crosstalk_floor": [0.05, 0.0, 0.1]}},
}  # fmt: skip


def write_rig(folder: Path, mode: str, size_px: tuple[int, int], eyes: dict[str, Any], *, swap: bool = False) -> Path:
    """An offscreen rig of `mode` with the eye tables `eyes` (and the response files beside it)."""
    for name, text in RESPONSE_FILES.items():
        (folder / name).write_text(text, encoding="utf-8")
    rig = {"schema_version": 1, "output": {"mode": mode},
           "display": {"kind": "offscreen", "size_px": list(size_px)}, "eyes": {"swap_eyes": swap, **eyes}}  # fmt: skip
    path = folder / "calibrated.toml"
    path.write_bytes(tomli_w.dumps(rig).encode("utf-8"))
    return path


def _per_channel(value: Any, default: float) -> np.ndarray:
    return np.broadcast_to(np.asarray(default if value is None else value, dtype=float), (3,))


def _linear(v: np.ndarray, eye: dict[str, Any]) -> np.ndarray:
    colour = eye.get("colour", {})
    target = colour.get("target_gamma", 2.2)
    matrix = np.asarray(colour.get("matrix", np.eye(3)), dtype=float) @ np.diag(
        _per_channel(colour.get("gain_rgb"), 1.0)
    )
    return np.einsum("ij,hwj->hwi", matrix, v**target)


def _inverse_transfer(x: np.ndarray, eye: dict[str, Any], folder: Path) -> np.ndarray:
    colour = eye.get("colour", {})
    if "response" in colour:
        table = np.loadtxt(folder / colour["response"], delimiter=",", skiprows=1)
        codes, luminance = table[:, 0], table[:, 1:]
        normalised = (luminance - luminance[0]) / (luminance[-1] - luminance[0])
        return np.stack([np.interp(x[..., c], normalised[:, c], codes) for c in range(3)], axis=-1)
    gamma = _per_channel(colour.get("gamma"), colour.get("target_gamma", 2.2))
    return x ** (1.0 / gamma)


def shown(v: dict[str, np.ndarray], eyes: dict[str, Any], folder: Path, *, crosstalk: bool) -> dict[str, np.ndarray]:
    """Display eye -> the codes (floats in [0, 1]) it is shown for stimulus values `v` (display eye ->
    (H, W, 3) in [0, 1], the other eye's at the same place of its view)."""
    linear = {eye: _linear(v[eye], eyes.get(eye, {})) for eye in v}
    out = {}
    for eye in v:
        x = linear[eye]
        if crosstalk:
            own, other = eyes.get(eye, {}), eyes.get(OTHER[eye], {})
            c_own, c_other = _per_channel(own.get("crosstalk"), 0.0), _per_channel(other.get("crosstalk"), 0.0)
            f_own, f_other = (
                _per_channel(own.get("crosstalk_floor"), 0.0),
                _per_channel(other.get("crosstalk_floor"), 0.0),
            )
            wanted = f_own + (1.0 - f_own) * linear[eye]
            leaking = f_other + (1.0 - f_other) * linear[OTHER[eye]]
            x = (wanted - c_own * leaking) / (1.0 - c_own * c_other)
        out[eye] = _inverse_transfer(np.clip(x, 0.0, 1.0), eyes.get(eye, {}), folder)
    return out


def expected_buffers(settings: CompositorSettings, codes: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """What each physical buffer holds (8-bit, rounded) when display eye e is shown `codes[e]` over
    its whole region; anaglyphs mix them with the mode's matrices."""
    width, height = settings.size_px
    buffers: dict[str, np.ndarray] = {name: np.zeros((height, width, 3)) for name in settings.surface_names}
    if settings.mode in COMBINED_MODES:
        rows, cols = np.mgrid[0:height, 0:width]
        if settings.mode == "anaglyph":
            from presenter.gpu.colour import anaglyph_matrices

            left, right = anaglyph_matrices(settings.anaglyph, gains=settings.anaglyph_gains)
            mixed = np.einsum("ij,hwj->hwi", left, codes["left"]) + np.einsum("ij,hwj->hwi", right, codes["right"])
            buffers["screen"] = np.clip(mixed, 0.0, 1.0)
        else:
            index = {"row-interleaved": rows, "column-interleaved": cols, "checkerboard": rows + cols}[settings.mode]
            parity = {"row-interleaved": settings.left_row_parity, "column-interleaved": settings.left_column_parity,
                      "checkerboard": settings.left_cell_parity}[settings.mode]  # fmt: skip
            is_left = index % 2 == (0 if parity == "even" else 1)
            buffers["screen"] = np.where(is_left[..., None], codes["left"], codes["right"])
    else:
        for region in eye_regions(settings):
            x, y, w, h = region.rect.pixels()
            buffers[region.surface][y : y + h, x : x + w] = codes[region.display_eye]
    return {name: np.round(buffer * 255.0) for name, buffer in buffers.items()}
