"""The rig schema: one display setup as records of the schema layer, and its validation and overrides.

A rig file (TOML, `schema_version = 1`) has these sections; every key is optional except
`schema_version`, `[output] mode`, and `[display] size_px` for offscreen and window rigs:

    [output]            mode, quad_buffer, dual_projector, left_rows, left_columns, left_cells, anaglyph,
                        anaglyph_gains_left, anaglyph_gains_right, sync, sync_size_px, sync_corner,
                        background_rgb
    [display]           kind, refresh_hz, size_px, monitors, allow_resample, refresh_tolerance
    [eyes]              swap_eyes
    [eyes.left], [eyes.right]   mirror_h, mirror_v, offset_px, scale, corners_px, mesh (presenter.rig.geometry),
                                crosstalk, crosstalk_floor
    [eyes.left.colour], [eyes.right.colour]   gamma, response, target_gamma, gain_rgb, matrix
    [overlays]          tag
    [overlays.fixation] visible, x, y, radius, luminance, dim_luminance
    [overlays.photodiode] enabled, corner, size_px
    [network]           commands, events, curve, secret_key, allowed_keys
    [controllers]       allow_takeover
    [gpu]               memory_budget_mb
    [clock]             kind
    [mirror]            enabled, size_px, every

Each key is declared once below, with its type, range, default and meaning; `parse_rig` reads a
TOML-shaped mapping through `protocol.schema.files.read_record`, so a refusal names the file, the
section and the key. Coordinates: pixel offsets +x right, +y up; fixation x, y in [-1, 1] of each
eye's view (centre 0, +y up), radius a fraction of the view height.

Command-line flags override a rig through `with_overrides(rig, {"output.mode": "anaglyph"})` (or
`rig.with_mode("anaglyph")`), which validates the whole rig again, so an override is held to the same
rules as the file. The commands' `--mode` and `--clock` flags do so; no command takes arbitrary
`SECTION.KEY=VALUE` overrides.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar

from presenter.errors import RigError
from presenter.rig.colour import CROSSTALK, ColourConfig
from presenter.rig.geometry import CORNERS_PX, MESH_FILE, Point, check_eye_geometry, check_mode_geometry
from presenter.rig.values import (
    ANAGLYPHS,
    BOOL,
    CLOCK_KINDS,
    CORNERS,
    CURVE_MODES,
    DISPLAY_KINDS,
    DUAL_PROJECTOR_KINDS,
    ENDPOINT,
    KEY_FILE,
    MONITORS,
    OFFSET_PX,
    OUTPUT_MODES,
    QUAD_BUFFER_KINDS,
    RGB,
    ROW_PARITIES,
    SIZE_PX,
    SYNC_KINDS,
    AnaglyphKind,
    ClockKind,
    Corner,
    CurveMode,
    DisplayKind,
    DualProjectorKind,
    Monitor,
    OutputMode,
    QuadBufferKind,
    RowParity,
    SyncKind,
    number,
    one_of,
    whole,
)
from protocol.errors import ErrorCode, ValidationError
from protocol.schema import (
    Given,
    Maybe,
    Nested,
    Record,
    Text,
    Version,
    read_record,
    to_data,
)

__all__ = [
    "SCHEMA_VERSION",
    "ClockConfig",
    "ControllersConfig",
    "DisplayConfig",
    "EyeConfig",
    "EyesConfig",
    "FixationConfig",
    "GpuConfig",
    "MirrorConfig",
    "NetworkConfig",
    "OutputConfig",
    "OverlaysConfig",
    "PhotodiodeConfig",
    "Rig",
    "default_clock",
    "parse_rig",
    "rig_to_dict",
    "with_mode",
    "with_overrides",
]

SCHEMA_VERSION = 1


class _Section(Record):
    """A section of a rig file: a TOML table."""

    __slots__ = ()
    ALLOWED: ClassVar[str] = "a table"


@dataclass(frozen=True, slots=True, kw_only=True)
class OutputConfig(_Section):
    mode: Annotated[OutputMode, one_of(OUTPUT_MODES)]
    quad_buffer: Annotated[QuadBufferKind, one_of(QUAD_BUFFER_KINDS)] = "native"  # quad-buffer only
    dual_projector: Annotated[DualProjectorKind, one_of(DUAL_PROJECTOR_KINDS)] = "two-windows"  # dual-projector only
    left_rows: Annotated[RowParity, one_of(ROW_PARITIES)] = "even"  # row-interleaved only
    # column-interleaved only: which columns (0 = left) carry the left eye
    left_columns: Annotated[RowParity, one_of(ROW_PARITIES)] = "even"
    # checkerboard only: pixels whose row + column is even (or odd) are left
    left_cells: Annotated[RowParity, one_of(ROW_PARITIES)] = "even"
    anaglyph: Annotated[AnaglyphKind, one_of(ANAGLYPHS)] = "dubois"  # anaglyph only
    # per output channel, for the filters
    anaglyph_gains_left: Annotated[tuple[float, float, float], RGB] = (1.0, 1.0, 1.0)
    anaglyph_gains_right: Annotated[tuple[float, float, float], RGB] = (1.0, 1.0, 1.0)
    # frame-sequential only: the left eye on one refresh, the right on the next (shutter glasses)
    sync: Annotated[SyncKind, one_of(SYNC_KINDS)] = "none"
    sync_size_px: Annotated[int, whole(1, 2048)] = 4  # the line's rows, or the patch's side
    sync_corner: Annotated[Corner, one_of(CORNERS)] = "br"  # the patch's corner
    background_rgb: Annotated[tuple[float, float, float], RGB] = (0.0, 0.0, 0.0)  # 0..1 per channel


@dataclass(frozen=True, slots=True, kw_only=True)
class DisplayConfig(_Section):
    kind: Annotated[DisplayKind, one_of(DISPLAY_KINDS)] = "window"
    refresh_hz: Annotated[float, number(0.0, 1000.0, lo_open=True)] = 60.0  # real displays are measured against it
    # (width, height); None: the monitor's mode (fullscreen only)
    size_px: Annotated[tuple[int, int] | None, SIZE_PX] = None
    # none: the primary; two: one per window (dual-projector two-windows)
    monitors: Annotated[tuple[Monitor, ...], MONITORS] = ()
    allow_resample: Annotated[bool, BOOL] = False  # nearest-vsync resampling of rates that do not divide refresh_hz
    # relative: a measured refresh further off than this refuses to run
    refresh_tolerance: Annotated[float, number(0.0, 0.2, lo_open=True)] = 0.01


@dataclass(frozen=True, slots=True, kw_only=True)
class EyeConfig(_Section):
    mirror_h: Annotated[bool, BOOL] = False  # flip left-right (rear projection, mirror stereoscopes)
    mirror_v: Annotated[bool, BOOL] = False  # flip top-bottom (ceiling-mounted projectors)
    offset_px: Annotated[tuple[float, float], OFFSET_PX] = (0.0, 0.0)  # shift of the eye's image, +x right, +y up
    scale: Annotated[float, number(0.0, 10.0, lo_open=True)] = 1.0  # magnification about the view's centre
    # where the picture's corners land in the eye's region (a homography), or a mesh file: one or neither
    corners_px: Annotated[tuple[Point, Point, Point, Point] | None, CORNERS_PX] = None
    mesh: Annotated[str | None, MESH_FILE] = None
    # the display calibration (presenter.rig.colour): None, no colour correction
    colour: Annotated[ColourConfig | None, Maybe(Nested(ColourConfig), says_null=False)] = None
    crosstalk: Annotated[tuple[float, float, float], CROSSTALK] = (0.0, 0.0, 0.0)  # of the other eye's light
    crosstalk_floor: Annotated[tuple[float, float, float], CROSSTALK] = (0.0, 0.0, 0.0)  # black raised to it

    def check(self) -> None:
        check_eye_geometry(self.corners_px, self.mesh, offset_px=self.offset_px, scale=self.scale)


@dataclass(frozen=True, slots=True, kw_only=True)
class EyesConfig(_Section):
    swap_eyes: Annotated[bool, BOOL] = False  # show the left eye's frames to the right eye and vice versa
    left: Annotated[EyeConfig, Nested(EyeConfig)] = field(default_factory=EyeConfig)
    right: Annotated[EyeConfig, Nested(EyeConfig)] = field(default_factory=EyeConfig)


@dataclass(frozen=True, slots=True, kw_only=True)
class FixationConfig(_Section):
    visible: Annotated[bool, BOOL] = False
    x: Annotated[float, number(-1.0, 1.0)] = 0.0
    y: Annotated[float, number(-1.0, 1.0)] = 0.0
    radius: Annotated[float, number(0.0, 0.5, lo_open=True)] = 0.01
    luminance: Annotated[float, number(0.0, 1.0)] = 1.0
    dim_luminance: Annotated[float, number(0.0, 1.0)] = 0.3


@dataclass(frozen=True, slots=True, kw_only=True)
class PhotodiodeConfig(_Section):
    enabled: Annotated[bool, BOOL] = False
    corner: Annotated[Corner, one_of(CORNERS)] = "bl"
    size_px: Annotated[int, whole(1, 2048)] = 40


@dataclass(frozen=True, slots=True, kw_only=True)
class OverlaysConfig(_Section):
    tag: Annotated[bool, BOOL] = False  # draw the eye/frame tag on every image (for checking a rig by eye)
    fixation: Annotated[FixationConfig, Nested(FixationConfig)] = field(default_factory=FixationConfig)
    photodiode: Annotated[PhotodiodeConfig, Nested(PhotodiodeConfig)] = field(default_factory=PhotodiodeConfig)


@dataclass(frozen=True, slots=True, kw_only=True)
class NetworkConfig(_Section):
    commands: Annotated[str, ENDPOINT] = "tcp://127.0.0.1:5555"  # ROUTER, bound by the presenter
    events: Annotated[str, ENDPOINT] = "tcp://127.0.0.1:5556"  # PUB, bound by the presenter
    # ZeroMQ's CURVE: encryption, and only controllers whose public key is allowed may connect. "auto"
    # turns it on when either endpoint binds anything but loopback (the keys are then required).
    curve: Annotated[CurveMode, one_of(CURVE_MODES)] = "auto"
    secret_key: Annotated[str | None, KEY_FILE] = None  # the presenter's pair: a `presenter curve-keys` .key_secret
    allowed_keys: Annotated[str | None, KEY_FILE] = None  # a folder of the allowed controllers' public keys (*.key)


@dataclass(frozen=True, slots=True, kw_only=True)
class ControllersConfig(_Section):
    # A trial belongs to the controller that armed it; true lets another controller's `arm` replace it
    # (for one task controller that restarts without knowing its trial ids). play, stop and blank of
    # another controller's trial always need its trial_id.
    allow_takeover: Annotated[bool, BOOL] = False


@dataclass(frozen=True, slots=True, kw_only=True)
class GpuConfig(_Section):
    memory_budget_mb: Annotated[int, whole(1, 1_048_576)] = 2048  # resident stimuli past this are refused


@dataclass(frozen=True, slots=True, kw_only=True)
class ClockConfig(_Section):
    kind: Annotated[ClockKind, one_of(CLOCK_KINDS)]  # a file that names none gets `default_clock`'s


@dataclass(frozen=True, slots=True, kw_only=True)
class MirrorConfig(_Section):
    # `serve` on a window or fullscreen rig: one more, ordinary window for the operator, showing every
    # buffer the subjects see side by side and a status line; it never waits for a vsync, its keys are
    # ignored, and closing it leaves the service running
    enabled: Annotated[bool, BOOL] = False
    # the mirror window's size; None: the buffers at their own size, halved until they fit 1280x720
    size_px: Annotated[tuple[int, int] | None, SIZE_PX] = None
    # update it every N-th refresh (each update copies every buffer: 2-5 ms on a software renderer)
    every: Annotated[int, whole(1, 1000)] = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class Rig(Record):
    """One display setup, as read from its file (`source`) with any overrides applied."""

    source: Annotated[str, Given("the file it was read from")]  # as given, for messages
    schema_version: Annotated[int, Version(SCHEMA_VERSION, "1 (the rig schema this presenter reads)")] = SCHEMA_VERSION
    description: Annotated[str, Text(0, 4096, lines=True, rule="a string")] = ""
    output: Annotated[OutputConfig, Nested(OutputConfig)]
    display: Annotated[DisplayConfig, Nested(DisplayConfig)] = field(default_factory=DisplayConfig)
    eyes: Annotated[EyesConfig, Nested(EyesConfig)] = field(default_factory=EyesConfig)
    overlays: Annotated[OverlaysConfig, Nested(OverlaysConfig)] = field(default_factory=OverlaysConfig)
    network: Annotated[NetworkConfig, Nested(NetworkConfig)] = field(default_factory=NetworkConfig)
    controllers: Annotated[ControllersConfig, Nested(ControllersConfig)] = field(default_factory=ControllersConfig)
    gpu: Annotated[GpuConfig, Nested(GpuConfig)] = field(default_factory=GpuConfig)
    clock: Annotated[ClockConfig, Nested(ClockConfig)]
    mirror: Annotated[MirrorConfig, Nested(MirrorConfig)] = field(default_factory=MirrorConfig)

    def check(self) -> None:
        """Rules that involve more than one key."""
        display, output = self.display, self.output
        if display.size_px is None and display.kind != "fullscreen":
            _refuse("display.size_px", ErrorCode.MISSING_FIELD,
                    f"[width, height] in pixels for kind = {display.kind!r} (only fullscreen can take the monitor's mode)")  # fmt: skip
        two_windows = output.mode == "dual-projector" and output.dual_projector == "two-windows"
        if two_windows and display.kind == "fullscreen" and len(display.monitors) != 2:
            _refuse("display.monitors", ErrorCode.OUT_OF_RANGE,
                    "two monitors (name or index, one per projector) for [output] mode = 'dual-projector' with "
                    "dual_projector = 'two-windows' in fullscreen")  # fmt: skip
        if len(display.monitors) == 2 and len(set(display.monitors)) == 1:
            _refuse("display.monitors", ErrorCode.OUT_OF_RANGE, "two different monitors")
        if self.clock.kind == "swap" and display.kind == "offscreen":
            _refuse("clock.kind", ErrorCode.OUT_OF_RANGE,
                    "one of paced, virtual (an offscreen display has no vsync), or [display] kind = window, fullscreen")  # fmt: skip
        photodiode = self.overlays.photodiode
        if (output.mode == "frame-sequential" and output.sync == "patch" and photodiode.enabled
                and photodiode.corner == output.sync_corner):  # fmt: skip
            _refuse("output.sync_corner", ErrorCode.OUT_OF_RANGE,
                    f"a corner other than the photodiode patch's ([overlays.photodiode] corner = {photodiode.corner!r})")  # fmt: skip
        if self.mirror.enabled and display.kind == "offscreen":
            _refuse("mirror.enabled", ErrorCode.OUT_OF_RANGE,
                    "false for [display] kind = 'offscreen' (no display to open the mirror window on), or "
                    "[display] kind = window, fullscreen")  # fmt: skip
        eyes = [
            (name, eye.corners_px, eye.mesh) for name, eye in (("left", self.eyes.left), ("right", self.eyes.right))
        ]
        check_mode_geometry(output.mode, output.dual_projector, display.size_px, eyes)
        if self.network.commands == self.network.events:
            _refuse("network.events", ErrorCode.OUT_OF_RANGE, "an endpoint different from commands")

    def with_mode(self, mode: str) -> Rig:
        """This rig with another output mode, validated (the `--mode` flag)."""
        return with_mode(self, mode)

    def with_overrides(self, overrides: Mapping[str, Any], *, origin: str = "command line") -> Rig:
        """This rig with dotted keys replaced (`{"display.refresh_hz": 120}`), validated like a file."""
        return with_overrides(self, overrides, origin=origin)


def _refuse(field_path: str, code: ErrorCode, allowed: str) -> None:
    raise ValidationError(f"rig field '{field_path}': expected {allowed}", code=code, field=field_path, allowed=allowed)


def default_clock(kind: str) -> ClockKind:
    """The clock a rig gets when it names none: paced offscreen (no vsync there), swap on displays."""
    return "paced" if kind == "offscreen" else "swap"


def parse_rig(table: Mapping[str, Any], *, source: str) -> Rig:
    """Validate a TOML-shaped mapping (as `tomllib` returns) into a Rig; `source` names it in errors."""
    data = dict(table)
    clock, display = data.get("clock", {}), data.get("display", {})
    if isinstance(clock, Mapping) and "kind" not in clock:
        kind = display.get("kind", "window") if isinstance(display, Mapping) else "window"
        data["clock"] = {**clock, "kind": default_clock(kind)}
    return read_record(Rig, data, kind="rig", path=source, error=RigError, given={"source": source})


def rig_to_dict(rig: Rig) -> dict[str, Any]:
    """The rig as a TOML-shaped dict (writable with tomli-w; `parse_rig` reads it back to an equal Rig).

    Keys whose value is None are left out (TOML has no null), and so is a clock kind equal to the
    display kind's default, so that overriding the display kind also moves the clock to its default.
    """
    data = _without_none(to_data(rig))
    if rig.clock.kind == default_clock(rig.display.kind):
        del data["clock"]["kind"]
    return data


def _without_none(data: dict[str, Any]) -> dict[str, Any]:
    return {key: _without_none(value) if isinstance(value, dict) else value
            for key, value in data.items() if value is not None}  # fmt: skip


def with_overrides(rig: Rig, overrides: Mapping[str, Any], *, origin: str = "command line") -> Rig:
    """The rig with dotted keys replaced (`{"output.mode": "anaglyph", "eyes.left.mirror_h": True}`),
    validated like a file; errors name the rig, the origin of the override, the section and key."""
    data = rig_to_dict(rig)
    for dotted, value in overrides.items():
        *path, key = dotted.split(".")
        if not key or not all(path):
            raise RigError(f"rig {rig.source!r} ({origin}): override {dotted!r}: expected SECTION.KEY")
        node = data
        for part in path:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise RigError(f"rig {rig.source!r} ({origin}): override {dotted!r}: {part!r} is not a section")
            node = child
        node[key] = list(value) if isinstance(value, tuple) else value
    return parse_rig(data, source=f"{rig.source} ({origin})")


def with_mode(rig: Rig, mode: str) -> Rig:
    """The rig with another output mode (the `--mode` flag)."""
    return with_overrides(rig, {"output.mode": mode}, origin="--mode")
