"""The curve view's geometry: a track drawn as its curve over the frames, its keys as points and
each key's tangent handles, and what a pointer at a window pixel picks there.

A `CurveFrame` maps (frame, value) to window pixels inside its `rect` (frames left to right, values
bottom to top, each axis with its own scale). Values are in the curve's stored unit (radians for a
DOF, metres for the root's position); its `unit` says how the view shows them (`DEGREES`,
`MILLIMETRES`: the axis label and the factor to the shown unit, whose round steps the grid takes).
A root position axis is drawn as a `Track` of its metres (`authoring.workbench.root_curves`). A key's
handles are drawn `HANDLE_PX` long from the key, along the tangent the track's interpolation gives
it (`authoring.animation.interpolate.key_tangents`): the *in* handle back in time along the tangent
arriving at the key, the *out* handle forward along the one leaving it. Only the cubic methods
(`catmull-rom`, `kochanek-bartels`) have handles to drag; `step` and `linear` show their keys alone.

    frame = CurveFrame.around(track, fps=25.0, frame_count=50, rect=Rect(x=0, y=0, w=600, h=300))
    xy = frame.to_window([12], [0.3])                  # (N,) frames, (N,) values -> (N, 2) pixels
    pick(frame, track, (x, y))                         # Pick(kind="key" | "in" | "out", frame=12) or None
    keys_in_box(frame, track, (x0, y0, x1, y1))        # the frames of the keys inside a box

Zoom and pan: a `CurveSpan` is what the view shows once zoomed or panned (None: `CurveFrame.around`,
fitting the curves). `zoom(frame, xy, notches)` scales the frames shown about the pointer's frame,
`ZOOM_PER_NOTCH` per notch of the wheel (up: in), or the values about its value (`values=True`);
`pan(frame, start_xy, xy)` moves what is shown with a drag from `start_xy`. A view made from a span
(`CurveFrame.of`) maps, picks and drags as any other, so hit-testing follows the zoom.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.animation.interpolate import key_tangents
from authoring.animation.tracks import Track
from authoring.workbench.views import Rect

__all__ = [
    "DEGREES",
    "HANDLE_PX",
    "MILLIMETRES",
    "PICK_PX",
    "CurveDrag",
    "CurveFrame",
    "CurveSpan",
    "CurveUnit",
    "HandleSide",
    "Pick",
    "handles",
    "has_handles",
    "key_frames",
    "keys_in_box",
    "moving_tracks",
    "nice_step",
    "pan",
    "pick",
    "zoom",
]

Array = NDArray[np.float64]
HandleSide = Literal["in", "out"]
HANDLE_PX = 40.0  # a handle's drawn length
PICK_PX = 7.0  # a key or a handle's end within this many pixels of the pointer is picked
MARGIN = 0.12  # of the value range, above and below the curve
ZOOM_PER_NOTCH = 1.25  # the wheel's zoom, per notch
MIN_FRAMES, MIN_SHOWN = 1.0, 0.01  # the view zooms in to no fewer frames, no fewer shown units (deg, mm) across


@dataclass(frozen=True, slots=True, kw_only=True)
class CurveUnit:
    """How the view shows a curve's stored values: `label` (the axis's unit), `per_stored` (shown
    units per stored unit) and `least_span` (a flat curve is shown over at least this range, stored)."""

    label: str
    per_stored: float
    least_span: float


DEGREES = CurveUnit(label="deg", per_stored=180.0 / math.pi, least_span=0.1)  # radians shown in degrees
MILLIMETRES = CurveUnit(label="mm", per_stored=1000.0, least_span=0.005)  # metres shown in millimetres


@dataclass(frozen=True, slots=True, kw_only=True)
class CurveSpan:
    """What a zoomed or panned curve view shows: frames `first_frame..last_frame`, values `low..high`
    (in the stored unit that `unit` shows: a span of degrees means nothing to a curve of millimetres)."""

    first_frame: float
    last_frame: float
    low: float
    high: float
    unit: CurveUnit = DEGREES


@dataclass(frozen=True, slots=True, kw_only=True)
class CurveFrame:
    """Frames `first_frame..last_frame` across `rect`, values `low..high` up it (see the module docstring)."""

    rect: Rect
    first_frame: float
    last_frame: float
    low: float
    high: float
    fps: float
    unit: CurveUnit = DEGREES

    @classmethod
    def around(
        cls, tracks: Track | Sequence[Track], *, fps: float, frame_count: int, rect: Rect, unit: CurveUnit = DEGREES
    ) -> CurveFrame:
        """Frames 0 to the last of `frame_count` (or to the last key, if later), and the curves' values
        (sampled on every frame, and the keys) with a margin: of one track, or of several together."""
        shown = [tracks] if isinstance(tracks, Track) else list(tracks)
        last = max(frame_count - 1, *(int(key_frames(t, fps).max()) for t in shown), 1)
        values = np.concatenate([v for t in shown for v in (t.sample(np.arange(last + 1) / fps), t.values_rad)])
        return cls.fitting(values, last_frame=last, fps=fps, rect=rect, unit=unit)

    @classmethod
    def fitting(cls, values: ArrayLike, *, last_frame: int, fps: float, rect: Rect, unit: CurveUnit) -> CurveFrame:
        """Frames 0 to `last_frame`, and `values` (any shape, stored unit) with a margin."""
        v = np.asarray(values, dtype=np.float64)
        low, high, least = float(v.min()), float(v.max()), unit.least_span
        pad = max(high - low, least) * MARGIN + max(least - (high - low), 0.0) / 2
        return cls(rect=rect, first_frame=0.0, last_frame=float(last_frame),
                   low=low - pad, high=high + pad, fps=fps, unit=unit)  # fmt: skip

    @classmethod
    def of(cls, span: CurveSpan, *, fps: float, rect: Rect) -> CurveFrame:
        """The view of `span` across `rect`."""
        return cls(rect=rect, first_frame=span.first_frame, last_frame=span.last_frame, low=span.low,
                   high=span.high, fps=fps, unit=span.unit)  # fmt: skip

    @property
    def span(self) -> CurveSpan:
        return CurveSpan(first_frame=self.first_frame, last_frame=self.last_frame, low=self.low,
                         high=self.high, unit=self.unit)  # fmt: skip

    @property
    def px_per_frame(self) -> float:
        return self.rect.w / (self.last_frame - self.first_frame)

    @property
    def px_per_value(self) -> float:
        return self.rect.h / (self.high - self.low)

    def to_window(self, frames: ArrayLike, values: ArrayLike) -> Array:
        """`(N,)` frames and `(N,)` values (stored unit) -> `(N, 2)` window pixels."""
        f = np.asarray(frames, dtype=np.float64).reshape(-1)
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        x = self.rect.x + (f - self.first_frame) * self.px_per_frame
        y = self.rect.y + self.rect.h - (v - self.low) * self.px_per_value
        return np.stack([x, y], axis=1)

    def to_data(self, xy: tuple[float, float]) -> tuple[float, float]:
        """A window pixel -> (frame, value in the stored unit), the frame not rounded."""
        frame = self.first_frame + (xy[0] - self.rect.x) / self.px_per_frame
        value = self.low + (self.rect.y + self.rect.h - xy[1]) / self.px_per_value
        return float(frame), float(value)

    def curve(self, track: Track, samples_per_frame: int = 4) -> Array:
        """The track's curve as a polyline, `(M, 2)` window pixels, over the frames shown."""
        frames = np.linspace(self.first_frame, self.last_frame,
                             int((self.last_frame - self.first_frame) * samples_per_frame) + 1)  # fmt: skip
        return self.to_window(frames, track.sample(frames / self.fps))

    def slope_to(self, key: tuple[float, float], side: HandleSide, xy: tuple[float, float]) -> float:
        """The tangent (stored units a second) of a handle of the key at `key` (frame, value) dragged to
        window pixel `xy`: the slope from the key to it, the pointer taken as no nearer the key in time
        than a hundredth of a frame on the handle's side (a handle cannot turn back past the vertical)."""
        frame, value = self.to_data(xy)
        dt = (frame - key[0]) / self.fps
        least = 0.01 / self.fps
        dt = max(dt, least) if side == "out" else min(dt, -least)
        return (value - key[1]) / dt


def _scaled(low: float, high: float, about: float, factor: float, least: float) -> tuple[float, float]:
    """`low..high` scaled `1 / factor` times about `about` (which stays where it is), no narrower than `least`."""
    factor = min(factor, (high - low) / least) if factor > 1 else factor
    return about - (about - low) / factor, about + (high - about) / factor


def zoom(frame: CurveFrame, xy: tuple[float, float], notches: float, *, values: bool = False) -> CurveSpan:
    """The span after `notches` of the wheel (up, > 0: in) at window pixel `xy`: the frames shown
    scaled about the pointer's frame (`values`: the values about its value), the other axis kept."""
    at_frame, at_value = frame.to_data(xy)
    factor = ZOOM_PER_NOTCH**notches
    span = frame.span
    if values:
        low, high = _scaled(frame.low, frame.high, at_value, factor, MIN_SHOWN / frame.unit.per_stored)
        return replace(span, low=low, high=high)
    first, last = _scaled(frame.first_frame, frame.last_frame, at_frame, factor, MIN_FRAMES)
    return replace(span, first_frame=first, last_frame=last)


def pan(frame: CurveFrame, start_xy: tuple[float, float], xy: tuple[float, float]) -> CurveSpan:
    """The span of `frame` moved with a drag from `start_xy` to `xy` (what was under the pointer stays under it)."""
    df = (xy[0] - start_xy[0]) / frame.px_per_frame
    dv = (xy[1] - start_xy[1]) / frame.px_per_value
    return replace(frame.span, first_frame=frame.first_frame - df, last_frame=frame.last_frame - df,
                   low=frame.low + dv, high=frame.high + dv)  # fmt: skip


def key_frames(track: Track, fps: float) -> NDArray[np.int64]:
    """The frame of each key of `track` (keys are set at frames)."""
    return np.round(track.times_s * fps).astype(np.int64)


def moving_tracks(tracks: Mapping[str, Track]) -> dict[str, Track]:
    """The tracks whose keys do not all hold one value (what the overview of every DOF draws)."""
    return {name: t for name, t in tracks.items() if float(np.ptp(t.values_rad)) > 1e-9}


def has_handles(track: Track) -> bool:
    """Whether the track's keys have tangent handles to drag (its interpolation is a cubic)."""
    return track.interpolation in ("catmull-rom", "kochanek-bartels") and track.times_s.size > 1


def handles(frame: CurveFrame, track: Track) -> dict[HandleSide, Array]:
    """The window pixels of each key's handle ends, `(K, 2)` per side (see the module docstring)."""
    inc, out = key_tangents(track.times_s, track.values_rad, track.interpolation, tension=track.tension,
                            continuity=track.continuity, bias=track.bias)  # fmt: skip
    keys = frame.to_window(track.times_s * frame.fps, track.values_rad)
    ends: dict[HandleSide, Array] = {}
    sides: tuple[tuple[HandleSide, Array, float], ...] = (("in", inc, -1.0), ("out", out, 1.0))
    for side, slope, sign in sides:
        # over one frame of time the handle runs px_per_frame right and its value changes slope / fps
        direction = np.stack(
            [np.full(slope.shape, frame.px_per_frame), -slope / frame.fps * frame.px_per_value], axis=1
        )
        length = np.linalg.norm(direction, axis=1, keepdims=True)
        ends[side] = keys + sign * HANDLE_PX * direction / length
    return ends


@dataclass(frozen=True, slots=True, kw_only=True)
class Pick:
    """What the pointer is on: a key, or its in or out handle, by the key's frame."""

    kind: Literal["key", "in", "out"]
    frame: int


def pick(
    frame: CurveFrame, track: Track, xy: tuple[float, float], *, radius_px: float = PICK_PX, handles_too: bool = True
) -> Pick | None:
    """The key or handle end nearest `xy` within `radius_px` (handles only where `has_handles` and
    `handles_too`: the root position's handles are drawn, not dragged)."""
    frames = key_frames(track, frame.fps)
    places: list[tuple[Literal["key", "in", "out"], Array]] = [("key", frame.to_window(frames, track.values_rad))]
    if handles_too and has_handles(track):
        places += list(handles(frame, track).items())
    best: Pick | None = None
    nearest = radius_px
    for kind, points in places:
        distance = np.hypot(points[:, 0] - xy[0], points[:, 1] - xy[1])
        k = int(np.argmin(distance))
        if distance[k] <= nearest:  # a key before its handles where they coincide
            best, nearest = Pick(kind=kind, frame=int(frames[k])), float(distance[k]) - 1e-9
    return best


@dataclass(frozen=True, slots=True, kw_only=True)
class CurveDrag:
    """A drag under way in the curve view: what it grabbed (None: a box over keys; `add`: shift held,
    the box adds to the selection), where it started, and the frame it is measured in (kept for the
    whole drag, so the view does not rescale under the pointer)."""

    grabbed: Pick | None
    start_xy: tuple[float, float]
    frame: CurveFrame
    add: bool = False


def keys_in_box(frame: CurveFrame, track: Track, box: Sequence[float]) -> tuple[int, ...]:
    """The frames of the keys whose points lie inside `box` (x0, y0, x1, y1 in either order)."""
    x0, x1 = sorted((box[0], box[2]))
    y0, y1 = sorted((box[1], box[3]))
    frames = key_frames(track, frame.fps)
    xy = frame.to_window(frames, track.values_rad)
    inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    return tuple(int(f) for f in frames[inside])


def nice_step(least: float) -> float:
    """The smallest of 1, 2 or 5 times a power of ten that is at least `least` (> 0): a grid's step."""
    if not (math.isfinite(least) and least > 0):
        return 1.0
    power = 10.0 ** math.floor(math.log10(least))
    return next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= least * (1 - 1e-12))
