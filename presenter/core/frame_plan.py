"""The frame plan: a frozen description of what one refresh shows, for the GL side to execute.

The core makes one `FramePlan` per refresh (`PresenterCore.plan`); the compositor draws it without
consulting anything else that changes during playback. Content is `blank` (background only),
`frame` (a trial's frame) or `hold` (the last frame of a trial stopped with hold, outside any trial).
A plan's `picture` is what its image shows, whatever vsync or trial it is for: the scheduler
(`presenter.core.scheduler`) keeps track of which picture each image holds, and draws only what no
image holds yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from presenter.core.errors import OUT_OF_RANGE, CoreError

__all__ = ["Content", "FixationState", "FramePlan", "Picture", "TrialId"]

Content = Literal["blank", "frame", "hold"]
TrialId = int | str


@dataclass(frozen=True, slots=True, kw_only=True)
class FixationState:
    """The fixation spot, drawn in each eye's view.

    `x`, `y` are normalised view coordinates in [-1, 1] (centre 0, +y up); `radius` is a fraction of
    the view height; luminances are 0..1 grey; `dimmed` selects `dim_luminance`. Values out of range
    are refused on construction (CoreError `out_of_range` naming the field), so every state is valid.
    """

    visible: bool = False
    x: float = 0.0
    y: float = 0.0
    radius: float = 0.01
    luminance: float = 1.0
    dim_luminance: float = 0.3
    dimmed: bool = False

    def __post_init__(self) -> None:
        for name, (low, high, allowed) in _RANGES.items():
            value = getattr(self, name)
            low_ok = value > low if name == "radius" else value >= low
            if not (math.isfinite(value) and low_ok and value <= high):
                raise CoreError(f"fixation {name} = {value!r}; allowed {allowed}", code=OUT_OF_RANGE)

    def changed(
        self,
        *,
        visible: bool | None = None,
        x: float | None = None,
        y: float | None = None,
        radius: float | None = None,
        luminance: float | None = None,
        dim_luminance: float | None = None,
        dimmed: bool | None = None,
    ) -> FixationState:
        """A copy with the fields that are not None changed (as a `fixation` command gives them)."""
        return replace(
            self,
            visible=self.visible if visible is None else visible,
            x=self.x if x is None else x,
            y=self.y if y is None else y,
            radius=self.radius if radius is None else radius,
            luminance=self.luminance if luminance is None else luminance,
            dim_luminance=self.dim_luminance if dim_luminance is None else dim_luminance,
            dimmed=self.dimmed if dimmed is None else dimmed,
        )


_RANGES: dict[str, tuple[float, float, str]] = {
    "x": (-1.0, 1.0, "-1..1 (normalised, centre 0)"),
    "y": (-1.0, 1.0, "-1..1 (normalised, centre 0, +y up)"),
    "radius": (0.0, 0.5, "0 < radius <= 0.5 (fraction of the view height)"),
    "luminance": (0.0, 1.0, "0..1"),
    "dim_luminance": (0.0, 1.0, "0..1"),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class FramePlan:
    """What to draw for one refresh, and where it belongs.

    `left_frame`/`right_frame` are stimulus frame indices (the GPU side maps them to texture arrays and
    layers; they are equal today, kept per eye for the compositor). `position` is the index in the
    played sequence, counting across loops; `photodiode` True means the patch is white.
    """

    vsync: int  # the vsync this plan is drawn for
    t_target: float  # its predicted time
    content: Content
    stimulus_id: str | None = None
    trial_id: TrialId | None = None
    left_frame: int | None = None
    right_frame: int | None = None
    position: int | None = None
    loop: int | None = None
    onset: bool = False
    photodiode: bool = False
    fixation: FixationState

    @property
    def picture(self) -> Picture:
        """What this plan's image shows (the same pixels for every plan with the same picture)."""
        shown = None if self.content == "blank" else self.stimulus_id
        return Picture(
            stimulus_id=shown,
            left_frame=None if shown is None else self.left_frame,
            right_frame=None if shown is None else self.right_frame,
            photodiode=self.photodiode,
            fixation=self.fixation if self.fixation.visible else None,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class Picture:
    """The content of one image: the stimulus' frame per eye (None: background only), the photodiode
    patch (True: white) and the fixation spot (None: not shown)."""

    stimulus_id: str | None = None
    left_frame: int | None = None
    right_frame: int | None = None
    photodiode: bool = False
    fixation: FixationState | None = None
