"""Lab Streaming Layer markers: trial onsets, ends and missed refreshes on the LSL clock (`serve --lsl`).

    markers = LslMarkers.open(rig="lab2", clock=clock)    # a marker outlet; needs pylsl (the `lsl` extra)
    markers.mark(events)                                  # from the frame loop, right after the flip
    markers.close()

LabRecorder (or any LSL inlet) records the stream beside the neural data, so stimulus onsets land on
the recording's timeline without a photodiode. Each marker is one string sample, a compact JSON
object, stamped with the *flip* time, not the time it was sent:

    {"event":"trial.onset","trial_id":"t1","stimulus":"grasp","vsync":115,"target_vsync":115}   at t_flip
    {"event":"frame.missed","trial_id":"t1","vsync":131,"missed_refreshes":2,"frames":[14,15]}  at t_flip
    {"event":"trial.end","trial_id":"t1","stimulus":"grasp","reason":"completed","frames_shown":100,
     "missed_refreshes":2}                                                                       at t_end

Presenter times map to the LSL clock (`pylsl.local_clock`, the machine's monotonic clock) by an offset
measured when the outlet opens (best of a few readings of both clocks); for the paced and swap
clocks, which read the same monotonic clock, it is zero to within microseconds. Pushing a sample is a
lock-free queue put in liblsl: it costs the frame loop microseconds.
"""

from __future__ import annotations

import json
import logging
import socket
from collections.abc import Callable, Iterable
from typing import Any

from presenter.core import CoreEvent, FrameMissed, TrialEnd, TrialOnset
from presenter.service.errors import ServiceError

__all__ = ["LslMarkers", "marker"]

log = logging.getLogger(__name__)

STREAM_TYPE = "Markers"


def marker(event: CoreEvent) -> tuple[str, float] | None:
    """The marker text and its presenter time for an event that has one (None for the others)."""
    if isinstance(event, TrialOnset):
        body: dict[str, Any] = {"event": "trial.onset", "trial_id": event.trial_id, "stimulus": event.stimulus_id,
                                "vsync": event.vsync, "target_vsync": event.target_vsync}  # fmt: skip
        t = event.t_flip
    elif isinstance(event, FrameMissed):
        body = {"event": "frame.missed", "trial_id": event.trial_id, "vsync": event.vsync,
                "missed_refreshes": event.missed_refreshes, "frames": list(event.frames_hit)}  # fmt: skip
        t = event.t_flip
    elif isinstance(event, TrialEnd):
        body = {"event": "trial.end", "trial_id": event.trial_id, "stimulus": event.stimulus_id, "reason": event.reason,
                "frames_shown": event.frames_shown, "missed_refreshes": event.missed_refreshes}  # fmt: skip
        t = event.t_end
    else:
        return None
    return json.dumps(body, separators=(",", ":")), t


class LslMarkers:
    """A marker outlet (see the module docstring)."""

    def __init__(self, outlet: Any, *, offset_s: float, source_id: str) -> None:
        self._outlet = outlet
        self.offset_s = offset_s  # LSL clock minus presenter clock
        self.source_id = source_id
        self.pushed = 0

    @classmethod
    def open(cls, *, rig: str, now: Callable[[], float], source_id: str | None = None) -> LslMarkers:
        """The outlet `mirrorstim-<rig>` (type Markers); ServiceError when pylsl is missing or fails."""
        try:
            import pylsl  # type: ignore[import-untyped]
        except ImportError as exc:
            raise ServiceError(
                f"--lsl: the Lab Streaming Layer needs pylsl, which is not installed ({exc}); "
                "install it with: pip install 'mirrorstim[lsl]'"
            ) from exc
        source = source_id or f"mirrorstim-{rig}-{socket.gethostname()}"
        try:
            info = pylsl.StreamInfo(f"mirrorstim-{rig}", STREAM_TYPE, 1, pylsl.IRREGULAR_RATE, pylsl.cf_string, source)
            info.desc().append_child_value("software", "mirrorstim presenter")
            info.desc().append_child_value(
                "content", "JSON markers: trial.onset, frame.missed, trial.end at flip times"
            )
            outlet = pylsl.StreamOutlet(info)
        except Exception as exc:  # liblsl's own errors (network set-up) are RuntimeErrors of several kinds
            raise ServiceError(f"--lsl: the marker stream could not be opened: {exc}") from exc
        samples = []
        for _ in range(5):  # the reading pair with the smallest gap between the presenter's two readings
            before = now()
            lsl = pylsl.local_clock()
            after = now()
            samples.append((after - before, lsl - (before + after) / 2))
        offset = min(samples)[1]
        log.info(
            "LSL marker stream %r (source %r); LSL clock = presenter clock %+.6f s", f"mirrorstim-{rig}", source, offset
        )
        return cls(outlet, offset_s=offset, source_id=source)

    def mark(self, events: Iterable[CoreEvent]) -> None:
        for event in events:
            made = marker(event)
            if made is not None:
                text, t = made
                self._outlet.push_sample([text], t + self.offset_s)
                self.pushed += 1

    def close(self) -> None:
        self._outlet = _Closed()


class _Closed:
    def push_sample(self, sample: list[str], timestamp: float) -> None:
        return None
