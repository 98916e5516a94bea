"""Crosstalk from the readings: the share of the other eye's light that each eye's filter lets through.

    leaks = measure_crosstalk(readings, channels)     # {"left": (c_r, c_g, c_b), "right": (...)}

For the left eye and one primary (the same for the right, eyes exchanged):

    c_left = (through the left filter, only the right eye at full - black through the left filter)
           / (through the right filter, only the right eye at full - black through the right filter)

The full readings are the crosstalk patches (`presenter.calibration.readings`: the other eye's full
primary through this filter) and the colour sweep's top level; black is the sweep's level 0 (both eyes
black). The rig key `[eyes.left] crosstalk` takes 0 <= c < 0.5: a share a little below 0 (noise on a
filter that leaks nothing, down to `NEGATIVE_NOISE`) is written as 0; a share further below 0 or at
0.5 or more is refused (the readings are of another patch, or the filters are not crossed).
"""

from __future__ import annotations

from collections.abc import Sequence

from presenter.calibration.readings import PRIMARIES, Channel, Patch, Readings, other_eye
from presenter.errors import CalibrationError
from presenter.media.frames import EYES, Eye

__all__ = ["NEGATIVE_NOISE", "crosstalk_channels", "measure_crosstalk"]

NEGATIVE_NOISE = -0.01
CROSSTALK_LIMIT = 0.5


def crosstalk_channels(channels: Sequence[Channel]) -> tuple[Channel, ...]:
    """The channels crosstalk is measured in: the primaries among `channels`, else white."""
    return tuple(c for c in channels if c in PRIMARIES) or ("white",)


def _reading(readings: Readings, eye: Eye, channel: Channel, level: float, through: Eye) -> float:
    patch = Patch(eye=eye, channel=channel, level=level, filter=through)
    if patch not in readings:
        raise CalibrationError(f"crosstalk: no reading of {patch.name()}")
    return readings[patch]


def measure_crosstalk(readings: Readings, channels: Sequence[Channel]) -> dict[Eye, tuple[float, ...]]:
    """Each eye's crosstalk per channel of `crosstalk_channels(channels)` (see the module docstring)."""
    leaks: dict[Eye, tuple[float, ...]] = {}
    for eye in EYES:
        source = other_eye(eye)
        shares = []
        for channel in crosstalk_channels(channels):
            leaked = _reading(readings, source, channel, 1.0, eye) - _reading(readings, eye, channel, 0.0, eye)
            direct = _reading(readings, source, channel, 1.0, source) - _reading(readings, source, channel, 0.0, source)
            where = f"{eye} eye crosstalk ({channel})"
            if direct <= 0:
                raise CalibrationError(f"{where}: the {source} eye's full {channel} through its own filter is no "
                                       "brighter than black: expected a reading above black")  # fmt: skip
            share = leaked / direct
            if share < NEGATIVE_NOISE or share >= CROSSTALK_LIMIT:
                raise CalibrationError(f"{where}: {share:.4f}: expected a share from 0 to below {CROSSTALK_LIMIT} "
                                       f"(the {eye} filter passes more of the {source} eye's light than that?)")  # fmt: skip
            shares.append(max(0.0, share))
        leaks[eye] = tuple(shares)
    return leaks
