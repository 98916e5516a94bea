"""The controller's client: `PresenterClient` drives a presenter over ZeroMQ (commands, events, clock sync).

Behind this front door: `client` (`PresenterClient`: the commands as methods), `command_channel` (the
DEALER: requests, replies, timeouts and reconnects), `event_queue` (the SUB: events kept back, seq
gaps), `clock_sync` (the offset from `time` round trips), `curve_keys` (CURVE keys), `sockets`.
"""

from __future__ import annotations

from protocol.client.client import DEFAULT_COMMANDS, DEFAULT_EVENTS, PresenterClient
from protocol.client.clock_sync import ClockSync, TimeSample, estimate_offset
from protocol.client.curve_keys import ClientKeys
from protocol.client.event_queue import SeqGap

__all__ = [
    "ClientKeys",
    "ClockSync",
    "DEFAULT_COMMANDS",
    "DEFAULT_EVENTS",
    "PresenterClient",
    "SeqGap",
    "TimeSample",
    "estimate_offset",
]
