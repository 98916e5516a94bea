"""The message dataclasses: the protocol's set of commands and events, field ranges, cross-field rules."""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest

from protocol.errors import ErrorCode, ValidationError
from protocol.schema import fields_of
from protocol.wire import (
    COMMANDS,
    EVENTS,
    TOPICS,
    Arm,
    ArmResult,
    CatalogResult,
    ErrorInfo,
    ErrorReply,
    Fixation,
    FixationState,
    FrameMissed,
    FrameShown,
    Hello,
    ListedStimulus,
    Load,
    LogEvent,
    OkReply,
    Play,
    Request,
    StatusResult,
    StimulusLoaded,
    Stop,
    TimeResult,
    TrialEnd,
)

ARM: dict[str, Any] = {"stimulus": "a", "trial_id": 1}
FIX: dict[str, Any] = {
    "visible": True,
    "x": 0.0,
    "y": 0.0,
    "radius": 0.02,
    "luminance": 1.0,
    "dim_luminance": 0.3,
    "dimmed": False,
}


def test_the_commands_and_events_of_the_design() -> None:
    assert list(COMMANDS) == [
        "hello",
        "time",
        "catalog",
        "rescan",
        "load",
        "unload",
        "arm",
        "play",
        "stop",
        "blank",
        "fixation",
        "status",
        "shutdown",
    ]
    assert list(TOPICS) == [
        "trial.onset",
        "frame",
        "frame.missed",
        "trial.end",
        "stimulus.loaded",
        "catalog.rescanned",
        "log",
    ]
    assert all(cls.CMD == name for name, cls in COMMANDS.items())
    assert all(cls.TOPIC == name for name, cls in EVENTS.items())
    for event in EVENTS.values():
        assert [info.name for info in fields_of(event)][:2] == ["seq", "t"]


def test_messages_are_frozen_slotted_and_keyword_only() -> None:
    hello = Hello(client="task")
    with pytest.raises(dataclasses.FrozenInstanceError):
        hello.client = "other"  # type: ignore[misc]
    assert not hasattr(hello, "__dict__")
    with pytest.raises(TypeError):
        Hello("task")  # type: ignore[call-arg]


def test_defaults_and_normalisation() -> None:
    arm = Arm(stimulus="grasp-01", trial_id="t1")
    assert (arm.start_frame, arm.end_frame, arm.loops, arm.on_end) == (0, None, 1, "blank")
    fixation = Fixation(x=1, radius=0.5)
    assert type(fixation.x) is float and fixation.x == 1.0  # an integer becomes a float
    assert Fixation().visible is None  # every fixation field is optional: None keeps the current value
    missed = FrameMissed(seq=0, t=1, trial_id=1, vsync=3, t_flip=1, missed_refreshes=2, frames=[4, 5])  # type: ignore[arg-type]
    assert missed.frames == (4, 5)
    status = StatusResult(
        state="idle",
        t=0.0,
        vsync=0,
        refresh_hz=60.0,
        trial_id=None,
        stimulus=None,
        frame=None,
        loaded=(),
        loading=(),
        missed_refreshes=0,
        fixation=FIX,
    )  # type: ignore[arg-type]
    assert status.fixation == FixationState(**FIX)
    assert ErrorInfo(code="busy", message="m").code is ErrorCode.BUSY  # type: ignore[arg-type]


# (class, good fields, field to break, bad value, code, message)
REFUSALS: list[tuple[type[Any], dict[str, Any], str, object, str, str]] = [
    (
        Hello,
        {"client": "a"},
        "client",
        "",
        "out_of_range",
        "field 'client' = '' (0 characters): expected a string of 1 to 64 characters (no control characters)",
    ),
    (
        Hello,
        {"client": "a"},
        "client",
        "tab\there",
        "out_of_range",
        "field 'client' = 'tab\\there' (control character)",
    ),
    (Hello, {"client": "a"}, "client", "\ud800", "out_of_range", "(lone surrogate)"),
    (Hello, {"client": "a"}, "client", 5, "bad_type", "field 'client' = 5: expected a string"),
    (
        Load,
        {"stimulus": "a"},
        "stimulus",
        "../etc",
        "out_of_range",
        "field 'stimulus' = '../etc': expected an id of 1-128 letters, digits, '.', '_' or '-' starting with a letter",
    ),
    (
        Load,
        {"stimulus": "a"},
        "layout",
        "sbs",
        "out_of_range",
        "field 'layout' = 'sbs': expected one of 'separate', 'side-by-side', 'top-bottom', 'row-interleaved', "
        "'frame-sequential', 'image-folders'",
    ),
    (
        Arm,
        ARM,
        "trial_id",
        1.5,
        "bad_type",
        "field 'trial_id' = 1.5: expected an integer in [-9007199254740991, 9007199254740991] or a string of 1 to 64",
    ),
    (Arm, ARM, "trial_id", 2**53, "out_of_range", "field 'trial_id' = 9007199254740992"),
    (Arm, ARM, "trial_id", True, "bad_type", "field 'trial_id' = True"),
    (Arm, ARM, "start_frame", -1, "out_of_range", "field 'start_frame' = -1: expected an integer in [0, 9999999]"),
    (Arm, ARM, "start_frame", True, "bad_type", "field 'start_frame' = True: expected an integer"),
    (Arm, ARM, "start_frame", 2.0, "bad_type", "field 'start_frame' = 2.0: expected an integer"),
    (Arm, ARM, "loops", 0, "out_of_range", "field 'loops' = 0: expected an integer in [1, 1000000]"),
    (Arm, ARM, "on_end", "loop", "out_of_range", "field 'on_end' = 'loop': expected one of 'blank', 'hold'"),
    (Play, {}, "at", -0.5, "out_of_range", "field 'at' = -0.5: expected a finite number in [0, 1e+12], or null"),
    (Play, {}, "at", float("nan"), "out_of_range", "field 'at' = nan"),
    (Play, {}, "at", float("inf"), "out_of_range", "field 'at' = inf"),
    (Play, {}, "at", "now", "bad_type", "field 'at' = 'now'"),
    (Play, {}, "at", 10**400, "out_of_range", "field 'at' = 1000000"),
    (Stop, {}, "then", None, "bad_type", "field 'then' = None: expected one of 'blank', 'hold'"),
    (Fixation, {}, "x", 1.01, "out_of_range", "field 'x' = 1.01: expected a finite number in [-1, 1], or null"),
    (Fixation, {}, "y", -1.5, "out_of_range", "field 'y' = -1.5"),
    (
        Fixation,
        {},
        "radius",
        0.0,
        "out_of_range",
        "field 'radius' = 0.0: expected a finite number in (0, 0.5], or null",
    ),
    (Fixation, {}, "radius", 0.51, "out_of_range", "field 'radius' = 0.51"),
    (Fixation, {}, "luminance", 1.1, "out_of_range", "field 'luminance' = 1.1: expected a finite number in [0, 1]"),
    (Fixation, {}, "dim_luminance", -0.1, "out_of_range", "field 'dim_luminance' = -0.1"),
    (Fixation, {}, "visible", 1, "bad_type", "field 'visible' = 1: expected true or false, or null"),
    (FixationState, FIX, "dimmed", None, "bad_type", "field 'dimmed' = None: expected true or false"),
    (TimeResult, {"t": 1.0}, "t", None, "bad_type", "field 't' = None: expected a finite number in [0, 1e+12]"),
    (
        ListedStimulus,
        {"stimulus": "a", "frames": 1, "fps": 50.0, "loaded": False},
        "frames",
        0,
        "out_of_range",
        "field 'frames' = 0: expected an integer in [1, 10000000]",
    ),
    (
        ListedStimulus,
        {"stimulus": "a", "frames": 1, "fps": 50.0, "loaded": False},
        "fps",
        0,
        "out_of_range",
        "field 'fps' = 0: expected a finite number in (0, 1000]",
    ),
    (
        CatalogResult,
        {"stimuli": ()},
        "stimuli",
        [{"stimulus": "a", "frames": 1, "fps": 1, "loaded": 0}],
        "bad_type",
        "field 'stimuli[0].loaded' = 0: expected true or false",
    ),
    (
        ArmResult,
        {
            "trial_id": 1,
            "stimulus": "a",
            "start_frame": 0,
            "end_frame": 0,
            "frames": 1,
            "loops": 1,
            "refreshes_per_frame": 1.0,
            "total_refreshes": 1,
            "duration_s": 1.0,
        },
        "warnings",
        ("x",) * 65,
        "out_of_range",
        "(65 items): expected an array of at most 64 items",
    ),
    (
        FrameShown,
        {"seq": 0, "t": 0.0, "trial_id": 1, "frame": 0, "loop": 0, "position": 0, "vsync": 0, "t_flip": 0.0},
        "seq",
        -1,
        "out_of_range",
        "field 'seq' = -1: expected an integer in [0, 9007199254740991]",
    ),
    (
        FrameMissed,
        {"seq": 0, "t": 0.0, "trial_id": 1, "vsync": 0, "t_flip": 0.0, "missed_refreshes": 1, "frames": ()},
        "missed_refreshes",
        0,
        "out_of_range",
        "field 'missed_refreshes' = 0: expected an integer in [1, 9007199254740991]",
    ),
    (
        FrameMissed,
        {"seq": 0, "t": 0.0, "trial_id": 1, "vsync": 0, "t_flip": 0.0, "missed_refreshes": 1, "frames": ()},
        "frames",
        (1, -2),
        "out_of_range",
        "field 'frames[1]' = -2",
    ),
    (
        TrialEnd,
        {
            "seq": 0,
            "t": 0.0,
            "trial_id": 1,
            "stimulus": "a",
            "frames_shown": 0,
            "missed_refreshes": 0,
            "vsync": 0,
            "t_end": 0.0,
            "reason": "completed",
        },
        "reason",
        "done",
        "out_of_range",
        "field 'reason' = 'done': expected one of 'completed', 'stopped', 'error'",
    ),
    (
        LogEvent,
        {"seq": 0, "t": 0.0, "level": "info", "message": "x"},
        "level",
        "fatal",
        "out_of_range",
        "field 'level' = 'fatal': expected one of 'debug', 'info', 'warning', 'error'",
    ),
    (
        LogEvent,
        {"seq": 0, "t": 0.0, "level": "info", "message": "x"},
        "message",
        "x" * 4097,
        "out_of_range",
        "(4097 characters): expected a string of 1 to 4096 characters (tab and newline allowed)",
    ),
    (
        ErrorInfo,
        {"code": "busy", "message": "m"},
        "code",
        "oops",
        "out_of_range",
        "field 'code' = 'oops': expected one of 'bad_json', 'oversize'",
    ),
]


@pytest.mark.parametrize(
    ("cls", "good", "name", "bad", "code", "message"),
    REFUSALS,
    ids=[f"{r[0].__name__}.{r[2]}={r[3]!r}"[:60] for r in REFUSALS],
)
def test_every_field_refuses_what_it_does_not_allow(
    cls: type[Any], good: dict[str, Any], name: str, bad: object, code: str, message: str
) -> None:
    cls(**good)  # the good fields alone are valid
    with pytest.raises(ValidationError) as caught:
        cls(**{**good, name: bad})
    error = caught.value
    assert error.code == code
    assert error.field == name or error.field.startswith(name + "[")
    assert message in str(error)
    assert error.allowed and error.allowed in str(error)


def test_arm_end_frame_must_not_precede_start_frame() -> None:
    assert Arm(stimulus="a", trial_id=1, start_frame=5, end_frame=5).end_frame == 5
    with pytest.raises(
        ValidationError,
        match=r"field 'end_frame' = 4 is before start_frame = 5: expected an integer "
        r"in \[5, 9999999\] \(at or after start_frame\), or null",
    ) as caught:
        Arm(stimulus="a", trial_id=1, start_frame=5, end_frame=4)
    assert (caught.value.code, caught.value.field) == ("out_of_range", "end_frame")


def test_load_layout_options_go_with_their_layout() -> None:
    Load(stimulus="a", layout="row-interleaved", left_rows="odd", swap_eyes=True)
    Load(stimulus="a", layout="frame-sequential", first_eye="right")
    with pytest.raises(
        ValidationError,
        match="load field 'left_rows' = None with layout = 'row-interleaved': expected "
        "one of 'even', 'odd' with layout 'row-interleaved'",
    ) as caught:
        Load(stimulus="a", layout="row-interleaved")
    assert (caught.value.code, caught.value.field) == ("missing_field", "left_rows")
    with pytest.raises(
        ValidationError,
        match="load field 'first_eye' = 'left' with layout = None: expected null unless layout is 'frame-sequential'",
    ) as caught:
        Load(stimulus="a", first_eye="left")
    assert (caught.value.code, caught.value.field) == ("out_of_range", "first_eye")


def test_stimulus_loaded_carries_figures_or_an_error() -> None:
    base: dict[str, Any] = {"seq": 0, "t": 1.0, "stimulus": "a"}
    StimulusLoaded(**base, ok=True, frames=10, fps=50.0, bytes=1000)
    StimulusLoaded(**base, ok=False, error_code=ErrorCode.LOAD_FAILED, error_message="checksum of frame 3")
    with pytest.raises(
        ValidationError, match="stimulus.loaded field 'fps' = None with ok = True: expected a value when ok is true"
    ) as caught:
        StimulusLoaded(**base, ok=True, frames=10, bytes=1000)
    assert caught.value.field == "fps"
    with pytest.raises(ValidationError, match="field 'error_code' = .* with ok = True: expected null when ok is true"):
        StimulusLoaded(**base, ok=True, frames=10, fps=50.0, bytes=1, error_code=ErrorCode.INTERNAL)
    with pytest.raises(ValidationError, match="field 'error_message' = None with ok = False: expected a value when ok"):
        StimulusLoaded(**base, ok=False, error_code=ErrorCode.LOAD_FAILED)


def test_envelopes_check_their_id_and_command() -> None:
    assert Request(id="abc", command=Hello(client="x")).id == "abc"
    with pytest.raises(ValidationError, match="field 'id' = 1.0: expected an integer"):
        Request(id=1.0, command=Hello(client="x"))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="Request.command = 'hello': expected a Command"):
        Request(id=1, command="hello")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="field 'id' = None"):
        OkReply(id=None, result=TimeResult(t=1.0))  # type: ignore[arg-type]
    assert ErrorReply(id=None, error=ErrorInfo(code=ErrorCode.BAD_JSON, message="x")).id is None


def test_error_info_from_any_validation_error_fits_the_reply_limits() -> None:
    nasty = ValidationError("bad\x00value " + "x" * 5000, code="not_a_code", field="k\x01" * 200, allowed="y" * 3000)
    info = ErrorInfo.from_error(nasty)
    assert info.code is ErrorCode.INTERNAL  # an unknown code cannot go on the wire
    assert info.message.startswith("bad\\x00value xxx") and len(info.message) == 4096 and info.message.endswith("...")
    assert info.field.startswith("k\\x01k\\x01") and len(info.field) == 256
    assert len(info.allowed) == 2048
    plain = ErrorInfo.from_error(ValidationError("field 'x' = 2", code="out_of_range", field="x", allowed="[-1, 1]"))
    assert plain == ErrorInfo(code=ErrorCode.OUT_OF_RANGE, message="field 'x' = 2", field="x", allowed="[-1, 1]")


def test_event_fields_are_those_the_issue_asks_for() -> None:
    names = {topic: [info.name for info in fields_of(cls)] for topic, cls in EVENTS.items()}
    assert names["trial.onset"] == [
        "seq",
        "t",
        "trial_id",
        "stimulus",
        "t_receipt",
        "at",
        "target_vsync",
        "t_target",
        "vsync",
        "t_flip",
    ]
    assert names["frame"] == ["seq", "t", "trial_id", "frame", "loop", "position", "vsync", "t_flip"]
    assert names["frame.missed"] == ["seq", "t", "trial_id", "vsync", "t_flip", "missed_refreshes", "frames"]
    assert names["trial.end"] == [
        "seq",
        "t",
        "trial_id",
        "stimulus",
        "frames_shown",
        "missed_refreshes",
        "vsync",
        "t_end",
        "reason",
    ]
    assert names["stimulus.loaded"] == [
        "seq",
        "t",
        "stimulus",
        "ok",
        "frames",
        "fps",
        "bytes",
        "error_code",
        "error_message",
    ]
    assert names["log"] == ["seq", "t", "level", "message"]


def test_arm_result_frames_match_its_range() -> None:
    good: dict[str, Any] = {
        "trial_id": 1,
        "stimulus": "a",
        "start_frame": 2,
        "end_frame": 5,
        "frames": 4,
        "loops": 1,
        "refreshes_per_frame": 2.0,
        "total_refreshes": 8,
        "duration_s": 0.13,
    }
    assert ArmResult(**good).warnings == ()
    with pytest.raises(
        ValidationError,
        match=r"arm result field 'frames' = 3 for frames 2..5: expected "
        r"end_frame - start_frame \+ 1 = 4",
    ) as caught:
        ArmResult(**{**good, "frames": 3})
    assert (caught.value.code, caught.value.field) == ("out_of_range", "frames")
