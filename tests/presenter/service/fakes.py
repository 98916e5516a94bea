"""Test doubles for the service loop: an in-memory transport, a GL-free output, scripted time.

`ScriptedTime` is the wall clock of a `PacedClock` (its `time_fn` and `sleep_fn`): it moves only when
something waits (the transport's `wait`, the clock's sleep) or works (`FakeOutput` charges `draw_s`
per render). `FakeTransport` delivers requests at scripted times and keeps every reply and event, so
a test can place a command at any phase of a refresh and check what came back, without sockets.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from presenter.core import PresenterCore, StimulusInfo
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.service.stimuli import ServedCatalog, ServedStimulus
from presenter.service.transport import Incoming
from protocol.stimulus import ManifestEntry
from protocol.wire import Command, Event, Request, decode_event, encode_request


class ScriptedTime:
    """A wall clock that moves only when told (sleep, or explicit `advance`)."""

    def __init__(self, t0: float = 100.0) -> None:
        self.t = t0

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += max(0.0, seconds)

    def advance(self, seconds: float) -> None:
        self.t += seconds


@dataclass
class FakeTransport:
    """Requests arrive at scripted times (`at=None`: already waiting); replies and events are kept."""

    time: ScriptedTime | None = None
    commands_endpoint: str = "inproc://commands"
    events_endpoint: str = "inproc://events"
    inbox: list[tuple[float | None, Incoming]] = field(default_factory=list)
    replies: list[tuple[tuple[bytes, ...], dict[str, Any]]] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    spins: list[float] = field(default_factory=list)  # the timeouts of every spin
    oversleep: float = 0.0  # each wait (not spin) wakes this late: a busy or virtual machine
    reply_s: float = 0.0  # scripted time each reply costs (a starved process answers slowly)
    spin_overrun: float = 0.0  # the next spin ends this long after its deadline (once)
    closed: bool = False
    allowance: int = 1 << 62  # bytes `receive` may still read in this refresh (see `allow`)
    allowed: list[int] = field(default_factory=list)  # every `allow`
    received: list[int] = field(default_factory=lambda: [0])  # bytes read since each `allow`

    def send(self, command: Command | bytes, *, request_id: int | str = 1, at: float | None = None,
             sender: bytes = b"ctl") -> None:  # fmt: skip
        body = command if isinstance(command, bytes) else encode_request(Request(id=request_id, command=command))
        self.inbox.append((at, Incoming(envelope=(sender,), body=body)))
        self.inbox.sort(key=lambda item: -1.0 if item[0] is None else item[0])

    def send_frames(self, incoming: Incoming, *, at: float | None = None) -> None:
        """A request exactly as the real transport would hand it on (a refused envelope, a memoryview)."""
        self.inbox.append((at, incoming))
        self.inbox.sort(key=lambda item: -1.0 if item[0] is None else item[0])

    def allow(self, max_bytes: int) -> None:
        self.allowance = max_bytes
        self.allowed.append(max_bytes)
        self.received.append(0)

    def _due(self) -> bool:
        if self.allowance <= 0:
            return False
        return bool(self.inbox) and (
            self.inbox[0][0] is None or self.time is None or self.inbox[0][0] <= self.time.now()
        )

    def wait(self, timeout_s: float) -> bool:
        if self._due():
            return True
        if self.time is None:
            return False
        arrival = self.inbox[0][0] if self.inbox and self.allowance > 0 else None  # spent: only time passes
        deadline = self.time.now() + max(0.0, timeout_s)
        if arrival is not None and arrival <= deadline:
            self.time.t = arrival + self.oversleep
            return True
        self.time.t = deadline + self.oversleep
        return False

    def spin(self, timeout_s: float) -> bool:
        self.spins.append(timeout_s)
        if self.spin_overrun and self.time is not None:  # descheduled while spinning, through the deadline
            self.time.advance(timeout_s + self.spin_overrun)
            self.spin_overrun = 0.0
            return self._due()
        oversleep, self.oversleep = self.oversleep, 0.0  # a spinning thread is never woken late
        try:
            return self.wait(timeout_s)
        finally:
            self.oversleep = oversleep

    def receive(self) -> Incoming | None:
        if not self._due():
            return None
        incoming = self.inbox.pop(0)[1]
        size = len(incoming.body) + sum(len(frame) for frame in incoming.envelope)
        self.allowance -= size
        self.received[-1] += size
        return incoming

    def reply(self, envelope: tuple[bytes, ...], body: bytes) -> None:
        self.replies.append((envelope, json.loads(body)))
        if self.time is not None:
            self.time.advance(self.reply_s)

    def publish(self, topic: bytes, body: bytes) -> None:
        self.events.append(decode_event(topic, body))

    def reload_keys(self) -> str | None:
        return None  # plain sockets: no CURVE keys to read again

    def refused_handshakes(self) -> list[str]:
        return []  # plain sockets: no handshakes to refuse

    def close(self) -> None:
        self.closed = True

    def reply_to(self, request_id: int | str) -> dict[str, Any]:
        found = [body for _, body in self.replies if body["id"] == request_id]
        assert len(found) == 1, f"replies to id {request_id!r}: {found}"
        return found[0]

    def of(self, kind: type[Event]) -> list[Any]:
        return [event for event in self.events if isinstance(event, kind)]


class _NoResidency:
    resident_bytes = 0

    def unload(self, stimulus_id: str) -> int:
        return 0


@dataclass
class FakeOutput:
    """A `ServiceOutput` without GL: remembers what each image holds; each render costs `draw_s`."""

    time: ScriptedTime | None = None
    draw_s: float = 0.0
    settings: CompositorSettings = field(default_factory=lambda: CompositorSettings(mode="side-by-side"))
    images: list[StereoPlan | None] = field(default_factory=lambda: [None, None])
    shown: int = 0
    renders: int = 0
    presented: list[StereoPlan | None] = field(default_factory=list)
    standby_drawn: list[StereoPlan] = field(default_factory=list)  # every render_standby, in order
    supports_standby: bool = True
    keeps_images: bool = True
    copies_standby: bool = False  # promote copies the standby image (a window's back buffer) instead of swapping
    residency: Any = field(default_factory=_NoResidency)

    def _cost(self) -> None:
        self.renders += 1
        if self.time is not None:
            self.time.advance(self.draw_s)

    def render(self, plan: StereoPlan) -> None:
        self._cost()
        self.images[self.shown] = plan

    def render_standby(self, plan: StereoPlan) -> None:
        self._cost()
        self.images[1 - self.shown] = plan
        self.standby_drawn.append(plan)

    def promote_standby(self) -> None:
        if self.copies_standby:
            self.images[self.shown] = self.images[1 - self.shown]
        else:
            self.shown = 1 - self.shown

    def finish(self) -> None:
        pass

    def flush(self) -> None:
        pass

    def present(self) -> None:
        self.presented.append(self.images[self.shown])
        if not self.keeps_images:
            self.images[self.shown] = None  # a back buffer is undefined after the swap

    def read_back(self) -> None:
        return None

    def close(self) -> None:
        pass


def served_catalog(*stimuli: tuple[str, int, float]) -> ServedCatalog:
    """A catalog listing (id, frames, fps) entries, without files (for loops that never load)."""
    items = {
        stimulus_id: ServedStimulus(stimulus_id=stimulus_id, frames=frames, fps=fps, stim_file=f"{stimulus_id}.mkv",
                                    entry=ManifestEntry(id=stimulus_id, manifest=f"{stimulus_id}.stim.toml"))
        for stimulus_id, frames, fps in stimuli
    }  # fmt: skip
    return ServedCatalog(Path("/nonexistent-catalog"), items)


def make_resident(core: PresenterCore, stimulus_id: str, frames: int, fps: float) -> None:
    """Tell the core a stimulus is resident (the GL-free loop tests draw nothing real)."""
    core.begin_load(stimulus_id)
    core.finish_load(StimulusInfo(stimulus_id=stimulus_id, frame_count=frames, fps=fps))
