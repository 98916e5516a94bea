"""What the pure core (`presenter.core.PresenterCore`) takes from a rig."""

from __future__ import annotations

from presenter.core import CoreConfig, FixationState
from presenter.rig.schema import Rig

__all__ = ["core_config", "core_refresh_hz"]


def core_refresh_hz(rig: Rig) -> float:
    """The refresh of the core's vsync grid: the display's, or half of it for frame-sequential output
    (each plan is shown on two refreshes, the left eye's then the right's)."""
    rate = rig.display.refresh_hz
    return rate / 2.0 if rig.output.mode == "frame-sequential" else rate


def core_config(rig: Rig) -> CoreConfig:
    """The core's configuration: refresh, resampling, takeover and the fixation spot's start state."""
    f = rig.overlays.fixation
    return CoreConfig(
        refresh_hz=core_refresh_hz(rig),
        allow_resample=rig.display.allow_resample,
        allow_takeover=rig.controllers.allow_takeover,
        fixation=FixationState(
            visible=f.visible, x=f.x, y=f.y, radius=f.radius, luminance=f.luminance, dim_luminance=f.dim_luminance
        ),
    )
