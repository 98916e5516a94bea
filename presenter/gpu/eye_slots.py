"""What the buffer pass draws of one displayed eye, in whole GL pixels (pure Python, no GL).

An `EyeSlot` is one displayed eye's picture for one refresh: its region of the buffer, the rectangle
its image is drawn in (letterboxed, scaled, offset and mirrored: `presenter.gpu.screen_regions`),
the layer it samples, its tag box and its fixation spot. The compositor hands two slots to each draw
of the pass (presenter/gpu/shaders/buffer.frag.glsl), which computes every pixel from them; `content`
is the part of the region where the eye's picture is not background, the rectangle a draw covers.

Rectangles are GL window coordinates: (x, y from the bottom, width, height), whole pixels, as the
viewports and scissors of a draw per eye were; an empty one is (0, 0, 0, 0).

An eye with a geometry (`corners_px` or a mesh: `presenter.gpu.warp`) carries a `SlotWarp`: what the
pass samples it by, the pixels the warped image covers (drawn instead of `image`), and where its tag
lies in the image (the tag is warped with it). Its fixation spot's centre goes where the geometry
puts that point of the picture (a refresh with no image: of a picture filling the region); the spot
stays a disc of its own size.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from presenter.gpu.overlays import OverlayState
from presenter.gpu.screen_regions import EyeRegion, Rect, fixation_rect, image_rect, mirror_rect, tag_rect
from presenter.gpu.settings import CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import LayerRef, StereoPlan
from presenter.gpu.warp import MeshMap, corner_matrix, homography, map_point, mesh_map, mesh_points
from presenter.media.frames import Eye
from protocol.testpattern import MIN_HEIGHT_PX, MIN_WIDTH_PX

__all__ = ["EMPTY", "EyeSlot", "GLRect", "SlotWarp", "eye_slot", "intersection", "union"]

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
class SlotWarp:
    """An eye's geometry in a pass: `matrix` (corners: M, as a GLSL mat3's 9 floats) or `mesh_map`,
    the pixels it draws (`drawn`) and the tag's share of the image's width and height."""

    matrix: tuple[float, ...] | None = None
    mesh_map: MeshMap | None = None
    drawn: GLRect = EMPTY
    tag_share: tuple[float, float] = (0.0, 0.0)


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
    warp: SlotWarp | None = None

    @property
    def content(self) -> GLRect:
        """Where in its region the picture is not background: image (warped: the pixels it covers), tag and spot."""
        if self.warp is not None:
            return intersection(union(self.warp.drawn, self.fixation), self.region)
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
    aspect = region.rect.width / region.rect.height if layer is None else display_aspect(layer.stimulus_id)
    viewer = image_rect(region.rect, aspect, transform)
    picture = mirror_rect(viewer, region.rect, transform)
    if layer is not None:
        image = picture.gl(height)
        if settings.tag_overlay:
            box = mirror_rect(tag_rect(viewer), region.rect, transform)
            _, _, width, box_height = box.pixels()
            if width >= MIN_WIDTH_PX and box_height >= MIN_HEIGHT_PX:  # smaller: no test-pattern frame fits
                tag = box.gl(height)
    fixation, level = _fixation(settings, region, plan.overlays)
    warp = None
    if transform.corners_px is not None or transform.mesh is not None:
        fixation = _moved(fixation, region.rect, picture, transform, height)
        warp = _warp(region.rect, picture, transform, tag, height) if image != EMPTY else None
    return EyeSlot(
        display_eye=region.display_eye, stimulus_eye=stimulus_eye, layer=layer if image != EMPTY else None,
        region=region.rect.gl(height), image=image, mirror=(transform.mirror_h, transform.mirror_v), tag=tag,
        fixation=fixation, fixation_level=level, warp=warp,
    )  # fmt: skip


def _in_region(picture: Rect, region: Rect) -> tuple[int, int, int, int]:
    """The picture's whole-pixel rectangle (as the pass draws it) in region pixels: x, y, width, height."""
    x, y, width, height = picture.pixels()
    rx, ry, _, _ = region.pixels()
    return x - rx, y - ry, width, height


def _warp(region: Rect, picture: Rect, transform: EyeTransform, tag: GLRect, height: int) -> SlotWarp:
    """The slot's geometry (see the module docstring) for the picture drawn today in `picture`."""
    rx, ry, rw, rh = region.pixels()
    mirror = (transform.mirror_h, transform.mirror_v)
    _, _, width, box_height = _in_region(picture, region)
    share = (tag[2] / width, tag[3] / box_height) if tag != EMPTY else (0.0, 0.0)
    if transform.mesh is not None:
        warped = mesh_map(transform.mesh, (rw, rh), mirror)
        x, y, w, h = warped.drawn
        drawn = (rx + x, height - (ry + y + h), w, h) if w > 0 else EMPTY
        return SlotWarp(mesh_map=warped, drawn=drawn, tag_share=share)
    corners = transform.corners_px or ()
    matrix = corner_matrix(corners, _in_region(picture, region), mirror)
    xs, ys = [rx + x for x, _ in corners], [ry + y for _, y in corners]
    x0, y0 = int(np.floor(min(xs))), int(np.floor(min(ys)))
    x1, y1 = int(np.ceil(max(xs))), int(np.ceil(max(ys)))
    drawn = intersection((x0, height - y1, x1 - x0, y1 - y0), region.gl(height))
    glsl = tuple(float(v) for v in matrix.T.ravel())  # column-major, as a GLSL mat3 takes it
    return SlotWarp(matrix=glsl, drawn=drawn, tag_share=share)


def _moved(spot: GLRect, region: Rect, picture: Rect, transform: EyeTransform, height: int) -> GLRect:
    """The spot's square with its centre where the geometry puts that point of the picture."""
    if spot == EMPTY:
        return spot
    x, y, width, box_height = _in_region(picture, region)
    rx, ry, _, _ = region.pixels()
    centre = (spot[0] + spot[2] / 2.0 - rx, height - spot[1] - spot[3] / 2.0 - ry)  # region pixels, y down
    at = ((centre[0] - x) / width, (centre[1] - y) / box_height)  # the picture's (u, v) there
    if transform.mesh is not None:
        moved = mesh_points(transform.mesh, np.asarray([at], dtype=float))[0]
        cx, cy = float(moved[0]), float(moved[1])
    else:
        square = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
        cx, cy = map_point(homography(square, transform.corners_px or ()), at)
    left, top = round(rx + cx - spot[2] / 2.0), round(ry + cy - spot[3] / 2.0)
    return (left, height - (top + spot[3]), spot[2], spot[3])


def _fixation(settings: CompositorSettings, region: EyeRegion, overlays: OverlayState) -> tuple[GLRect, float]:
    spot = overlays.fixation
    if spot is None:
        return EMPTY, 0.0
    transform = settings.transform(region.display_eye)
    drawn = mirror_rect(fixation_rect(region.rect, spot, transform), region.rect, transform)
    level = spot.dim_luminance if overlays.fixation_dimmed else spot.luminance
    return drawn.gl(settings.size_px[1]), level
