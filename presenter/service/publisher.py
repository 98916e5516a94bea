"""Events out: core events and service notices as protocol events, numbered per topic, published.

    publisher = Publisher(transport, now=clock.now)
    publisher.publish_core(core.record_flip(flip))       # trial.onset, frame, frame.missed, trial.end
    publisher.loaded(stimulus_id, ok=True, frames=.., fps=.., bytes=..)
    publisher.log("warning", "trial 7: ...")

`seq` counts per topic from 0 (PROTOCOL.md section 6); `t` is the presenter clock when published.
A `frame.missed` is repeated as a `log` warning in words. Encoding happens here, on the frame
thread, right after the flip (about 20 us an event); sending never blocks (see the transport).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from typing import Protocol

from presenter.core import events as core_events
from presenter.service import wire
from presenter.service.transport import Transport
from protocol import wire as msg
from protocol.errors import ValidationError
from protocol.wire import encode_event

__all__ = ["MarkerSink", "Publisher"]

log = logging.getLogger(__name__)


class MarkerSink(Protocol):
    """Where core events also go as markers (`presenter.service.lsl.LslMarkers`)."""

    def mark(self, events: Iterable[core_events.CoreEvent]) -> None: ...


class Publisher:
    """Numbers, encodes and publishes events (see the module docstring)."""

    def __init__(self, transport: Transport, *, now: Callable[[], float], markers: MarkerSink | None = None) -> None:
        self._transport = transport
        self._now = now
        self._markers = markers
        self._seq: dict[str, int] = {}
        self.published = 0

    def next_seq(self, topic: str) -> int:
        seq = self._seq.get(topic, 0)
        self._seq[topic] = seq + 1
        return seq

    def send(self, event: msg.Event) -> None:
        try:
            topic, body = encode_event(event)
        except ValidationError as exc:  # an event over the size limit: say so instead
            log.error("event %s not published: %s", event.TOPIC, exc)
            return
        self._transport.publish(topic, body)
        self.published += 1

    def publish_core(self, events: Iterable[core_events.CoreEvent]) -> None:
        events = tuple(events)
        if self._markers is not None:  # trial.onset, frame.missed on the LSL clock (serve --lsl); trial.end below
            self._markers.mark(e for e in events if not isinstance(e, core_events.TrialEnd))
        for event in events:
            if isinstance(event, core_events.FrameFlip):
                self.send(wire.frame_event(event, seq=self.next_seq("frame"), t=self._now()))
            elif isinstance(event, core_events.TrialOnset):
                self.send(wire.onset_event(event, seq=self.next_seq("trial.onset"), t=self._now()))
            elif isinstance(event, core_events.FrameMissed):
                self.send(wire.missed_event(event, seq=self.next_seq("frame.missed"), t=self._now()))
                self.log("warning", wire.missed_message(event))
            elif isinstance(event, core_events.TrialEnd):
                self.trial_end(event)

    def trial_end(self, event: core_events.TrialEnd) -> None:
        if self._markers is not None:
            self._markers.mark((event,))
        self.send(wire.trial_end_event(event, seq=self.next_seq("trial.end"), t=self._now()))

    def loaded(
        self,
        stimulus_id: str,
        *,
        frames: int | None = None,
        fps: float | None = None,
        gpu_bytes: int | None = None,
        error_code: msg.ErrorCode | None = None,
        error_message: str | None = None,
    ) -> None:
        """A `stimulus.loaded` event: ok with frames, fps and bytes, or not ok with an error."""
        ok = error_code is None
        message = None if error_message is None else wire.error_info(msg.ErrorCode.INTERNAL, error_message).message
        event = msg.StimulusLoaded(
            seq=self.next_seq("stimulus.loaded"),
            t=self._now(),
            stimulus=stimulus_id,
            ok=ok,
            frames=frames if ok else None,
            fps=fps if ok else None,
            bytes=gpu_bytes if ok else None,
            error_code=error_code,
            error_message=message if not ok else None,
        )
        self.send(event)

    def log(self, level: msg.LogLevel, message: str) -> None:
        text = wire.error_info(msg.ErrorCode.INTERNAL, message).message  # cut and escaped to fit
        self.send(msg.LogEvent(seq=self.next_seq("log"), t=self._now(), level=level, message=text))
