"""The preview's key state machine and key scripts (pure), and glfw key codes to key names (no window)."""

from __future__ import annotations

import glfw
import pytest
from hypothesis import given
from hypothesis import strategies as st

from presenter.errors import PresenterError
from presenter.gpu.settings import OutputMode
from presenter.output.glfw_windows import key_name
from presenter.output.keys import KEY_NAMES, PreviewState, ScriptStep, action_for_key, parse_script

MODES: tuple[OutputMode, ...] = ("side-by-side", "anaglyph", "mono-left")


def state(**changes: object) -> PreviewState:
    base: dict[str, object] = {"frame_count": 10, "frames_per_vsync": 25 / 50, "modes": MODES, "mode": "anaglyph"}
    return PreviewState(**{**base, **changes})  # type: ignore[arg-type]


def test_playing_follows_the_vsyncs_and_loops() -> None:
    playing = PreviewState.start(frame_count=10, frames_per_vsync=25 / 50, mode="anaglyph", vsync=100, modes=MODES)
    assert [playing.frame_at(v) for v in range(100, 106)] == [0, 0, 1, 1, 2, 2]  # 25 fps at 50 Hz: held 2
    assert playing.frame_at(119) == 9 and playing.frame_at(120) == 0  # loops after frame 9
    assert playing.frame_at(90) == 0  # before the anchor: the anchor frame


def test_exact_ratios_do_not_lose_a_frame_to_rounding() -> None:
    playing = PreviewState.start(frame_count=100, frames_per_vsync=12 / 60, mode="anaglyph", modes=MODES)
    assert [playing.frame_at(v) for v in (4, 5, 9, 10, 15)] == [0, 1, 1, 2, 3]


def test_space_pauses_on_the_frame_shown_and_resumes_from_it() -> None:
    playing = state(anchor_vsync=0)
    paused = playing.on_key("space", vsync=7)  # frame 3 is on screen at vsync 7
    assert not paused.playing and paused.frame_at(7) == 3 and paused.frame_at(500) == 3
    resumed = paused.on_key("space", vsync=40)
    assert resumed.playing and [resumed.frame_at(v) for v in (40, 41, 42)] == [3, 3, 4]


def test_arrows_step_one_frame_only_while_paused_and_wrap() -> None:
    paused = state(playing=False, anchor_frame=0)
    assert paused.on_key("right", vsync=0).frame_at(0) == 1
    assert paused.on_key("left", vsync=0).frame_at(0) == 9  # wraps to the last frame
    assert paused.on_key("right", vsync=0).on_key("right", vsync=1).on_key("left", vsync=2).frame_at(3) == 1
    playing = state()
    assert playing.on_key("right", vsync=5) == playing and playing.on_key("left", vsync=5) == playing


def test_e_swaps_the_eyes_and_m_cycles_the_modes() -> None:
    s = state()
    assert s.on_key("e", vsync=0).swap_eyes is True
    assert s.on_key("e", vsync=0).on_key("e", vsync=0).swap_eyes is False
    modes = [s.mode]
    for _ in range(3):
        s = s.on_key("m", vsync=0)
        modes.append(s.mode)
    assert modes == ["anaglyph", "mono-left", "side-by-side", "anaglyph"]


def test_f_toggles_fullscreen_and_q_or_escape_quit() -> None:
    s = state()
    assert s.on_key("f", vsync=0).fullscreen and not s.on_key("f", vsync=0).on_key("f", vsync=0).fullscreen
    assert s.on_key("q", vsync=0).quit and s.on_key("escape", vsync=0).quit and not s.quit


def test_keys_map_to_the_documented_actions() -> None:
    assert {key: action_for_key(key) for key in KEY_NAMES} == {
        "space": "play-pause", "left": "step-back", "right": "step-forward", "e": "swap-eyes",
        "m": "next-mode", "f": "fullscreen", "q": "quit", "escape": "quit",
    }  # fmt: skip


def test_refusals_name_the_value_and_what_is_allowed() -> None:
    with pytest.raises(PresenterError, match=r"preview key 'x': expected one of space, left, right, e, m, f, q, escape"):
        state().on_key("x", vsync=0)
    with pytest.raises(PresenterError, match=r"preview mode 'top-bottom': expected one of the modes cycled, side-by-side"):
        state(mode="top-bottom")
    with pytest.raises(PresenterError, match=r"preview frame 10: expected 0..9"):
        state(anchor_frame=10)
    with pytest.raises(PresenterError, match=r"preview frame count 0: expected >= 1"):
        state(frame_count=0)
    with pytest.raises(PresenterError, match=r"preview frames per vsync 0: expected a number > 0"):
        state(frames_per_vsync=0)


@given(st.lists(st.tuples(st.sampled_from(KEY_NAMES), st.integers(0, 5)), max_size=30))
def test_any_key_sequence_keeps_the_frame_in_range_and_time_forward(presses: list[tuple[str, int]]) -> None:
    s, vsync = state(), 0
    for key, gap in presses:
        vsync += gap
        before = s.frame_at(vsync)
        s = s.on_key(key, vsync=vsync)
        assert 0 <= s.frame_at(vsync) < s.frame_count
        if key in ("left", "right") and not s.playing:
            assert s.frame_at(vsync) == (before + (1 if key == "right" else -1)) % s.frame_count
        else:
            assert s.frame_at(vsync) == before  # only the arrows, while paused, change the frame shown now


def test_script_tokens_become_refreshes() -> None:
    assert parse_script("space, shot ,e,m,tick,resize:400x300,right,shot,q") == (
        ScriptStep(keys=("space",), shot=True),
        ScriptStep(keys=("e", "m")),
        ScriptStep(keys=("right",), resize_px=(400, 300), shot=True),
        ScriptStep(keys=("q",)),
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
