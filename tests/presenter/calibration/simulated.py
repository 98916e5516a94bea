"""A simulated stereo display for the calibration tests: known gammas, crosstalk and noise, read like a photometer.

Each eye's projector emits, per primary, `black + peak * code ** gamma`; what one filter passes is its
own projector's light plus `crosstalk` times the other's, plus ambient light; the photometer multiplies
each reading by (1 + N(0, noise)).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from presenter.calibration.readings import Patch, other_eye

PEAKS = (30.0, 80.0, 10.0)  # cd/m2 of each primary at full drive


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulatedDisplay:
    gammas: dict[str, tuple[float, float, float]]
    crosstalk: dict[str, tuple[float, float, float]] = field(default_factory=lambda: {"left": (0.0,) * 3,
                                                                                       "right": (0.0,) * 3})  # fmt: skip
    black: float = 0.05  # per primary, cd/m2
    ambient: float = 0.2
    noise: float = 0.01  # relative, per reading

    def emitted(self, eye: str, rgb: Sequence[float]) -> float:
        return sum(self.black + peak * level ** gamma for peak, level, gamma in zip(PEAKS, rgb, self.gammas[eye],
                                                                                      strict=True))  # fmt: skip

    def through(self, patch: Patch) -> float:
        """What the filter passes, noise-free: its own eye's light, the other's leak, ambient."""
        shown = {patch.eye: patch.rgb, other_eye(patch.eye): (0.0, 0.0, 0.0)}
        own, leaking = patch.filter, other_eye(patch.filter)
        channel = ("red", "green", "blue").index(patch.channel) if patch.channel != "white" else None
        leak = self.crosstalk[own][channel] if channel is not None else float(np.mean(self.crosstalk[own]))
        return self.emitted(own, shown[own]) + leak * self.emitted(leaking, shown[leaking]) + self.ambient

    def read(self, patches: Sequence[Patch], *, seed: int) -> dict[Patch, float]:
        rng = np.random.default_rng(seed)
        return {p: self.through(p) * (1.0 + rng.normal(0.0, self.noise)) for p in patches}
