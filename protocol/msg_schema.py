"""The wire messages' base class, limits and shared field specs, on the one schema layer.

A message is a `protocol.schema.Record`: a frozen, slotted, keyword-only dataclass whose fields carry
a spec from `protocol.specs`,

    start_frame: Annotated[int, Int(0, MAX_FRAME_INDEX)] = 0

so it validates itself when constructed, and `from_wire` / `to_wire` convert between messages and
JSON-ready dicts. Every refusal is a `ValidationError` whose `field` is the dotted path
(`fixation.radius`, `stimuli[3].fps`) and `allowed` the spec's description; errors name a command or
event by its wire name (`'play'`).
"""

from __future__ import annotations

from protocol.errors import ErrorCode
from protocol.schema import Record, from_data, to_data
from protocol.specs import Float, Int, IntOrText, Text
from protocol.stimulus_model import MAX_FPS, MAX_FRAME_COUNT, STIMULUS_ID

__all__ = [
    "CLOCK_OFFSET",
    "COUNT",
    "FIX_RADIUS",
    "FRAME_COUNT",
    "FRAME_INDEX",
    "ID",
    "MAX_FRAMES",
    "MAX_LIST_ITEMS",
    "MAX_LOOPS",
    "MAX_RATE_HZ",
    "MAX_SAFE_INT",
    "MAX_TIME_S",
    "MESSAGE_TEXT",
    "NAME",
    "RATE_HZ",
    "SCREEN_COORD",
    "STIMULUS_ID",
    "TIME_S",
    "UNIT",
    "VSYNC",
    "ErrorCode",
    "Message",
    "from_wire",
    "to_wire",
]


class Message(Record):
    """Base of every wire message: validates (and normalises) its fields when constructed."""

    __slots__ = ()

    @classmethod
    def label(cls) -> str:
        for attribute in ("CMD", "TOPIC"):
            name = getattr(cls, attribute, None)
            if isinstance(name, str):
                return f"'{name}'"
        return cls.__name__


# A message's fields to and from JSON-ready dicts: the schema layer's own converters.
from_wire = from_data
to_wire = to_data


# Limits and field specs shared by commands, replies and events (PROTOCOL.md lists them).
MAX_SAFE_INT = 2**53 - 1  # the largest integer every JSON reader (MATLAB's doubles included) keeps exact
MAX_FRAMES = MAX_FRAME_COUNT  # frames per stimulus (55 hours at 50 fps)
MAX_LOOPS = 1_000_000
MAX_TIME_S = 1e12  # presenter times and durations, seconds
MAX_RATE_HZ = float(MAX_FPS)
MAX_LIST_ITEMS = 4096

ID = IntOrText(Int(-MAX_SAFE_INT, MAX_SAFE_INT), Text(1, 64))
# STIMULUS_ID (imported above) is the catalog's and the manifest's: usable as a file name stem.
NAME = Text(1, 64)
TIME_S = Float(0.0, MAX_TIME_S)
CLOCK_OFFSET = Float(-MAX_TIME_S, MAX_TIME_S)  # one clock minus another, seconds
VSYNC = Int(0, MAX_SAFE_INT)
COUNT = Int(0, MAX_SAFE_INT)
FRAME_INDEX = Int(0, MAX_FRAMES - 1)
FRAME_COUNT = Int(1, MAX_FRAMES)
RATE_HZ = Float(0.0, MAX_RATE_HZ, lo_open=True)
MESSAGE_TEXT = Text(1, 4096, lines=True)
UNIT = Float(0.0, 1.0)
SCREEN_COORD = Float(-1.0, 1.0)
FIX_RADIUS = Float(0.0, 0.5, lo_open=True)
