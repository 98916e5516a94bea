"""The preview's key state machine and key scripts (pure), and glfw key codes to key names (no window)."""

from __future__ import annotations

import glfw
import pytest
from hypothesis import given
from hypothesis import strategies as st

from presenter.core import (
    Answer,
    CoreConfig,
    Pacing,
    PresenterCore,
    Received,
    Scheduler,
    StimulusInfo,
    VirtualClock,
    check_rate,
    make_schedule,
)
from presenter.core.events import CoreEvent, FrameMissed
from presenter.core.frame_plan import FramePlan
from presenter.errors import PresenterError
from presenter.gpu.settings import OutputMode
from presenter.output.glfw_windows import char_name, key_name
from presenter.output.keyboard import (
    KEY_ACTIONS,
    KEY_HELP,
    KEY_NAMES,
    PreviewController,
    ScriptStep,
    action_for_key,
    key_help_lines,
    parse_script,
)

MODES: tuple[OutputMode, ...] = ("side-by-side", "anaglyph", "mono-left")


class Preview:
    """The preview's loop without a window: its controller, the core and the scheduler (lockstep) on
    the virtual clock. `refresh(keys)` presses the keys, then makes one refresh; `plans` are its plans."""

    def __init__(self, *, frames: int = 10, fps: float = 25.0, refresh_hz: float = 50.0) -> None:
        self.clock = VirtualClock(refresh_hz)
        self.core = PresenterCore(CoreConfig(refresh_hz=refresh_hz, allow_resample=True))
        self.core.begin_load("clip")
        self.core.finish_load(StimulusInfo(stimulus_id="clip", frame_count=frames, fps=fps))
        self.controller = PreviewController(self.core, stimulus_id="clip", frame_count=frames, mode="anaglyph",
                                            modes=MODES)  # fmt: skip
        self.scheduler = Scheduler(core=self.core, clock=self.clock, port=self, pacing=Pacing(lockstep=True))
        self.plans: list[FramePlan] = []
        self.views = 0

    # the LoopPort: commands from the controller, images that hold whatever is drawn
    supports_standby = True
    keeps_images = True

    def receive(self) -> Received | None:
        command = self.controller.take()
        if command is None:
            return None

        def act() -> Answer:
            self.views += self.controller.act(command, now=self.clock.now(), target=self.scheduler.next_target())
            return Answer(accepted=True, send=lambda: None)

        return Received(command=command, t_received=self.clock.now(), act=act)

    def wait(self, timeout_s: float) -> None:
        raise AssertionError("lockstep never waits")

    spin = wait

    def draw(self, image: object, plan: FramePlan) -> None:
        pass

    def promote(self) -> None:
        pass

    def upload(self, deadline: float | None) -> None:
        pass

    def image_final(self, plan: FramePlan) -> None:
        pass

    def refresh(self, *keys: str) -> FramePlan:
        for key in keys:
            self.controller.press(key)
        plan = self.scheduler.prepare()
        self.controller.planned(plan)
        events: tuple[CoreEvent, ...] = self.scheduler.flipped(self.clock.swap())
        self.controller.flipped(events)
        self.plans.append(plan)
        return plan

    def frames(self, refreshes: int) -> list[int | None]:
        return [self.refresh().left_frame for _ in range(refreshes)]


def test_playing_follows_the_cores_schedule_and_loops_the_clip() -> None:
    preview = Preview()  # 25 fps at 50 Hz: each frame held 2 refreshes
    frames = preview.frames(24)
    assert frames[:6] == [0, 0, 1, 1, 2, 2] and frames[18:22] == [9, 9, 0, 0]  # loops after frame 9
    assert preview.plans[0].onset and preview.plans[0].photodiode and not preview.plans[2].photodiode


def test_a_rate_that_does_not_divide_the_refresh_is_resampled_exactly_as_the_presenter_does() -> None:
    preview = Preview(frames=100, fps=24.0, refresh_hz=60.0)
    rate = check_rate(stimulus_id="clip", fps=24.0, refresh_hz=60.0, allow_resample=True)
    schedule = make_schedule(stimulus_id="clip", rate=rate, frame_count=100)
    expected = [schedule.frame_of(schedule.position_at(r)) for r in range(30)]
    assert preview.frames(30) == expected  # holds 3, 2, 3, 2, ...: the nearest vsync, as the core rounds
    assert [plan.photodiode for plan in preview.plans] == [schedule.photodiode_at(r) for r in range(30)]


def test_exact_ratios_do_not_lose_a_frame_to_rounding() -> None:
    preview = Preview(frames=100, fps=12.0, refresh_hz=60.0)
    frames = preview.frames(16)
    assert [frames[v] for v in (4, 5, 9, 10, 15)] == [0, 1, 1, 2, 3]


def test_space_pauses_on_the_frame_shown_and_plays_on_from_it() -> None:
    preview = Preview()
    assert preview.frames(7)[-1] == 3
    paused = preview.refresh("space")
    assert not preview.controller.playing and preview.controller.paused_at == 3
    assert (paused.content, paused.left_frame, paused.photodiode) == ("hold", 3, False)
    assert preview.frames(20) == [3] * 20
    assert preview.refresh("space").left_frame == 3 and preview.controller.playing
    frames = preview.frames(16)
    assert frames[:3] == [3, 4, 4] and frames[-2:] == [0, 0]  # on to frame 9, then the clip loops from 0
    assert frames[frames.index(0) - 3 : frames.index(0)] == [9, 9, 9]  # the first wrap holds frame 9 once more


def test_a_pause_before_anything_was_shown_holds_the_first_frame() -> None:
    preview = Preview()
    plan = preview.refresh("space")
    assert (plan.left_frame, plan.onset) == (0, True) and preview.controller.paused_at == 0
    assert preview.frames(5) == [0] * 5


def test_arrows_step_one_frame_only_while_paused_and_wrap() -> None:
    preview = Preview()
    preview.refresh("space")
    stepped = preview.refresh("right")
    assert (stepped.left_frame, stepped.onset, stepped.photodiode) == (1, True, True)  # shown as a trial's onset
    assert preview.frames(3) == [1, 1, 1] and preview.plans[-1].content == "hold"  # then held
    assert preview.refresh("left", "left").left_frame == 9  # wraps to the last frame
    assert preview.refresh("right", "right", "left").left_frame == 0
    assert preview.controller.paused_at == 0
    preview.refresh("space")
    preview.frames(4)
    trial = preview.plans[-1].trial_id
    assert preview.refresh("right").trial_id == trial and preview.controller.playing  # ignored while playing


def test_e_swaps_the_eyes_m_cycles_the_modes_f_toggles_fullscreen_and_q_quits() -> None:
    preview = Preview()
    preview.refresh("e")
    assert preview.controller.swap_eyes is True and preview.views == 1
    preview.refresh("e", "m", "m", "m", "f")
    controller = preview.controller
    assert (controller.swap_eyes, controller.mode, controller.fullscreen) == (False, "anaglyph", True)
    preview.refresh("m")
    assert controller.mode == "mono-left" and preview.views == 7
    assert not controller.quit and preview.refresh("q") is not None and controller.quit
    assert preview.frames(3) and controller.playing  # the view keys leave playback alone


def test_keys_map_to_the_documented_actions() -> None:
    assert {key: action_for_key(key) for key in KEY_NAMES} == {
        "space": "play-pause", "left": "step-back", "right": "step-forward", "e": "swap-eyes",
        "m": "next-mode", "f": "fullscreen", "i": "status-line", "h": "keys", "?": "keys", "q": "quit",
        "escape": "quit", "c": "next-corner", "k": "save-corners",
        **dict.fromkeys(("w", "a", "s", "d", "W", "A", "S", "D"), "nudge-corner"),
    }  # fmt: skip
    assert set(KEY_HELP) == set(KEY_ACTIONS.values())  # every action is described


def test_h_shows_the_keys_until_pressed_again_or_another_key_and_i_toggles_the_line() -> None:
    preview = Preview()
    controller = preview.controller
    assert (controller.show_line, controller.show_keys) == (True, False)  # the line is on at start
    preview.refresh("h")
    assert controller.show_keys and controller.outcome("keys") == "keys shown"
    preview.refresh("?")
    assert not controller.show_keys and controller.outcome("keys") == "keys hidden"
    preview.refresh("h")
    preview.refresh("e")  # another key hides them, and acts
    assert not controller.show_keys and controller.swap_eyes
    preview.refresh("i")
    assert not controller.show_line and controller.outcome("status-line") == "status line hidden"
    assert preview.views == 1  # only e changed the view: the text is drawn over it, whatever it shows
    preview.refresh("h", "i")
    assert controller.show_line and not controller.show_keys
    assert preview.frames(3) and controller.playing


def test_outcomes_say_what_a_key_left_the_preview_in() -> None:
    preview = Preview()
    controller = preview.controller
    preview.frames(5)
    preview.refresh("space")
    assert controller.outcome("play-pause") == "paused at frame 2"
    preview.refresh("right")
    assert controller.outcome("step-forward") == "paused at frame 3"
    preview.refresh("space", "m", "f")
    assert controller.outcome("play-pause") == "playing"
    assert controller.outcome("step-back") == "playing (steps only while paused)"
    assert (controller.outcome("next-mode"), controller.outcome("fullscreen")) == ("mode mono-left", "fullscreen")
    assert controller.outcome("swap-eyes") == "eyes as stored" and controller.outcome("quit") == "quitting"


def test_take_names_the_key_of_each_command() -> None:
    core = PresenterCore(CoreConfig(refresh_hz=50.0))
    controller = PreviewController(core, stimulus_id="clip", frame_count=10, mode="anaglyph", modes=MODES)
    controller.press("escape")
    controller.press("?")
    assert (controller.take(), controller.key) == ("start", None)  # the controller's own
    assert (controller.take(), controller.key) == ("quit", "escape")
    assert (controller.take(), controller.key) == ("keys", "?")
    assert controller.take() is None


def test_the_status_says_the_frame_shown_the_view_and_the_cores_missed_refreshes() -> None:
    preview = Preview()
    controller = preview.controller
    preview.frames(5)
    status = controller.status()
    assert (status.stimulus_id, status.frame, status.frame_count, status.playing) == ("clip", 2, 10, True)
    assert (status.mode, status.swap_eyes, status.missed) == ("anaglyph", False, 0)
    missed = FrameMissed(trial_id=0, stimulus_id="clip", vsync=9, t_flip=0.18, missed_vsyncs=(7, 8),
                         frames_hit=(3, 4), positions_hit=(7, 8))  # fmt: skip
    controller.flipped([missed, missed])
    preview.refresh("space", "e")
    assert controller.status().line() == "clip  frame 2/10  paused  mode anaglyph  eyes swapped  missed 4"


def test_the_help_lists_every_key_with_what_it_does() -> None:
    lines = key_help_lines()
    assert lines[0].split(None, 1) == ["space", "play / pause"]
    assert "h or ?       show / hide these keys" in lines and "q or Esc     quit" in lines
    assert len(lines) == len(KEY_HELP)


def test_refusals_name_the_value_and_what_is_allowed() -> None:
    with pytest.raises(
        PresenterError, match=r"preview key 'x': expected one of space, left, right, e, m, f, i, h, \?, q, escape"
    ):
        Preview().controller.press("x")
    core = PresenterCore(CoreConfig(refresh_hz=60.0))
    with pytest.raises(
        PresenterError, match=r"preview mode 'top-bottom': expected one of the modes cycled, side-by-side"
    ):
        PreviewController(core, stimulus_id="clip", frame_count=10, mode="top-bottom", modes=MODES)
    with pytest.raises(PresenterError, match=r"preview frame count 0: expected >= 1"):
        PreviewController(core, stimulus_id="clip", frame_count=0, mode="anaglyph", modes=MODES)


@given(st.lists(st.tuples(st.sampled_from([k for k in KEY_NAMES if k not in ("q", "escape")]), st.integers(0, 5)),
                max_size=30))  # fmt: skip
def test_any_key_sequence_shows_frames_in_range_and_pauses_on_what_was_shown(presses: list[tuple[str, int]]) -> None:
    preview = Preview()
    for key, gap in presses:
        preview.frames(gap)
        before = preview.plans[-1].left_frame if preview.plans else None
        was_playing = preview.controller.playing
        plan = preview.refresh(key)
        assert plan.left_frame is not None and 0 <= plan.left_frame < 10
        paused_at = preview.controller.paused_at
        if key in ("left", "right") and not was_playing and before is not None:
            assert plan.left_frame == paused_at == (before + (1 if key == "right" else -1)) % 10
        elif key == "space" and was_playing:
            assert plan.left_frame == paused_at == (0 if before is None else before)  # the frame on screen
        elif not was_playing and key != "space":
            assert plan.left_frame == before == paused_at  # paused: only the arrows change the frame


def test_script_tokens_become_refreshes() -> None:
    assert parse_script("space, shot ,e,m,tick,resize:400x300,right,shot,i,h,?,q") == (
        ScriptStep(keys=("space",), shot=True),
        ScriptStep(keys=("e", "m")),
        ScriptStep(keys=("right",), resize_px=(400, 300), shot=True),
        ScriptStep(keys=("i", "h", "?", "q")),
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("space,jump", r"preview script token 'jump': expected a key \(space, left, .*\), tick, shot or resize:WxH"),
        ("resize:40", r"preview script token 'resize:40': expected resize:WIDTHxHEIGHT, at least 2x2 pixels"),
        ("resize:1x9", r"resize:WIDTHxHEIGHT, at least 2x2"),
        (" , ", r"preview script ' , ': expected at least one token"),
    ],
)
def test_script_refusals(text: str, message: str) -> None:
    with pytest.raises(PresenterError, match=message):
        parse_script(text)


def test_glfw_key_events_become_key_names() -> None:
    assert key_name(glfw.KEY_E, glfw.PRESS) == "e" and key_name(glfw.KEY_ESCAPE, glfw.PRESS) == "escape"
    assert key_name(glfw.KEY_SPACE, glfw.PRESS) == "space" and key_name(glfw.KEY_RIGHT, glfw.PRESS) == "right"
    assert key_name(glfw.KEY_LEFT, glfw.REPEAT) == "left"  # a held arrow keeps stepping
    assert key_name(glfw.KEY_M, glfw.REPEAT) is None  # a held m does not race through the modes
    assert key_name(glfw.KEY_Q, glfw.RELEASE) is None and key_name(glfw.KEY_X, glfw.PRESS) is None
    assert key_name(glfw.KEY_H, glfw.PRESS) == "h" and key_name(glfw.KEY_I, glfw.PRESS) == "i"
    assert key_name(glfw.KEY_H, glfw.REPEAT) is None and key_name(glfw.KEY_SLASH, glfw.PRESS) is None
    assert char_name(ord("?")) == "?"  # typed with shift on a layout's own key: known by its character
    assert char_name(ord("h")) is None and char_name(0x20AC) is None  # h comes as a key code
    assert (char_name(ord("d")), char_name(ord("D")), char_name(ord("k"))) == ("d", "D", "k")  # shift counts
