"""What the buffer pass draws of one displayed eye, in whole GL pixels (pure Python, no GL).

An `EyeSlot` is one displayed eye's picture for one refresh: its region of the buffer, the rectangle
its image is drawn in (letterboxed, scaled, offset and mirrored: `presenter.gpu.screen_regions`),
the layer it samples, its tag box and its fixation spot. The compositor hands two slots to each draw
of the pass (presenter/gpu/shaders/buffer.frag.glsl), which computes every pixel from them; `content`
is the part of the region where the eye's picture is not background, the rectangle a draw covers.

Rectangles are GL window coordinates: (x, y from the bottom, width, height), whole pixels, as the
viewports and scissors of a draw per eye were; an empty one is (0, 0, 0, 0).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from presenter.gpu.overlays import OverlayState
from presenter.gpu.screen_regions import EyeRegion, fixation_rect, image_rect, mirror_rect, tag_rect
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import LayerRef, StereoPlan
from presenter.media.frames import Eye
from protocol.testpattern import MIN_HEIGHT_PX, MIN_WIDTH_PX

__all__ = ["EMPTY", "EyeSlot", "GLRect", "eye_slot", "intersection", "union"]

GLRect = tuple[int, int, int, int]
EMPTY: GLRect = (0, 0, 0, 0)

_OTHER_EYE: dict[Eye, Eye] = {"left": "right", "right": "left"}


def _empty(rect: GLRect) -> bool:
    return rect[2] <= 0 or rect[3] <= 0


def intersection(a: GLRect, b: GLRect) -> GLRect:
    """The pixels in both rectangles (EMPTY if none)."""
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    return (x0, y0, x1 - x0, y1 - y0) if x1 > x0 and y1 > y0 else EMPTY


def union(*rects: GLRect) -> GLRect:
    """The smallest rectangle holding every non-empty one (EMPTY if none)."""
    kept = [r for r in rects if not _empty(r)]
    if not kept:
        return EMPTY
    x0, y0 = min(r[0] for r in kept), min(r[1] for r in kept)
    x1, y1 = max(r[0] + r[2] for r in kept), max(r[1] + r[3] for r in kept)
    return (x0, y0, x1 - x0, y1 - y0)


@dataclass(frozen=True, slots=True, kw_only=True)
class EyeSlot:
    """One displayed eye's picture in a buffer pass (see the module docstring)."""

    display_eye: Eye
    stimulus_eye: Eye  # the stimulus' eye it shows (the other one with swap_eyes)
    layer: LayerRef | None  # None: no image this refresh
    region: GLRect
    image: GLRect = EMPTY
    mirror: tuple[bool, bool] = (False, False)
    tag: GLRect = EMPTY
    fixation: GLRect = EMPTY
    fixation_level: float = 0.0

    @property
    def content(self) -> GLRect:
        """Where in its region the picture is not background: image, tag and spot."""
        return intersection(union(self.image, self.tag, self.fixation), self.region)


def eye_slot(
    settings: CompositorSettings, region: EyeRegion, plan: StereoPlan, display_aspect: Callable[[str], float]
) -> EyeSlot:
    """The slot of `region`'s eye for `plan`; `display_aspect(stimulus_id)` is a stimulus' display
    aspect (asked only for the stimulus the eye's layer shows)."""
    height = settings.size_px[1]
    transform = settings.transform(region.display_eye)
    stimulus_eye = _OTHER_EYE[region.display_eye] if settings.swap_eyes else region.display_eye
    layer = plan.left if stimulus_eye == "left" else plan.right
    image, tag = EMPTY, EMPTY
    if layer is not None:
        viewer = image_rect(region.rect, display_aspect(layer.stimulus_id), transform)
        image = mirror_rect(viewer, region.rect, transform).gl(height)
        if settings.tag_overlay:
            box = mirror_rect(tag_rect(viewer), region.rect, transform)
            _, _, width, box_height = box.pixels()
            if width >= MIN_WIDTH_PX and box_height >= MIN_HEIGHT_PX:  # smaller: no test-pattern frame fits
                tag = box.gl(height)
    fixation, level = _fixation(settings, region, plan.overlays)
    return EyeSlot(
        display_eye=region.display_eye, stimulus_eye=stimulus_eye, layer=layer if image != EMPTY else None,
        region=region.rect.gl(height), image=image, mirror=(transform.mirror_h, transform.mirror_v), tag=tag,
        fixation=fixation, fixation_level=level,
    )  # fmt: skip


def _fixation(settings: CompositorSettings, region: EyeRegion, overlays: OverlayState) -> tuple[GLRect, float]:
    spot = overlays.fixation
    if spot is None:
        return EMPTY, 0.0
    transform = settings.transform(region.display_eye)
    drawn = mirror_rect(fixation_rect(region.rect, spot, transform), region.rect, transform)
    level = spot.dim_luminance if overlays.fixation_dimmed else spot.luminance
    return drawn.gl(settings.size_px[1]), level
