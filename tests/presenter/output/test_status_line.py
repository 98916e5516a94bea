"""The operator's status line, its throttle, where text goes over the preview, and the text's image
(pure: no GL, no window)."""

from __future__ import annotations

import numpy as np

from presenter.core import FixationState, FrameFlip, FrameMissed, FramePlan
from presenter.output.status_line import (
    LINE_PX,
    PAD_PX,
    MissCounter,
    PreviewStatus,
    ServiceStatus,
    SteadyThrottle,
    TextBox,
    Throttle,
    box_height,
    buffer_labels,
    overlay_boxes,
)
from presenter.output.text_overlay import text_image
from presenter.output.window_layout import plan_routes


def status(**changes: object) -> PreviewStatus:
    values: dict[str, object] = {"stimulus_id": "grasp-01", "frame": 37, "frame_count": 250, "playing": True,
                                 "mode": "anaglyph", "swap_eyes": True, "missed": 3}  # fmt: skip
    values.update(changes)
    return PreviewStatus(**values)  # type: ignore[arg-type]


def test_the_preview_line_says_stimulus_frame_state_mode_eyes_and_misses() -> None:
    assert status().line() == "grasp-01  frame 37/250  playing  mode anaglyph  eyes swapped  missed 3"
    assert status(playing=False, swap_eyes=False, missed=0, mode="quad-buffer").line() == (
        "grasp-01  frame 37/250  paused  mode quad-buffer  eyes as stored  missed 0"
    )
    assert status(frame=None).line().startswith("grasp-01  frame -/250  ")


def plan(content: str = "frame", **changes: object) -> FramePlan:
    values: dict[str, object] = {"vsync": 10, "t_target": 0.2, "content": content, "fixation": FixationState()}
    if content != "blank":
        values.update(stimulus_id="grasp-01", left_frame=12, right_frame=12)
    if content == "frame":
        values.update(trial_id="t7", position=12, loop=0)
    values.update(changes)
    return FramePlan(**values)  # type: ignore[arg-type]


def test_the_service_line_says_what_the_refresh_shows_the_trial_the_state_and_misses() -> None:
    assert ServiceStatus(plan=plan(), state="playing", missed=2).line() == (
        "grasp-01  frame 12  trial t7  playing  missed 2"
    )
    assert ServiceStatus(plan=plan("hold"), state="armed").line() == "grasp-01  frame 12  held  armed  missed 0"
    assert ServiceStatus(plan=plan("blank"), state="idle").line() == "blank  idle  missed 0"


def test_missed_refreshes_are_summed_from_the_cores_frame_missed_events() -> None:
    counter = MissCounter()
    missed = FrameMissed(trial_id=1, stimulus_id="s", vsync=9, t_flip=0.1, missed_vsyncs=(6, 7, 8),
                         frames_hit=(1, 2, 2), positions_hit=(1, 2, 3))  # fmt: skip
    shown = FrameFlip(trial_id=1, stimulus_id="s", vsync=9, t_flip=0.1, planned_vsync=9, frame=3, position=4,
                      loop=0, photodiode=False)  # fmt: skip
    counter.observe([shown, missed])
    counter.observe([])
    counter.observe([missed])
    assert counter.missed == 6


def test_the_throttle_passes_changes_only_and_counters_at_most_once_per_interval() -> None:
    throttle = Throttle(interval_s=0.25)
    assert throttle.offer("a", now=0.0) == "a"
    assert throttle.offer("a", now=1.0) is None  # unchanged: never again
    assert throttle.offer("b", now=1.1) == "b"
    assert throttle.offer("c", now=1.2) is None  # too soon
    assert throttle.offer("c", now=1.2, urgent=True) == "c"
    assert throttle.offer("d", now=1.3) is None and throttle.offer("d", now=1.46) == "d"


def test_a_steady_throttle_shows_view_changes_at_once_and_frame_numbers_a_few_times_a_second() -> None:
    throttle = SteadyThrottle(interval_s=0.25)
    shown = [throttle.offer(status(frame=frame), now=frame / 60) for frame in range(60)]  # one second, 60 Hz
    assert [line is not None for line in shown].count(True) == 4  # frames 0, 15, 30, 45
    assert throttle.offer(status(frame=60, playing=False), now=1.0) is not None  # paused: at once
    assert throttle.offer(status(frame=60, playing=False), now=1.05) is None  # unchanged
    assert throttle.offer(status(frame=60, playing=False, missed=9), now=1.1) is None  # a counter: waits
    assert throttle.offer(status(frame=60, playing=False, mode="mono-left"), now=1.12) is not None


def test_two_buffer_modes_label_each_buffer_and_single_buffer_modes_none() -> None:
    assert buffer_labels("quad-buffer", ("left", "right")) == {
        "left": "LEFT buffer (quad-buffer)", "right": "RIGHT buffer (quad-buffer)"
    }  # fmt: skip
    assert buffer_labels("dual-projector", ("left", "right"))["right"] == "RIGHT projector (dual-projector)"
    assert buffer_labels("side-by-side", ("screen",)) == {}


def test_the_boxes_over_the_preview_window() -> None:
    routes = plan_routes(("left", "right"), [(640, 240)]).routes  # side by side, 320 each
    line = status(mode="quad-buffer").line()
    boxes = overlay_boxes(routes, (640, 240), mode="quad-buffer", line=line, keys=("space  play", "q  quit"))
    assert boxes == (
        TextBox(lines=("LEFT buffer (quad-buffer)",), x=6, y=6),
        TextBox(lines=("RIGHT buffer (quad-buffer)",), x=326, y=6),
        TextBox(lines=("space  play", "q  quit"), x=6, y=6 + box_height(1) + 6),  # below the labels
        TextBox(lines=(line,), x=0, y=240 - box_height(1), width=640),  # a band along the bottom
    )
    single = plan_routes(("screen",), [(640, 240)]).routes
    assert overlay_boxes(single, (640, 240), mode="anaglyph", line=None) == ()
    hidden = overlay_boxes(routes, (640, 240), mode="quad-buffer", line=None, keys=("k",), labels=False)
    assert hidden == (TextBox(lines=("k",), x=6, y=6),)


def test_text_images_are_white_text_on_a_translucent_box_of_the_fixed_metrics() -> None:
    image = text_image(["frame 37/250", "paused"], min_width=300)
    assert image.shape == (2 * LINE_PX + 2 * PAD_PX, 300, 4) and image.dtype == np.uint8
    box = image[..., 3] < 255
    assert box.mean() > 0.8  # mostly the translucent box
    text = image[..., 0] > 128
    assert text[: PAD_PX + LINE_PX].any() and text[PAD_PX + LINE_PX :].any()  # a line of text in each row
    assert not text[:, 150:].any()  # short lines: the right of the band is empty
    wide = text_image(["x" * 80])
    assert wide.shape[1] > 300  # the box grows with its text
    assert np.array_equal(text_image(["caf\u00e9"]), text_image(["caf?"]))  # ASCII only


def test_a_frame_stepped_while_paused_is_shown_at_once() -> None:
    throttle = SteadyThrottle(interval_s=0.25)
    assert throttle.offer(status(frame=5, playing=False), now=0.0) is not None
    assert throttle.offer(status(frame=6, playing=False), now=0.01) is not None
