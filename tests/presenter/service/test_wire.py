"""Core data as protocol messages: error codes, event mapping."""

from __future__ import annotations

import typing

from presenter.core import CoreErrorCode, FixationState
from presenter.core import events as core_events
from presenter.service import wire
from protocol import wire as msg


def test_every_core_refusal_code_is_a_protocol_error_code() -> None:
    for code in typing.get_args(CoreErrorCode):
        assert msg.ErrorCode(code).value == code


def test_error_bodies_are_cut_and_escaped_to_the_protocols_limits() -> None:
    info = wire.error_info(msg.ErrorCode.BUSY, "bad\x00text " + "y" * 5000)
    assert info.code == msg.ErrorCode.BUSY and "\\x00" in info.message and len(info.message) == 4096


def test_core_events_become_protocol_events() -> None:
    flip = core_events.FrameFlip(trial_id=3, stimulus_id="s", vsync=9, t_flip=0.15, planned_vsync=9, frame=4,
                                 position=6, loop=1, photodiode=False)  # fmt: skip
    shown = wire.frame_event(flip, seq=2, t=0.151)
    assert (shown.seq, shown.trial_id, shown.frame, shown.loop, shown.vsync, shown.t_flip) == (2, 3, 4, 1, 9, 0.15)
    missed = core_events.FrameMissed(trial_id=3, stimulus_id="s", vsync=12, t_flip=0.2, missed_vsyncs=(10, 11),
                                     frames_hit=(5, 6), positions_hit=(7, 8))  # fmt: skip
    event = wire.missed_event(missed, seq=0, t=0.2)
    assert (event.missed_refreshes, event.frames) == (2, (5, 6))
    assert wire.missed_message(missed) == "trial 3: 2 refresh(es) missed before vsync 12 (frames 5, 6)"
    spot = wire.fixation_result(FixationState(visible=True, x=0.5, dimmed=True))
    assert (spot.visible, spot.x, spot.dimmed, spot.dim_luminance) == (True, 0.5, True, 0.3)
