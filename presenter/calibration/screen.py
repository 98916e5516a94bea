"""What a display calibration shows, through the rig's own output: full-field patches and the dot grid.

    rig = measurement_rig(Path("lab.toml"))           # the rig with every correction and overlay off
    with CalibrationScreen(rig) as screen:            # the rig's output: windows, fullscreen or offscreen
        screen.show_patch(patch)                      # one eye one level of one channel, the other black
        screen.show_grid("left", grid)                # the dot grid on one eye, in its buffer's pixels
        images = screen.read_back()                   # {"left": (H, W, 3) uint8, ...} where it can

Both are drawn by the presenter's compositor into the rig's buffers, as a stimulus is: a patch is one
frame of a small uniform image stretched over the eye's region (its display aspect is the region's,
so it fills it), the grid one frame of the eye region's size drawn texel for texel. For that the
measurement rig has the eyes' transforms neutral (no mirroring, offset or scale), no overlays (no
photodiode patch, fixation spot or tag) and none of the calibration keys (colour, crosstalk,
corners, mesh): the readings and the photographs are of the display's own response and placement,
which the keys written afterwards correct. Frame-sequential rigs, which show one buffer a refresh,
are refused.
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from presenter.calibration.dot_grid import DotGrid
from presenter.calibration.readings import Patch
from presenter.errors import CalibrationError, RigError
from presenter.gpu.overlays import OverlayState
from presenter.gpu.preload import preload
from presenter.gpu.screen_regions import eye_regions
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource, Eye
from presenter.rig import Rig, parse_rig
from presenter.rig.files import MAX_RIG_BYTES
from presenter.service.app import make_output
from protocol.schema import load_toml

__all__ = ["CALIBRATION_KEYS", "CalibrationScreen", "measurement_rig", "neutral_eye_keys"]

# The per-eye keys the calibration writes (and the geometry helper's mesh): off while measuring.
CALIBRATION_KEYS = ("colour", "crosstalk", "crosstalk_floor", "corners_px", "mesh")
_PATCH_TEXELS = 8


def neutral_eye_keys() -> dict[str, Any]:
    """An eye's transform keys at their neutral values."""
    return {"mirror_h": False, "mirror_v": False, "offset_px": [0.0, 0.0], "scale": 1.0}


def measurement_rig(path: Path) -> Rig:
    """The rig at `path` as the calibration shows through it (see the module docstring)."""
    table = load_toml(path, "rig", error=RigError, max_bytes=MAX_RIG_BYTES)
    eyes = table.setdefault("eyes", {})
    overlays = table.setdefault("overlays", {})
    if not isinstance(eyes, dict) or not isinstance(overlays, dict):
        raise RigError(f"rig '{path}': [eyes] and [overlays] must be tables")
    for eye in ("left", "right"):
        keys = eyes.setdefault(eye, {})
        if not isinstance(keys, dict):
            raise RigError(f"rig '{path}' [eyes.{eye}]: expected a table")
        for key in CALIBRATION_KEYS:
            keys.pop(key, None)
        keys.update(neutral_eye_keys())
    overlays["tag"] = False
    for name, switch in (("photodiode", "enabled"), ("fixation", "visible")):
        section = overlays.setdefault(name, {})
        if isinstance(section, dict):
            section[switch] = False
    rig = parse_rig(table, source=str(path))
    if rig.output.mode == "frame-sequential":
        raise CalibrationError(f"rig '{path}' [output] mode = 'frame-sequential': calibrate-display shows both "
                               "buffers at once; calibrate each projector with a dual-projector or quad-buffer rig")  # fmt: skip
    return rig


class CalibrationScreen:
    """The rig's output, showing one patch or grid at a time (see the module docstring)."""

    def __init__(self, rig: Rig, *, ctx: Any = None) -> None:
        self.rig = rig
        self.output = make_output(rig, ctx=ctx)
        self._shown: str | None = None
        self._count = 0

    def __enter__(self) -> CalibrationScreen:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def region_size(self, eye: Eye) -> tuple[int, int]:
        """The eye region's size in buffer pixels (the dot grid's size for that eye)."""
        region = next(r for r in eye_regions(self.output.settings) if r.display_eye == eye)
        _, _, width, height = region.rect.pixels()
        return width, height

    def _show(self, left: np.ndarray, right: np.ndarray, aspect: float) -> None:
        if self._shown is not None:
            self.output.residency.unload(self._shown)
        self._count += 1
        self._shown = f"calibration-{self._count}"
        preload(self.output.residency, ArraySource.from_rgb(left[None], right[None], stimulus_id=self._shown,
                                                            display_aspect=aspect))  # fmt: skip
        self.output.render(StereoPlan.of(self._shown, 0, OverlayState()))
        self.output.present()

    def show_patch(self, patch: Patch) -> None:
        """`patch.eye` at the patch's codes, the other eye black."""
        width, height = self.region_size(patch.eye)
        shown = np.zeros((_PATCH_TEXELS, _PATCH_TEXELS, 3), np.uint8)
        shown[...] = [round(value * 255) for value in patch.rgb]
        black = np.zeros_like(shown)
        left, right = (shown, black) if patch.eye == "left" else (black, shown)
        self._show(left, right, width / height)

    def show_grid(self, eye: Eye, grid: DotGrid) -> None:
        """The dot grid on `eye`, the other eye black; `grid.size_px` must be the eye region's."""
        size = self.region_size(eye)
        if grid.size_px != size:
            raise CalibrationError(f"dot grid of {grid.size_px[0]}x{grid.size_px[1]} px: the {eye} eye's region is "
                                   f"{size[0]}x{size[1]}")  # fmt: skip
        image = np.repeat(grid.image()[..., None], 3, axis=2)
        black = np.zeros_like(image)
        left, right = (image, black) if eye == "left" else (black, image)
        self._show(left, right, size[0] / size[1])

    def poll(self) -> None:
        """Keep the windows responsive while waiting for a reading (a window output only)."""
        poll = getattr(self.output, "poll", None)
        if poll is not None:
            poll()

    def read_back(self) -> dict[str, np.ndarray] | None:
        images = self.output.read_back()
        return None if images is None else dict(images)

    def close(self) -> None:
        self.output.close()
