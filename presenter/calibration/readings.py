"""The patches a display calibration shows, and the photometer's readings of them (typed or from a CSV).

    patches = plan_patches(levels=17, channels=("white", "red", "green", "blue"))
    readings = read_readings_csv(Path("photometer.csv"), patches)      # {Patch: luminance}
    write_readings_csv(Path("readings.csv"), readings)                 # what `--readings` reads back

A patch fills one eye's whole image with one drive level of one channel (white: all three; red,
green, blue: that one, the others 0), the other eye black; the reading is taken through one eye's
filter, from where that eye sits. The plan has, for each eye and channel, `levels` levels from 0 to 1
(each a whole 8-bit code: level = code / 255, so what the GPU shows is exactly the level fitted), read
through that eye's own filter; then, for crosstalk, each eye at full level of each primary (white
where white is the only channel) read through the OTHER eye's filter. The black reading a crosstalk
needs is the level-0 patch of the colour sweep (both eyes black).

The readings CSV (what a photometer's software exports, or what a typed session saved): a header
row naming the columns `eye`, `channel`, `level`, `luminance` and optionally `filter`, in any order;
one row per patch: eye `left` or `right` (the eye shown), channel `white`, `red`, `green` or `blue`,
level the drive value in [0, 1] (matched to the plan's 8-bit code, round(level * 255): 0.0625 is
code 16), luminance a finite number >= 0 (cd/m2, or any unit: only ratios are used), filter `left`
or `right` (default: the eye shown).
Other columns are ignored. Every patch of the plan must have exactly one row, and every row must be
a patch of the plan; anything else is one `CalibrationError` line naming the file, row and column.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from presenter.errors import CalibrationError
from presenter.media.frames import EYES, Eye
from protocol.schema import load_text
from protocol.util.atomic_files import write_file

__all__ = [
    "CHANNELS",
    "Channel",
    "Patch",
    "Readings",
    "other_eye",
    "parse_reading",
    "plan_patches",
    "read_readings_csv",
    "readings_csv_text",
    "write_readings_csv",
]

Channel = Literal["white", "red", "green", "blue"]
CHANNELS: tuple[Channel, ...] = get_args(Channel)
PRIMARIES: tuple[Channel, ...] = ("red", "green", "blue")
MAX_CSV_BYTES = 1_000_000
MAX_LEVELS = 256
_COLUMNS = ("eye", "channel", "level", "luminance")
_RGB: dict[Channel, tuple[float, float, float]] = {
    "white": (1.0, 1.0, 1.0), "red": (1.0, 0.0, 0.0), "green": (0.0, 1.0, 0.0), "blue": (0.0, 0.0, 1.0),
}  # fmt: skip


def other_eye(eye: Eye) -> Eye:
    return "right" if eye == "left" else "left"


@dataclass(frozen=True, slots=True, kw_only=True)
class Patch:
    """One full-field patch: `eye` shows `channel` at `level` (a whole 8-bit code / 255), the other eye
    black, read through `filter`'s filter."""

    eye: Eye
    channel: Channel
    level: float
    filter: Eye

    @property
    def code(self) -> int:
        return round(self.level * 255)

    @property
    def rgb(self) -> tuple[float, float, float]:
        """The shown eye's drive value per channel, 0..1."""
        r, g, b = _RGB[self.channel]
        return (r * self.level, g * self.level, b * self.level)

    @property
    def crosstalk(self) -> bool:
        return self.filter != self.eye

    def name(self) -> str:
        return f"{self.eye} eye {self.channel} {self.level:.3f} (code {self.code}) through the {self.filter} filter"


Readings = Mapping[Patch, float]


def plan_patches(*, levels: int, channels: Sequence[Channel]) -> tuple[Patch, ...]:
    """The colour sweep (each eye, channel and level through its own filter), then the crosstalk
    patches (each eye's full primaries, or white, through the other filter)."""
    if not 3 <= levels <= MAX_LEVELS:
        raise CalibrationError(f"levels {levels}: expected 3 to {MAX_LEVELS} (0 and 1 among them)")
    if not channels or len(set(channels)) != len(channels) or any(c not in CHANNELS for c in channels):
        raise CalibrationError(f"channels {', '.join(channels)}: expected some of {', '.join(CHANNELS)}, once each")
    codes = sorted({round(i * 255 / (levels - 1)) for i in range(levels)})
    sweep = [Patch(eye=eye, channel=channel, level=code / 255, filter=eye)
             for eye in EYES for channel in channels for code in codes]  # fmt: skip
    leaking = [c for c in channels if c in PRIMARIES] or ["white"]
    leak = [Patch(eye=other_eye(eye), channel=channel, level=1.0, filter=eye) for eye in EYES for channel in leaking]
    return (*sweep, *leak)


def parse_reading(text: str, where: str) -> float:
    """A luminance as typed or read: a finite number >= 0; else CalibrationError naming `where`."""
    try:
        value = float(text.strip())
    except ValueError:
        raise CalibrationError(f"{where}: {text.strip()!r} is not a number: expected a luminance >= 0") from None
    if not math.isfinite(value) or value < 0:
        raise CalibrationError(f"{where}: {text.strip()!r}: expected a finite luminance >= 0")
    return value


def _choice(value: str, allowed: Iterable[str], where: str) -> str:
    allowed = tuple(allowed)
    if value not in allowed:
        raise CalibrationError(f"{where}: {value!r}: expected one of {', '.join(allowed)}")
    return value


def _level(text: str, where: str) -> float:
    try:
        level = float(text)
    except ValueError:
        raise CalibrationError(f"{where}: {text!r} is not a number: expected a level from 0 to 1") from None
    if not 0.0 <= level <= 1.0:
        raise CalibrationError(f"{where}: {text!r}: expected a level from 0 to 1")
    return level


def read_readings_csv(path: Path, patches: Sequence[Patch]) -> dict[Patch, float]:
    """Every patch's reading from the CSV at `path` (see the module docstring)."""
    text = load_text(path, "readings CSV", error=CalibrationError, max_bytes=MAX_CSV_BYTES)
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise CalibrationError(f"readings CSV '{path}': empty: expected a header row {','.join(_COLUMNS)}[,filter]")
    header = [name.strip().lower() for name in rows[0]]
    missing = [name for name in _COLUMNS if name not in header]
    if missing:
        raise CalibrationError(f"readings CSV '{path}' header: no column {missing[0]!r}: expected columns "
                               f"{', '.join(_COLUMNS)} (and optionally filter), got {', '.join(header)}")  # fmt: skip
    column = {name: header.index(name) for name in (*_COLUMNS, "filter") if name in header}
    by_key: dict[tuple[str, str, int, str], Patch] = {(p.eye, p.channel, p.code, p.filter): p for p in patches}
    found: dict[Patch, float] = {}
    for number, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        where = f"readings CSV '{path}' row {number}"
        if len(row) < len(header):
            raise CalibrationError(f"{where}: {len(row)} cells: expected {len(header)} (as the header)")
        cell = {name: row[index].strip() for name, index in column.items()}
        eye: Eye = "left" if _choice(cell["eye"], EYES, f"{where} eye") == "left" else "right"
        channel = _choice(cell["channel"], CHANNELS, f"{where} channel")
        level = _level(cell["level"], f"{where} level")
        seen_through = _choice(cell.get("filter") or eye, EYES, f"{where} filter")
        luminance = parse_reading(cell["luminance"], f"{where} luminance")
        code = round(level * 255)
        patch = by_key.get((eye, channel, code, seen_through))
        if patch is None:
            raise CalibrationError(f"{where}: {eye} eye {channel} level {level:g} through the {seen_through} filter "
                                   "is no patch of the plan (see --levels and --channels)")  # fmt: skip
        if patch in found:
            raise CalibrationError(f"{where}: a second reading of {patch.name()}")
        found[patch] = luminance
    absent = [p for p in patches if p not in found]
    if absent:
        raise CalibrationError(f"readings CSV '{path}': {len(absent)} of {len(patches)} patches have no reading, "
                               f"the first: {absent[0].name()}")  # fmt: skip
    return found


def readings_csv_text(readings: Readings) -> str:
    lines = ["eye,channel,level,filter,luminance"]
    lines += [f"{p.eye},{p.channel},{p.level:.6f},{p.filter},{value!r}" for p, value in readings.items()]
    return "\n".join(lines) + "\n"


def write_readings_csv(path: Path, readings: Readings) -> None:
    """The readings as a CSV `read_readings_csv` reads back (written atomically)."""
    write_file(path, readings_csv_text(readings), "readings CSV", error=CalibrationError)
