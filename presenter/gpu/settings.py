"""What the compositor is set to draw: output mode, buffer size, per-eye transforms, overlays.

These are the rig's display settings in the shape the compositor needs (`CompositorSettings.from_rig`
builds them from a `presenter.rig.Rig`); they change rarely (rig load, a key in the preview window),
unlike the per-refresh `StereoPlan`.

Coordinates: pixels of a physical buffer, origin at its top-left, x right, y down; but offsets, as in
the rig, are +x right, +y up. An eye's transform acts in what the viewer sees (letterbox, then scale
about the eye region's centre, then offset); the mirror flips the whole eye region last, so a rear
projection or a mirror shows it the right way round.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, get_args

from presenter.errors import RigError
from presenter.gpu.calibration import EyeCalibration, eye_calibration
from presenter.gpu.colour import ANAGLYPH_MODES, AnaglyphMode
from presenter.gpu.overlays import Corner, PhotodiodePatch, SyncMark
from presenter.rig.geometry import Mesh, Point, check_eye_geometry, outside_region, read_mesh, region_size
from protocol.errors import ValidationError

if TYPE_CHECKING:
    from presenter.rig import EyeConfig, Rig

__all__ = [
    "budget_bytes_from_rig",
    "OUTPUT_MODES",
    "CompositorSettings",
    "DualProjectorLayout",
    "EyeTransform",
    "OutputMode",
    "RowParity",
]

OutputMode = Literal[
    "quad-buffer", "dual-projector", "side-by-side", "top-bottom", "row-interleaved", "column-interleaved",
    "checkerboard", "anaglyph", "frame-sequential",
    "mono-left", "mono-right",
]  # fmt: skip
OUTPUT_MODES: tuple[OutputMode, ...] = get_args(OutputMode)
DualProjectorLayout = Literal["two-buffers", "spanning"]
RowParity = Literal["even", "odd"]
TextureFilter = Literal["linear", "nearest"]

_RIG_CORNERS: dict[str, Corner] = {"tl": "top-left", "tr": "top-right", "bl": "bottom-left", "br": "bottom-right"}
_RIG_DUAL: dict[str, DualProjectorLayout] = {"two-windows": "two-buffers", "spanning": "spanning"}


def _check_choice(what: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise RigError(f"{what} {value!r}: expected one of {', '.join(allowed)}")


@dataclass(frozen=True, slots=True, kw_only=True)
class EyeTransform:
    """Projector alignment of one displayed eye: scale (factor), offset (pixels, +x right, +y up),
    mirror; or, with the mirror, a geometry: `corners_px` (the picture's top-left, top-right,
    bottom-right and bottom-left in the eye's region, pixels, y down) or a `mesh`
    (`presenter.rig.geometry`; drawn as `presenter.gpu.warp` says)."""

    mirror_h: bool = False
    mirror_v: bool = False
    offset_px: tuple[float, float] = (0.0, 0.0)
    scale: float = 1.0
    corners_px: tuple[Point, ...] | None = None
    mesh: Mesh | None = None

    def __post_init__(self) -> None:
        if not (self.scale > 0 and math.isfinite(self.scale)):
            raise RigError(f"eye scale {self.scale}: expected a positive number")
        if len(self.offset_px) != 2 or not all(math.isfinite(v) for v in self.offset_px):
            raise RigError(f"eye offset {self.offset_px}: expected two finite numbers (x, y) in pixels")
        if self.corners_px is not None or self.mesh is not None:
            try:
                check_eye_geometry(self.corners_px, None if self.mesh is None else self.mesh.source,
                                   offset_px=self.offset_px, scale=self.scale)  # fmt: skip
            except ValidationError as exc:
                raise RigError(f"eye geometry: {exc}") from None


@dataclass(frozen=True, slots=True, kw_only=True)
class CompositorSettings:
    """Everything static about how stereo frames become buffer pixels.

    `size_px` is the size of each physical buffer: of each projector's buffer for quad-buffer and
    dual-projector "two-buffers", of the whole (spanning) buffer otherwise. `left`/`right` are the
    transforms of the displayed eyes. `swap_eyes` shows the stimulus' left eye to the right eye.
    """

    mode: OutputMode = "mono-left"
    size_px: tuple[int, int] = (1024, 768)
    dual_projector: DualProjectorLayout = "two-buffers"
    left: EyeTransform = field(default_factory=EyeTransform)
    right: EyeTransform = field(default_factory=EyeTransform)
    swap_eyes: bool = False
    background_rgb: tuple[float, float, float] = (0.0, 0.0, 0.0)
    left_row_parity: RowParity = "even"
    left_column_parity: RowParity = "even"
    left_cell_parity: RowParity = "even"
    anaglyph: AnaglyphMode = "dubois"
    anaglyph_gains: tuple[tuple[float, float, float], tuple[float, float, float]] = ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    texture_filter: TextureFilter = "linear"
    photodiode: PhotodiodePatch | None = None
    sync: SyncMark | None = None  # frame-sequential only: the emitter's eye mark in each buffer
    tag_overlay: bool = False
    # the display calibration of each displayed eye (colour, crosstalk): presenter.gpu.calibration
    left_calibration: EyeCalibration = field(default_factory=EyeCalibration)
    right_calibration: EyeCalibration = field(default_factory=EyeCalibration)

    def __post_init__(self) -> None:
        _check_choice("output mode", self.mode, OUTPUT_MODES)
        _check_choice("dual-projector layout", self.dual_projector, get_args(DualProjectorLayout))
        _check_choice("left-eye row parity", self.left_row_parity, get_args(RowParity))
        _check_choice("left-eye column parity", self.left_column_parity, get_args(RowParity))
        _check_choice("left-eye checkerboard parity", self.left_cell_parity, get_args(RowParity))
        for gains in self.anaglyph_gains:
            if len(gains) != 3 or not all(0.0 <= g <= 4.0 and math.isfinite(g) for g in gains):
                raise RigError(f"anaglyph gains {gains}: expected three numbers from 0 to 4 (red, green, blue)")
        _check_choice("anaglyph", self.anaglyph, ANAGLYPH_MODES)
        _check_choice("texture filter", self.texture_filter, get_args(TextureFilter))
        width, height = self.size_px
        if width < 2 or height < 2:
            raise RigError(f"buffer size {width}x{height}: expected at least 2x2 pixels")
        if len(self.background_rgb) != 3 or not all(0.0 <= c <= 1.0 for c in self.background_rgb):
            raise RigError(f"background {self.background_rgb}: expected three numbers in [0, 1]")

    @classmethod
    def from_rig(
        cls, rig: Rig, *, size_px: tuple[int, int] | None = None, texture_filter: TextureFilter = "linear"
    ) -> CompositorSettings:
        """The compositor settings of a `presenter.rig.Rig`. `size_px` (a fullscreen window's size)
        overrides the rig's [display] size_px, which a rig without a window size must be given."""
        size = size_px or rig.display.size_px
        if size is None:
            raise RigError(
                f"rig {rig.source!r} [display] size_px: not set and no window size given: expected "
                f"[width, height] of the output buffer"
            )
        photodiode = rig.overlays.photodiode
        size = (int(size[0]), int(size[1]))
        eye_size = region_size(rig.output.mode, rig.output.dual_projector, size)
        return cls(
            mode=rig.output.mode,
            size_px=size,
            dual_projector=_RIG_DUAL[rig.output.dual_projector],
            left=_eye_transform(rig.eyes.left, f"rig {rig.source!r} [eyes.left]", eye_size),
            right=_eye_transform(rig.eyes.right, f"rig {rig.source!r} [eyes.right]", eye_size),
            swap_eyes=rig.eyes.swap_eyes,
            background_rgb=rig.output.background_rgb,
            left_row_parity=rig.output.left_rows,
            left_column_parity=rig.output.left_columns,
            left_cell_parity=rig.output.left_cells,
            anaglyph=rig.output.anaglyph,
            anaglyph_gains=(rig.output.anaglyph_gains_left, rig.output.anaglyph_gains_right),
            texture_filter=texture_filter,
            photodiode=(
                PhotodiodePatch(corner=_RIG_CORNERS[photodiode.corner], size_px=photodiode.size_px)
                if photodiode.enabled
                else None
            ),
            sync=(
                SyncMark(
                    kind=rig.output.sync, size_px=rig.output.sync_size_px, corner=_RIG_CORNERS[rig.output.sync_corner]
                )
                if rig.output.mode == "frame-sequential" and rig.output.sync != "none"
                else None
            ),
            tag_overlay=rig.overlays.tag,
            left_calibration=eye_calibration(rig, "left"),
            right_calibration=eye_calibration(rig, "right"),
        )

    def transform(self, display_eye: str) -> EyeTransform:
        return self.left if display_eye == "left" else self.right

    @property
    def surface_names(self) -> tuple[str, ...]:
        """The physical buffers this mode draws: ('left', 'right') or ('screen',). Frame-sequential
        output draws both eyes' buffers at once; the output shows them on alternate refreshes."""
        if self.mode in ("quad-buffer", "frame-sequential") or (
            self.mode == "dual-projector" and self.dual_projector == "two-buffers"
        ):
            return ("left", "right")
        return ("screen",)


def _eye_transform(eye: EyeConfig, where: str, region_size_px: tuple[int, int] | None) -> EyeTransform:
    """The eye's transform; its geometry's points within reach of its region of a buffer of the
    window's size (which a fullscreen rig knows only now)."""
    mesh = None if eye.mesh is None else read_mesh(eye.mesh, f"{where} mesh")
    points = eye.corners_px or (mesh.points_px if mesh is not None else ())
    far = None if region_size_px is None else outside_region(points, region_size_px)
    if far is not None:
        raise RigError(f"{where} {'corners_px' if mesh is None else 'mesh'}: expected {far}")
    return EyeTransform(mirror_h=eye.mirror_h, mirror_v=eye.mirror_v, offset_px=eye.offset_px, scale=eye.scale,
                        corners_px=eye.corners_px, mesh=mesh)  # fmt: skip


def budget_bytes_from_rig(rig: Rig) -> int:
    """The rig's GPU memory budget in bytes ([gpu] memory_budget_mb, 1 MB = 10^6 bytes)."""
    return int(rig.gpu.memory_budget_mb) * 1_000_000
