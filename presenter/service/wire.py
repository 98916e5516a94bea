"""Between the core and the wire: core events and state as protocol messages, refusals as error replies.

    event = onset_event(core_onset, seq=3, t=now)        # presenter.core events -> protocol.wire
    info = error_info(ErrorCode.BUSY, message)           # an error reply's body, cut to the limits

Where the core's own data is a protocol message (`arm` and `play` results) the core returns that
message and nothing here copies it. The events are the core's, richer than their messages (the log
needs the planned vsync, the photodiode, the positions a miss hit, the whole trial log) and without
the publisher's `seq` and `t`; the fixation spot is the core's state with its rig defaults and ranges.
Those are mapped here, each by the protocol class's own constructor, so a field either message
renames or drops is a TypeError (and a mypy error), never a value passed over in silence. The core's
refusal codes are protocol error codes: `ErrorCode(error.code)` (a test checks every one).
"""

from __future__ import annotations

from presenter.core import FixationState
from presenter.core import events as core_events
from protocol import wire as wire
from protocol.errors import ValidationError
from protocol.wire import MAX_LIST_ITEMS

__all__ = [
    "error_info",
    "fixation_result",
    "frame_event",
    "missed_event",
    "missed_message",
    "onset_event",
    "trial_end_event",
]


def error_info(code: wire.ErrorCode, message: str, *, field: str = "", allowed: str = "") -> wire.ErrorInfo:
    """An error reply's body, with over-long or odd text cut and escaped to the protocol's limits."""
    return wire.ErrorInfo.from_error(ValidationError(message, code=code.value, field=field, allowed=allowed))


def fixation_result(fixation: FixationState) -> wire.FixationState:
    return wire.FixationState(
        visible=fixation.visible,
        x=fixation.x,
        y=fixation.y,
        radius=fixation.radius,
        luminance=fixation.luminance,
        dim_luminance=fixation.dim_luminance,
        dimmed=fixation.dimmed,
    )


def onset_event(event: core_events.TrialOnset, *, seq: int, t: float) -> wire.TrialOnset:
    return wire.TrialOnset(
        seq=seq,
        t=t,
        trial_id=event.trial_id,
        stimulus=event.stimulus_id,
        t_receipt=event.t_received,
        at=event.at,
        target_vsync=event.target_vsync,
        t_target=event.t_target,
        vsync=event.vsync,
        t_flip=event.t_flip,
    )


def frame_event(event: core_events.FrameFlip, *, seq: int, t: float) -> wire.FrameShown:
    return wire.FrameShown(
        seq=seq,
        t=t,
        trial_id=event.trial_id,
        frame=event.frame,
        loop=event.loop,
        position=event.position,
        vsync=event.vsync,
        t_flip=event.t_flip,
    )


def missed_event(event: core_events.FrameMissed, *, seq: int, t: float) -> wire.FrameMissed:
    return wire.FrameMissed(
        seq=seq,
        t=t,
        trial_id=event.trial_id,
        vsync=event.vsync,
        t_flip=event.t_flip,
        missed_refreshes=event.missed_refreshes,
        frames=event.frames_hit[:MAX_LIST_ITEMS],
    )


def trial_end_event(event: core_events.TrialEnd, *, seq: int, t: float) -> wire.TrialEnd:
    return wire.TrialEnd(
        seq=seq,
        t=t,
        trial_id=event.trial_id,
        stimulus=event.stimulus_id,
        frames_shown=event.frames_shown,
        missed_refreshes=event.missed_refreshes,
        vsync=event.vsync,
        t_end=event.t_end,
        reason=event.reason,
    )


def missed_message(event: core_events.FrameMissed) -> str:
    """The `log` warning that repeats a `frame.missed` event in words."""
    frames = ", ".join(str(frame) for frame in event.frames_hit[:20])
    more = f" and {len(event.frames_hit) - 20} more" if len(event.frames_hit) > 20 else ""
    return (
        f"trial {event.trial_id!r}: {event.missed_refreshes} refresh(es) missed before vsync {event.vsync} "
        f"(frames {frames or 'none'}{more})"
    )
