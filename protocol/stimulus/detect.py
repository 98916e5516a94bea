"""Telling a foreign stereo movie's layout and eye streams from what its file says, without decoding.

Stereo players recognise a movie by, in this order: the Matroska StereoMode of its video stream
(FFmpeg's `stereo_mode` tag), a layout hint in the file name (`-sbs`, `_lr`, `.tb.`, `half-sbs`,
`-rl`, ...), and, for files with two video streams, the streams' eye titles (`left`, `Left eye`, `L`,
`right`, `R`). A side-by-side or top-bottom frame is full or half (squeezed) by its aspect, as players
tell them: a side-by-side frame narrower than 2:1 holds two half-width eyes, a top-bottom frame wider
than 1:1 two half-height eyes; a half eye is shown at the whole frame's aspect.

    facts = MovieFacts(name="grasp-sbs.mkv", video_titles=("",), stereo_mode=None, width=1920, height=1080)
    found = detect_layout(facts)      # side-by-side, half width, display_aspect 16/9, and why
    found.reasons                     # ("file name 'grasp-sbs.mkv' says side-by-side (token 'sbs')", ...)

A movie whose layout cannot be told is refused (`StimulusFormatError`) naming the options that say it;
two streams titled for the same eye are refused, never guessed. Readers collect `MovieFacts` with their
own decoder library; the decisions are made here, once, for every reader.
"""

from __future__ import annotations

import re
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

from protocol.errors import StimulusFormatError
from protocol.stimulus.model import ColorMatrix, Eye, Layout, LayoutKind

__all__ = [
    "LAYOUT_OPTIONS",
    "Detection",
    "FrameTiming",
    "MovieFacts",
    "default_color_matrix",
    "describe_eye_streams",
    "detect_layout",
    "eye_of_title",
    "eye_streams",
    "frame_timing",
]

LAYOUT_OPTIONS = (
    "--layout separate|side-by-side|top-bottom|row-interleaved|frame-sequential "
    "(with --left-rows even|odd or --first-eye left|right where the layout needs it, --swap-eyes if stored the other way)"
)

# Matroska StereoMode (FFmpeg's names) -> (layout, swap_eyes)
_STEREO_MODES: dict[str, tuple[Layout, bool]] = {
    "left_right": (Layout(kind="side-by-side"), False),
    "right_left": (Layout(kind="side-by-side"), True),
    "top_bottom": (Layout(kind="top-bottom"), False),
    "bottom_top": (Layout(kind="top-bottom"), True),
    "row_interleaved_lr": (Layout(kind="row-interleaved", left_rows="even"), False),
    "row_interleaved_rl": (Layout(kind="row-interleaved", left_rows="odd"), False),
    "block_lr": (Layout(kind="frame-sequential", first_eye="left"), False),
    "block_rl": (Layout(kind="frame-sequential", first_eye="right"), False),
}
_UNSUPPORTED_MODES = ("col_interleaved", "checkerboard", "anaglyph")
# file-name tokens -> (layout kind, swap_eyes, half: True / False / None = tell by aspect)
_NAME_HINTS: dict[str, tuple[LayoutKind, bool, bool | None]] = {
    "sbs": ("side-by-side", False, None), "lr": ("side-by-side", False, None), "sidebyside": ("side-by-side", False, None),
    "rl": ("side-by-side", True, None), "hsbs": ("side-by-side", False, True), "halfsbs": ("side-by-side", False, True),
    "fsbs": ("side-by-side", False, False), "fullsbs": ("side-by-side", False, False),
    "tb": ("top-bottom", False, None), "tab": ("top-bottom", False, None), "ou": ("top-bottom", False, None),
    "topbottom": ("top-bottom", False, None), "overunder": ("top-bottom", False, None), "bt": ("top-bottom", True, None),
    "htb": ("top-bottom", False, True), "htab": ("top-bottom", False, True), "hou": ("top-bottom", False, True),
    "halftb": ("top-bottom", False, True), "halfou": ("top-bottom", False, True),
    "ftb": ("top-bottom", False, False), "ftab": ("top-bottom", False, False), "fullou": ("top-bottom", False, False),
}  # fmt: skip
_TITLE_RE: dict[Eye, re.Pattern[str]] = {
    "left": re.compile(r"^(?:(?:eye|view|camera|cam)[ _:-]*)?(?:left|l)(?:[ _-]*(?:eye|view|camera|cam))?$"),
    "right": re.compile(r"^(?:(?:eye|view|camera|cam)[ _:-]*)?(?:right|r)(?:[ _-]*(?:eye|view|camera|cam))?$"),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class MovieFacts:
    """What a movie file says about itself: its name, video stream titles, StereoMode and first frame size."""

    name: str
    video_titles: tuple[str, ...]
    stereo_mode: str | None
    width: int
    height: int
    sample_aspect: Fraction = Fraction(1)


@dataclass(frozen=True, slots=True, kw_only=True)
class Detection:
    """A detected layout: `display_aspect` is one eye's shown aspect where the layout decides it (half
    layouts), else None (square pixels of the eye); `reasons` say what was read and why."""

    layout: Layout
    swap_eyes: bool = False
    display_aspect: Fraction | None = None
    reasons: tuple[str, ...] = field(default_factory=tuple)


def eye_of_title(title: str) -> Eye | None:
    """The eye a stream title names ("left", "Left eye", "L", "right eye", ...), or None."""
    name = title.strip().lower()
    for eye, pattern in _TITLE_RE.items():
        if pattern.match(name):
            return eye
    return None


def eye_streams(titles: tuple[str, ...] | list[str]) -> tuple[int, int, str]:
    """(left index, right index, why) among a file's video streams (titles in index order).

    Titles that name the eyes decide; with one stream titled and two in all, the other stream is the
    other eye; without eye titles the first two streams are left and right. Two streams titled for one
    eye, or a title naming an eye twice, is refused.
    """
    eyes = [eye_of_title(title) for title in titles]
    shown = ", ".join(repr(title) for title in titles) or "none"
    found: dict[Eye, list[int]] = {"left": [], "right": []}
    for index, eye in enumerate(eyes):
        if eye is not None:
            found[eye].append(index)
    for eye, indices in found.items():
        if len(indices) > 1:
            raise StimulusFormatError(f"{len(indices)} video streams are titled for the {eye} eye (titles: {shown}): "
                                      f"ambiguous; retitle the streams or give the eyes as two files")  # fmt: skip
    left, right = found["left"], found["right"]
    if left and right:
        return (
            left[0],
            right[0],
            f"stream {left[0]} is titled {titles[left[0]]!r}, stream {right[0]} {titles[right[0]]!r}",
        )
    if len(titles) < 2:
        raise StimulusFormatError(f"{len(titles)} video stream: a separate-eye file needs two (titles: {shown})")
    if left or right:
        if len(titles) != 2:
            raise StimulusFormatError(
                f"only one of {len(titles)} video streams is titled for an eye (titles: {shown}): ambiguous"
            )
        known = (left or right)[0]
        other = 1 - known
        if left:
            return known, other, f"stream {known} is titled {titles[known]!r}; stream {other} is the other eye"
        return other, known, f"stream {known} is titled {titles[known]!r}; stream {other} is the other eye"
    return 0, 1, f"no stream is titled for an eye (titles: {shown}): the first two streams are left and right"


def describe_eye_streams(titles: tuple[str, ...] | list[str]) -> str:
    """'left = stream 1, right = stream 0: ...why' for messages and `inspect`."""
    left, right, why = eye_streams(titles)
    return f"left = video stream {left}, right = video stream {right} ({why})"


def _name_hint(name: str) -> tuple[LayoutKind, bool, bool | None, str] | None:
    stem = name.lower().rsplit(".", 1)[0] if "." in name else name.lower()
    tokens = [token for token in re.split(r"[^a-z0-9]+", stem) if token]
    half: bool | None = True if "half" in tokens else (False if "full" in tokens else None)
    for token in tokens:
        if token in _NAME_HINTS:
            kind, swap, token_half = _NAME_HINTS[token]
            return kind, swap, token_half if token_half is not None else half, token
    return None


def _half_or_full(kind: LayoutKind, facts: MovieFacts, half: bool | None, reasons: list[str]) -> Fraction | None:
    """The eye's display aspect for a half layout (None for full), deciding by the frame's aspect if needed."""
    frame_aspect = Fraction(facts.width, facts.height) * facts.sample_aspect
    if half is None:
        half = frame_aspect < 2 if kind == "side-by-side" else frame_aspect > 1
        word = "narrower than 2:1" if kind == "side-by-side" else "wider than 1:1"
        if half:
            reasons.append(f"the {facts.width}x{facts.height} frame (aspect {float(frame_aspect):.3g}) is {word}: "
                           f"half {'width' if kind == 'side-by-side' else 'height'}, each eye shown at the frame's aspect")  # fmt: skip
        else:
            reasons.append(
                f"the {facts.width}x{facts.height} frame (aspect {float(frame_aspect):.3g}) is not {word}: full size eyes"
            )
    return frame_aspect if half else None


def detect_layout(facts: MovieFacts) -> Detection:
    """The layout of a foreign movie (see the module docstring), or `StimulusFormatError` with the options."""
    reasons: list[str] = []
    mode = (facts.stereo_mode or "").strip().lower()
    if mode and mode != "mono":
        if mode.startswith(_UNSUPPORTED_MODES):
            raise StimulusFormatError(f"'{facts.name}' has Matroska StereoMode {mode!r}, which no output here shows: "
                                      f"convert it (e.g. ffmpeg's stereo3d filter) or pass {LAYOUT_OPTIONS}")  # fmt: skip
        if mode in _STEREO_MODES:
            layout, swap = _STEREO_MODES[mode]
            reasons.append(f"Matroska StereoMode is {mode!r}")
            aspect = None
            if layout.kind in ("side-by-side", "top-bottom"):
                aspect = _half_or_full(layout.kind, facts, None, reasons)
            elif layout.kind == "row-interleaved":
                aspect = Fraction(facts.width, facts.height) * facts.sample_aspect
            return Detection(layout=layout, swap_eyes=swap, display_aspect=aspect, reasons=tuple(reasons))
    hint = _name_hint(facts.name)
    if hint is not None:
        kind, swap, half, token = hint
        reasons.append(f"file name {facts.name!r} says {kind}{' (right eye first)' if swap else ''} (token {token!r})")
        aspect = _half_or_full(kind, facts, half, reasons)
        return Detection(layout=Layout(kind=kind), swap_eyes=swap, display_aspect=aspect, reasons=tuple(reasons))
    if len(facts.video_titles) >= 2:
        reasons.append(
            f"{len(facts.video_titles)} video streams: separate eyes; {describe_eye_streams(facts.video_titles)}"
        )
        return Detection(layout=Layout(kind="separate"), reasons=tuple(reasons))
    raise StimulusFormatError(
        f"cannot tell the stereo layout of '{facts.name}': one video stream, no Matroska StereoMode, no layout hint "
        f"in the file name (such as -sbs, -tb, _lr): pass {LAYOUT_OPTIONS}"
    )


_HD_EYE_ROWS = 720
_TAGGED_MATRICES: dict[int, ColorMatrix] = {1: "bt709", 5: "bt601", 6: "bt601"}  # FFmpeg AVColorSpace values


def default_color_matrix(colorspace_tag: int | None, eye_height: int) -> ColorMatrix:
    """The YUV matrix of a movie that does not say otherwise: its stream's colorspace tag (BT.709 = 1,
    BT.601 = 5 or 6), else BT.709 for eyes of 720 rows and more, BT.601 below. Decided by the eye's
    height, not the stored frame's: a top-bottom copy of the same eyes gets the same colours."""
    if colorspace_tag in _TAGGED_MATRICES:
        return _TAGGED_MATRICES[colorspace_tag]
    return "bt709" if eye_height >= _HD_EYE_ROWS else "bt601"


@dataclass(frozen=True, slots=True, kw_only=True)
class FrameTiming:
    """The intervals between a stream's frames: constant, or variable (phone recordings often are)."""

    variable: bool
    min_interval_s: float
    max_interval_s: float
    median_interval_s: float
    mean_interval_s: float = 0.0

    def refusal(self, path: str, rate: Fraction | None = None) -> str:
        """What to tell a user of a variable-rate file: the intervals seen and the ffmpeg command that
        fixes it at the file's own frame rate `rate` (its header's; else the mean of its intervals:
        the median of a Matroska file's 16 and 17 ms steps would turn 60 fps into 59)."""
        if rate is None or rate <= 0:
            mean = self.mean_interval_s or self.median_interval_s
            rate = Fraction(round(1 / mean, 3)).limit_denominator(1001) if mean > 0 else Fraction(30)
            if abs(rate - round(rate)) < Fraction(1, 1000) * rate:
                rate = Fraction(round(rate))
        fps_text = str(rate.numerator) if rate.denominator == 1 else f"{rate.numerator}/{rate.denominator}"
        out = path.rsplit(".", 1)[0] + "-cfr.mkv"
        return (
            f"'{path}' has a variable frame rate (frame intervals from {1000 * self.min_interval_s:.1f} to "
            f"{1000 * self.max_interval_s:.1f} ms): a stimulus needs a constant rate; make one first at its "
            f"{float(rate):g} fps, e.g. ffmpeg -i '{path}' -vf fps={fps_text} -c:v mjpeg -q:v 2 '{out}'"
        )


def frame_timing(pts: Sequence[int], time_base: Fraction) -> FrameTiming:
    """The timing of frames with presentation timestamps `pts` (any order) in units of `time_base`.

    Variable when an interval differs from the median by more than 1.5 timestamp ticks (container
    rounding, such as 33/34 ms at 29.97 fps in Matroska) and more than 5 % of the median.
    """
    stamps = sorted(set(pts))
    if len(stamps) < 3:
        return FrameTiming(variable=False, min_interval_s=0.0, max_interval_s=0.0, median_interval_s=0.0)
    intervals = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    median = statistics.median(intervals)
    worst = max(abs(interval - median) for interval in intervals)
    tick = float(time_base)
    return FrameTiming(
        variable=worst > 1.5 and worst > 0.05 * median,
        min_interval_s=min(intervals) * tick,
        max_interval_s=max(intervals) * tick,
        median_interval_s=median * tick,
        mean_interval_s=(stamps[-1] - stamps[0]) / len(intervals) * tick,
    )
