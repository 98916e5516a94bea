"""Overlays drawn over the stimulus: fixation spot, photodiode patch, eye/frame tag.

The descriptions, plain frozen data with no GL: `FixationSpot` and the per-refresh `OverlayState`
travel in a `StereoPlan`; the static `PhotodiodePatch` (corner, size) and `SyncMark` are part of the
compositor settings. The compositor's buffer pass draws each eye's tag as part of that eye's picture,
and in the combined modes its fixation spot too (so that interleaving and anaglyph mixing treat them as
the eye's); `presenter.gpu.overlay_painter` draws the rest over the buffer after it.

- Fixation spot: a disc at the same place in both displayed eyes' views (normalised [-1, 1], +y up,
  radius a fraction of the view height, as in the rig and presenter.core), following the eye's scale,
  offset and mirror; `dim_luminance` replaces `luminance` while dimmed.
- Photodiode patch: a square in a corner of every physical buffer, white or black as the plan says
  (the rule, white at a trial's onset and toggling with every frame, is the core's:
  `presenter.core.photodiode_white`).
- Sync mark (frame-sequential output): a line along the bottom of each buffer, or a square in a
  corner, white in the left eye's buffer and black in the right's, for a shutter-glasses emitter
  that follows the picture (`SyncMark`).
- Tag: the test pattern's machine-readable eye/frame tag (`protocol.testpattern`) for the displayed
  eye and the frame shown, at the top-left of each eye image, for checking a rig by eye or by camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol, get_args

from presenter.errors import PresenterError, RigError

__all__ = [
    "CORNERS",
    "Corner",
    "FixationLike",
    "FixationSpot",
    "OverlayState",
    "PhotodiodePatch",
    "SyncMark",
    "fixation_spot",
]


class FixationLike(Protocol):
    """What a rig's FixationConfig and the core's FixationState both have."""

    @property
    def visible(self) -> bool: ...
    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def radius(self) -> float: ...
    @property
    def luminance(self) -> float: ...
    @property
    def dim_luminance(self) -> float: ...


Corner = Literal["top-left", "top-right", "bottom-left", "bottom-right"]
CORNERS: tuple[Corner, ...] = get_args(Corner)


@dataclass(frozen=True, slots=True, kw_only=True)
class FixationSpot:
    """A fixation disc in each eye's view (the eye's region): `x`, `y` in [-1, 1] of the view (centre 0,
    +x right, +y up), `radius` a fraction of the view height; grey levels in [0, 1]."""

    x: float = 0.0
    y: float = 0.0
    radius: float = 0.01
    luminance: float = 1.0
    dim_luminance: float = 0.3

    def __post_init__(self) -> None:
        values = (self.x, self.y, self.radius, self.luminance, self.dim_luminance)
        if not all(math.isfinite(v) for v in values):
            raise PresenterError(f"fixation spot {values}: expected finite numbers")
        if not 0.0 < self.radius <= 0.5:
            raise PresenterError(f"fixation radius {self.radius}: expected 0 < radius <= 0.5 (of the view height)")
        for name in ("luminance", "dim_luminance"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise PresenterError(f"fixation {name} {value}: expected a grey level in [0, 1]")


def fixation_spot(fixation: FixationLike) -> FixationSpot | None:
    """The spot of a rig's [overlays.fixation] or the core's FixationState; None where not visible."""
    if not fixation.visible:
        return None
    return FixationSpot(
        x=fixation.x, y=fixation.y, radius=fixation.radius,
        luminance=fixation.luminance, dim_luminance=fixation.dim_luminance,
    )  # fmt: skip


@dataclass(frozen=True, slots=True, kw_only=True)
class PhotodiodePatch:
    """The photodiode square: which corner of each physical buffer, and its side in pixels."""

    corner: Corner = "bottom-left"
    size_px: int = 40

    def __post_init__(self) -> None:
        if self.corner not in CORNERS:
            raise RigError(f"photodiode corner {self.corner!r}: expected one of {', '.join(CORNERS)}")
        if self.size_px < 1:
            raise RigError(f"photodiode size {self.size_px} px: expected >= 1")


@dataclass(frozen=True, slots=True, kw_only=True)
class SyncMark:
    """Frame-sequential output's eye mark: a `line` (the bottom `size_px` rows) or a `patch` (a square
    of `size_px` in `corner`), white in the left eye's buffer, black in the right's."""

    kind: Literal["line", "patch"] = "line"
    size_px: int = 4
    corner: Corner = "bottom-right"

    def __post_init__(self) -> None:
        if self.kind not in ("line", "patch"):
            raise RigError(f"sync mark {self.kind!r}: expected line or patch")
        if self.corner not in CORNERS:
            raise RigError(f"sync corner {self.corner!r}: expected one of {', '.join(CORNERS)}")
        if self.size_px < 1:
            raise RigError(f"sync size {self.size_px} px: expected >= 1")


@dataclass(frozen=True, slots=True, kw_only=True)
class OverlayState:
    """Overlays of one refresh: `fixation=None` hides the spot; the photodiode patch (when the settings
    have one) is white when `photodiode_white`, black otherwise."""

    fixation: FixationSpot | None = None
    fixation_dimmed: bool = False
    photodiode_white: bool = False
