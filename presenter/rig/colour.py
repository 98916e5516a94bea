"""The display calibration keys of a rig's eyes: colour per eye and crosstalk, and the response files.

    [eyes.left.colour]      (and [eyes.right.colour]; absent: no correction)
    gamma = 2.2             the display's transfer, luminance = code^gamma (0..1), or [r, g, b]; 0.1..4
    response = "left.csv"   or a measured response instead (a CSV beside the rig file; see below)
    target_gamma = 2.2      the transfer the stimulus was made for (1.0 = linear light)
    gain_rgb = [1, 1, 1]    per channel, each in (0, 1], in linear light
    matrix = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]    3x3 rows, linear light, not singular

    [eyes.left]
    crosstalk = 0.03        the share of the RIGHT eye's light seen through the left filter, or [r, g, b]
    crosstalk_floor = 0.03  the linear-light black is raised to this before cancellation, or [r, g, b]

A colour table without gamma or response takes the display's gamma to be target_gamma (then only
gain and matrix change the picture). A response file is `code,r,g,b`: code the drive value in [0, 1]
(first row 0, last row 1, strictly increasing), r, g, b the luminance measured in any unit, each
strictly increasing; 2 to 4096 rows. `read_response` reads one into a `Response`, normalised per
channel to (L - L(0)) / (L(1) - L(0)); `load_rig` reads every one a rig names, so that a bad file
refuses the rig when it is loaded.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np

from presenter.errors import RigError
from presenter.rig.values import number
from protocol.errors import ErrorCode, ValidationError
from protocol.schema import Float, Maybe, Record, Spec, Text, TupleOf, refusal

__all__ = [
    "CROSSTALK",
    "MAX_RESPONSE_ROWS",
    "ColourConfig",
    "Response",
    "read_response",
]

MAX_RESPONSE_ROWS = 4096
_MAX_RESPONSE_BYTES = 1_000_000
_HEADER = ["code", "r", "g", "b"]
_MIN_DETERMINANT = 1e-6  # |det(matrix)| below this: singular for the shader's float32 arithmetic
IDENTITY3: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True, slots=True)
class _PerChannel(Spec):
    """One number for all three channels, or [r, g, b]: (r, g, b) in Python either way."""

    number: Float
    rule: str

    def coerce(self, value: object, path: str) -> object:
        if isinstance(value, list | tuple):
            return TupleOf(self.number, 3, min_items=3, rule=self.rule).coerce(value, path)
        try:
            one = self.number.coerce(value, path)
        except ValidationError as exc:
            raise refusal(path, value, ErrorCode(exc.code), self.rule) from None
        return (one, one, one)

    def describe(self) -> str:
        return self.rule


def _per_channel(lo: float, hi: float, *, hi_open: bool = False, lo_open: bool = False) -> _PerChannel:
    low, high = f"{lo:g} {'<' if lo_open else '<='}", f"{'<' if hi_open else '<='} {hi:g}"
    top = math.nextafter(hi, -math.inf) if hi_open else hi
    return _PerChannel(Float(lo, top, lo_open=lo_open), f"a number or [r, g, b], each {low} {{key}} {high}")


GAMMA = Maybe(_per_channel(0.1, 4.0), says_null=False)  # the inverse table (inverse_table.py) holds up to 4
GAIN = TupleOf(Float(0.0, 1.0, lo_open=True), 3, min_items=3, rule="[r, g, b], each 0 < gain <= 1")
MATRIX = TupleOf(
    TupleOf(Float(-16.0, 16.0), 3, min_items=3), 3, min_items=3,
    rule="3 rows of 3 numbers, each within +-16 (linear light, row-major)",
)  # fmt: skip
CROSSTALK = _per_channel(0.0, 0.5, hi_open=True)
RESPONSE_FILE = Maybe(Text(1, 4096, rule="a CSV file (code,r,g,b), relative to the rig file"), says_null=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class ColourConfig(Record):
    """[eyes.left.colour] / [eyes.right.colour]: the colour correction of one displayed eye."""

    ALLOWED = "a table"
    gamma: Annotated[tuple[float, float, float] | None, GAMMA] = None  # None: target_gamma (or the response)
    response: Annotated[str | None, RESPONSE_FILE] = None  # instead of gamma: measured code -> luminance
    target_gamma: Annotated[float, number(0.1, 10.0)] = 2.2  # the stimulus' transfer; 1.0: linear light
    gain_rgb: Annotated[tuple[float, float, float], GAIN] = (1.0, 1.0, 1.0)
    matrix: Annotated[tuple[tuple[float, float, float], ...], MATRIX] = IDENTITY3

    def check(self) -> None:
        if self.gamma is not None and self.response is not None:
            raise ValidationError(
                "field 'response': expected either gamma or response, not both",
                code=ErrorCode.OUT_OF_RANGE, field="response", allowed="either gamma or response, not both",
            )  # fmt: skip
        if abs(float(np.linalg.det(np.array(self.matrix)))) < _MIN_DETERMINANT:
            allowed = f"a matrix that is not singular (|determinant| >= {_MIN_DETERMINANT:g})"
            raise ValidationError(
                f"field 'matrix': expected {allowed}", code=ErrorCode.OUT_OF_RANGE, field="matrix", allowed=allowed
            )

    @property
    def display_gamma(self) -> tuple[float, float, float]:
        """The display's transfer per channel where no response is given."""
        return self.gamma if self.gamma is not None else (self.target_gamma,) * 3


@dataclass(frozen=True, slots=True, kw_only=True)
class Response:
    """A measured display response: `codes` (N,) from 0 to 1 and `luminance` (N, 3), each channel
    normalised to 0 at code 0 and 1 at code 1; both strictly increasing."""

    codes: np.ndarray
    luminance: np.ndarray


def _bad(rig_source: str, key: str, path: Path, rule: str) -> RigError:
    return RigError(f"rig {rig_source!r} [{key.rpartition('.')[0]}] {key.rpartition('.')[2]} = '{path}': {rule}")


def read_response(path: Path, *, rig_source: str, key: str) -> Response:
    """The response file `path` that the rig's `key` (e.g. 'eyes.left.colour.response') names."""
    try:
        with path.open("rb") as file:
            data = file.read(_MAX_RESPONSE_BYTES + 1)
    except OSError as exc:
        raise _bad(rig_source, key, path, f"cannot read it ({exc.strerror})") from None
    if len(data) > _MAX_RESPONSE_BYTES:
        raise _bad(rig_source, key, path, f"expected a CSV of at most {_MAX_RESPONSE_BYTES} bytes")
    try:
        rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise _bad(rig_source, key, path, f"expected a UTF-8 CSV ({exc})") from None
    rows = [row for row in rows if row]
    if not rows or [cell.strip() for cell in rows[0]] != _HEADER:
        raise _bad(rig_source, key, path, "expected the header line 'code,r,g,b'")
    body = rows[1:]
    if not 2 <= len(body) <= MAX_RESPONSE_ROWS:
        raise _bad(
            rig_source, key, path, f"{len(body)} data row(s): expected 2 to {MAX_RESPONSE_ROWS} rows of code,r,g,b"
        )
    table = np.empty((len(body), 4))
    for index, row in enumerate(body):
        try:
            values = [float(cell) for cell in row]
        except ValueError:
            values = []
        if len(values) != 4 or not all(math.isfinite(v) for v in values):
            raise _bad(rig_source, key, path, f"line {index + 2}: expected four numbers (code,r,g,b)")
        table[index] = values
    codes = table[:, 0]
    if codes[0] != 0.0 or codes[-1] != 1.0 or np.any(np.diff(codes) <= 0):
        raise _bad(
            rig_source, key, path, "column code: expected 0 in the first row, 1 in the last, strictly increasing"
        )
    for channel, name in enumerate("rgb"):
        steps = np.diff(table[:, channel + 1])
        if np.any(steps <= 0):
            line = int(np.argmax(steps <= 0)) + 3
            raise _bad(
                rig_source, key, path, f"column {name}, line {line}: expected luminance strictly increasing with code"
            )
    luminance = table[:, 1:]
    normalised = (luminance - luminance[0]) / (luminance[-1] - luminance[0])
    return Response(codes=codes, luminance=normalised)
