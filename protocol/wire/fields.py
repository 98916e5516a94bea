"""The wire messages' base class, limits and shared field specs, on the one schema layer.

A message is a `protocol.schema.Record`: a frozen, slotted, keyword-only dataclass whose fields carry
a spec from `protocol.schema.specs`,

    start_frame: Annotated[int, Int(0, MAX_FRAME_INDEX)] = 0

so it validates itself when constructed, and `protocol.schema.from_data` / `to_data` convert between
messages and JSON-ready dicts. Every refusal is a `ValidationError` whose `field` is the dotted path
(`fixation.radius`, `stimuli[3].fps`) and `allowed` the spec's description; errors name a command or
event by its wire name (`'play'`).
"""

from __future__ import annotations

from protocol.schema.records import Record
from protocol.schema.specs import Choice, Float, Int, IntOrText, Text
from protocol.schema.stimulus_values import LAYOUTS, MAX_FPS, MAX_FRAME_COUNT

__all__ = [
    "CLOCK_OFFSET",
    "COUNT",
    "FIX_RADIUS",
    "FRAME_COUNT",
    "FRAME_INDEX",
    "ID",
    "LAYOUT",
    "MAX_LIST_ITEMS",
    "MAX_LOOPS",
    "MAX_RATE_HZ",
    "MAX_SAFE_INT",
    "MAX_TIME_S",
    "MESSAGE_TEXT",
    "NAME",
    "RATE_HZ",
    "SCREEN_COORD",
    "TIME_S",
    "UNIT",
    "VSYNC",
    "Message",
    "TrialId",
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


# Limits and field specs shared by commands, replies and events (PROTOCOL.md lists them).
MAX_SAFE_INT = 2**53 - 1  # the largest integer every JSON reader (MATLAB's doubles included) keeps exact
MAX_LOOPS = 1_000_000
MAX_TIME_S = 1e12  # presenter times and durations, seconds
MAX_RATE_HZ = float(MAX_FPS)
MAX_LIST_ITEMS = 4096

ID = IntOrText(Int(-MAX_SAFE_INT, MAX_SAFE_INT), Text(1, 64))
NAME = Text(1, 64)
TIME_S = Float(0.0, MAX_TIME_S)
CLOCK_OFFSET = Float(-MAX_TIME_S, MAX_TIME_S)  # one clock minus another, seconds
VSYNC = Int(0, MAX_SAFE_INT)
COUNT = Int(0, MAX_SAFE_INT)
FRAME_INDEX = Int(0, MAX_FRAME_COUNT - 1)  # frames per stimulus: 55 hours at 50 fps
FRAME_COUNT = Int(1, MAX_FRAME_COUNT)
RATE_HZ = Float(0.0, MAX_RATE_HZ, lo_open=True)
MESSAGE_TEXT = Text(1, 4096, lines=True)
UNIT = Float(0.0, 1.0)
SCREEN_COORD = Float(-1.0, 1.0)
FIX_RADIUS = Float(0.0, 0.5, lo_open=True)
LAYOUT = Choice(LAYOUTS)  # how a stimulus stores its eyes (STIMULUS_ID is the stimulus format's)

TrialId = int | str
