"""The per-refresh input of the compositor: which layer each eye shows, and the overlay state.

A `StereoPlan` is plain frozen data (one per image the scheduler has drawn, made from the picture
of a `presenter.core.FramePlan`); the compositor executes it and decides nothing. `left`/`right`
name the stimulus' left- and right-eye layers; which displayed eye gets which is the compositor
settings' `swap_eyes`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from presenter.errors import PresenterError
from presenter.gpu.overlays import OverlayState, fixation_spot

if TYPE_CHECKING:
    from presenter.core import FramePlan

__all__ = ["LayerRef", "StereoPlan", "plan_from_frame_plan"]


@dataclass(frozen=True, slots=True, kw_only=True)
class LayerRef:
    """Frame `frame` (0-based) of resident stimulus `stimulus_id`."""

    stimulus_id: str
    frame: int

    def __post_init__(self) -> None:
        if self.frame < 0:
            raise PresenterError(f"layer of {self.stimulus_id!r}: frame {self.frame}: expected >= 0")


@dataclass(frozen=True, slots=True, kw_only=True)
class StereoPlan:
    """One stereo frame: the stimulus' left and right layers (None: background only) and overlays."""

    left: LayerRef | None = None
    right: LayerRef | None = None
    overlays: OverlayState = field(default_factory=OverlayState)

    @classmethod
    def of(cls, stimulus_id: str, frame: int, overlays: OverlayState | None = None) -> StereoPlan:
        """Both eyes of frame `frame` of one stimulus."""
        return cls(
            left=LayerRef(stimulus_id=stimulus_id, frame=frame),
            right=LayerRef(stimulus_id=stimulus_id, frame=frame),
            overlays=overlays or OverlayState(),
        )


def plan_from_frame_plan(frame_plan: FramePlan) -> StereoPlan:
    """The compositor's plan for the picture of one `presenter.core.FramePlan` (blank, a trial frame,
    or a held frame): plans with the same picture give the same StereoPlan."""
    picture = frame_plan.picture
    fixation = picture.fixation
    overlays = OverlayState(
        fixation=None if fixation is None else fixation_spot(fixation),
        fixation_dimmed=fixation is not None and fixation.dimmed,
        photodiode_white=picture.photodiode,
    )
    stimulus_id = picture.stimulus_id
    if stimulus_id is None:
        return StereoPlan(overlays=overlays)
    left = None if picture.left_frame is None else LayerRef(stimulus_id=stimulus_id, frame=picture.left_frame)
    right = None if picture.right_frame is None else LayerRef(stimulus_id=stimulus_id, frame=picture.right_frame)
    return StereoPlan(left=left, right=right, overlays=overlays)
