"""Where each displayed eye goes in each output mode: regions, letterboxing, transforms (pure Python).

Everything here is in physical-buffer pixels, origin top-left, y down (see `presenter.gpu.settings`).
The compositor turns these rectangles into GL viewports and scissors; tests check them without GL.

    mode                 surfaces          left eye region            right eye region
    quad-buffer          left, right       all of 'left'              all of 'right'
    dual-projector       left, right       all of 'left'              all of 'right'
      (spanning)         screen            left half                  right half
    side-by-side         screen            left half                  right half
    top-bottom           screen            top half                   bottom half
    row-interleaved      screen            all (rows of one parity)   all (the other rows)
    column-interleaved   screen            all (columns of one parity) all (the other columns)
    checkerboard         screen            all (cells row + col of one parity) all (the other cells)
    anaglyph             screen            all (red / green / amber)  all (cyan / magenta / blue)
    frame-sequential     left, right       all of 'left'              all of 'right'
      (one screen: 'left' on one refresh, 'right' on the next)
    mono-left/-right     screen            all                        -
"""

from __future__ import annotations

from dataclasses import dataclass

from presenter.gpu.overlays import FixationSpot, PhotodiodePatch, SyncMark
from presenter.gpu.settings import CompositorSettings, EyeTransform, OutputMode
from presenter.media.frames import Eye

__all__ = [
    "COMBINED_MODES",
    "EyeRegion",
    "Rect",
    "eye_regions",
    "fixation_rect",
    "image_rect",
    "mirror_rect",
    "photodiode_rect",
    "sync_rect",
    "tag_rect",
]

# Modes whose eyes share every pixel of the buffer: the pass samples both eyes there and interleaves or mixes them.
COMBINED_MODES: frozenset[OutputMode] = frozenset({"row-interleaved", "column-interleaved", "checkerboard", "anaglyph"})

# The tag overlay box: its height as a share of the eye image's height (at least TAG_MIN_HEIGHT_PX,
# the test pattern's smallest frame), and its aspect.
TAG_HEIGHT_SHARE = 0.4
TAG_MIN_HEIGHT_PX = 48
TAG_ASPECT = 4.0 / 3.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Rect:
    x: float
    y: float
    width: float
    height: float

    @property
    def centre(self) -> tuple[float, float]:
        return self.x + self.width / 2.0, self.y + self.height / 2.0

    def pixels(self) -> tuple[int, int, int, int]:
        """(x, y, width, height) rounded to whole pixels, top-left origin."""
        x0, y0 = round(self.x), round(self.y)
        return x0, y0, round(self.x + self.width) - x0, round(self.y + self.height) - y0

    def gl(self, surface_height: int) -> tuple[int, int, int, int]:
        """The GL viewport/scissor (x, y from the bottom, width, height) of this rectangle."""
        x, y, width, height = self.pixels()
        return x, surface_height - (y + height), width, height


@dataclass(frozen=True, slots=True, kw_only=True)
class EyeRegion:
    """The part of a physical buffer that shows one displayed eye."""

    display_eye: Eye
    surface: str
    rect: Rect


def eye_regions(settings: CompositorSettings) -> tuple[EyeRegion, ...]:
    """The displayed eyes' regions for the settings' mode (see the module table)."""
    width, height = settings.size_px
    full = Rect(x=0, y=0, width=width, height=height)
    half_w, half_h = width // 2, height // 2
    mode = settings.mode
    if mode in ("quad-buffer", "frame-sequential") or (
        mode == "dual-projector" and settings.dual_projector == "two-buffers"
    ):
        return (EyeRegion(display_eye="left", surface="left", rect=full),
                EyeRegion(display_eye="right", surface="right", rect=full))  # fmt: skip
    if mode in ("dual-projector", "side-by-side"):
        return (
            EyeRegion(display_eye="left", surface="screen", rect=Rect(x=0, y=0, width=half_w, height=height)),
            EyeRegion(
                display_eye="right", surface="screen", rect=Rect(x=half_w, y=0, width=width - half_w, height=height)
            ),
        )
    if mode == "top-bottom":
        return (
            EyeRegion(display_eye="left", surface="screen", rect=Rect(x=0, y=0, width=width, height=half_h)),
            EyeRegion(
                display_eye="right", surface="screen", rect=Rect(x=0, y=half_h, width=width, height=height - half_h)
            ),
        )
    if mode in COMBINED_MODES:
        return (EyeRegion(display_eye="left", surface="screen", rect=full),
                EyeRegion(display_eye="right", surface="screen", rect=full))  # fmt: skip
    eye: Eye = "left" if mode == "mono-left" else "right"
    return (EyeRegion(display_eye=eye, surface="screen", rect=full),)


def _transformed(box: Rect, region: Rect, transform: EyeTransform) -> Rect:
    """Scale `box` about the region centre and offset it (viewer space)."""
    cx, cy = region.centre
    bx, by = box.centre
    scale = transform.scale
    width, height = box.width * scale, box.height * scale
    new_cx = cx + (bx - cx) * scale + transform.offset_px[0]
    new_cy = cy + (by - cy) * scale - transform.offset_px[1]  # offsets are +y up
    return Rect(x=new_cx - width / 2.0, y=new_cy - height / 2.0, width=width, height=height)


def mirror_rect(rect: Rect, region: Rect, transform: EyeTransform) -> Rect:
    """`rect` (viewer space) as drawn in the buffer, the region mirrored as the transform says."""
    cx, cy = region.centre
    x = 2.0 * cx - (rect.x + rect.width) if transform.mirror_h else rect.x
    y = 2.0 * cy - (rect.y + rect.height) if transform.mirror_v else rect.y
    return Rect(x=x, y=y, width=rect.width, height=rect.height)


def image_rect(region: Rect, display_aspect: float, transform: EyeTransform) -> Rect:
    """Where the eye image lands in viewer space: the largest rectangle of `display_aspect` centred
    in `region` (letterbox or pillarbox), then scaled and offset."""
    if region.width / region.height > display_aspect:
        height = region.height
        width = height * display_aspect
    else:
        width = region.width
        height = width / display_aspect
    cx, cy = region.centre
    fitted = Rect(x=cx - width / 2.0, y=cy - height / 2.0, width=width, height=height)
    return _transformed(fitted, region, transform)


def fixation_rect(region: Rect, spot: FixationSpot, transform: EyeTransform) -> Rect:
    """The spot's bounding square in viewer space (x, y normalised in the region, +y up)."""
    cx, cy = region.centre
    radius = spot.radius * region.height
    x = cx + spot.x * region.width / 2.0
    y = cy - spot.y * region.height / 2.0
    box = Rect(x=x - radius, y=y - radius, width=2.0 * radius, height=2.0 * radius)
    return _transformed(box, region, transform)


def tag_rect(image: Rect) -> Rect:
    """The tag overlay box at the top-left of an eye image (viewer space)."""
    height = min(image.height, max(TAG_MIN_HEIGHT_PX, image.height * TAG_HEIGHT_SHARE))
    width = min(image.width, height * TAG_ASPECT)
    return Rect(x=image.x, y=image.y, width=width, height=height)


def photodiode_rect(surface_size: tuple[int, int], patch: PhotodiodePatch) -> Rect:
    """The patch square in a corner of a physical buffer (buffer space, never mirrored)."""
    return _corner_square(surface_size, patch.corner, patch.size_px)


def _corner_square(surface_size: tuple[int, int], corner: str, size_px: int) -> Rect:
    width, height = surface_size
    size = min(size_px, width, height)
    x = 0 if corner.endswith("left") else width - size
    y = 0 if corner.startswith("top") else height - size
    return Rect(x=x, y=y, width=size, height=size)


def sync_rect(surface_size: tuple[int, int], mark: SyncMark) -> Rect:
    """Frame-sequential output's eye mark in a physical buffer (buffer space, never mirrored): the
    bottom rows for a line, a square in a corner for a patch."""
    width, height = surface_size
    if mark.kind == "line":
        rows = min(mark.size_px, height)
        return Rect(x=0, y=height - rows, width=width, height=rows)
    return _corner_square(surface_size, mark.corner, mark.size_px)
