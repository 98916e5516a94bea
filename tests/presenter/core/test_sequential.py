"""Frame-sequential output's clock: pairs of display refreshes, left eye first, misses counted."""

from __future__ import annotations

from presenter.core import (
    CoreConfig,
    FrameSequentialClock,
    PacedClock,
    PresenterCore,
    StimulusInfo,
    VirtualClock,
    vsyncs_elapsed,
)


def _clock(display: VirtualClock) -> tuple[FrameSequentialClock, list[tuple[str, int]]]:
    """The pair clock over `display`, and what each display swap showed: (eye, display vsync)."""
    shown: list[tuple[str, int]] = []
    eye = ["left"]

    def show(name: str) -> None:
        eye[0] = name

    clock = FrameSequentialClock(display, show_eye=show)  # type: ignore[arg-type]
    original = display.swap

    def swap():  # type: ignore[no-untyped-def]
        flip = original()
        shown.append((eye[0], flip.vsync))
        return flip

    display.swap = swap  # type: ignore[method-assign]
    return clock, shown


def test_each_swap_shows_the_left_eye_then_the_right_on_consecutive_refreshes() -> None:
    display = VirtualClock(120.0)
    clock, shown = _clock(display)
    assert clock.period_s == 2 / 120.0
    flips = [clock.swap() for _ in range(4)]
    assert [f.vsync for f in flips] == [1, 2, 3, 4]
    assert shown == [("left", 1), ("right", 2), ("left", 3), ("right", 4), ("left", 5), ("right", 6),
                     ("left", 7), ("right", 8)]  # fmt: skip
    # a pair's flip time is its left image's; the right one is a display period later
    assert [f.t_flip for f in flips] == [display.vsync_time(v) for v in (1, 3, 5, 7)]
    assert clock.last_right is not None and clock.last_right.t_flip == display.vsync_time(8)


def test_a_late_left_or_right_image_is_a_missed_pair() -> None:
    for late_swap in (2, 3):  # the second pair's left image (display swap 2) or its right one (3)
        display = VirtualClock(120.0)
        clock, shown = _clock(display)
        display.inject_slow(late_swap, 1)
        vsyncs = [clock.swap().vsync for _ in range(4)]
        assert vsyncs[0] == 1
        # the miss shows as a gap of one pair, once; the eyes stay in order (left, right, left, ...)
        gaps = [b - a for a, b in zip(vsyncs, vsyncs[1:], strict=False)]
        assert sorted(gaps) == [1, 1, 2], (late_swap, vsyncs, shown)
        assert [eye for eye, _ in shown] == ["left", "right"] * 4


def test_the_core_counts_the_missed_pair() -> None:
    display = VirtualClock(120.0)
    clock, _ = _clock(display)
    core = PresenterCore(CoreConfig(refresh_hz=1.0 / clock.period_s))
    core.begin_load("s")
    core.finish_load(StimulusInfo(stimulus_id="s", frame_count=6, fps=60.0))
    core.arm("s", trial_id=1)
    core.play(1, t_received=clock.now(), next_vsync=clock.next_vsync())
    display.inject_slow(5, 1)  # the third pair's right image
    frames = []
    for _ in range(7):
        plan = core.plan(clock.next_vsync())
        frames.append(plan.left_frame)
        core.record_flip(clock.swap())
    assert core.status().missed_refreshes == 1
    assert frames[:3] == [0, 1, 2]  # one frame per pair: each eye sees every frame once


def test_next_vsync_after_a_queued_left_image_is_the_next_pair() -> None:
    now = [0.0]
    display = PacedClock(100.0, time_fn=lambda: now[0], sleep_fn=lambda s: now.__setitem__(0, now[0] + s), t0_s=0.0)
    eyes: list[str] = []
    clock = FrameSequentialClock(display, show_eye=eyes.append)
    first = clock.next_vsync()
    clock.queue()
    after = clock.next_vsync()
    assert after.vsync == first.vsync + 1 and after.t_predicted == first.t_predicted + 0.02
    flip = clock.swap()
    assert flip.vsync == first.vsync and flip.t_flip == first.t_predicted
    assert eyes == ["left", "right"]
    assert clock.next_vsync().vsync == first.vsync + 1


def test_a_display_without_vsync_counts_gives_pairs_without_counts() -> None:
    clock = FrameSequentialClock(VirtualClock(120.0, counts=False), show_eye=lambda eye: None)
    flips = [clock.swap() for _ in range(3)]
    assert all(f.vsync is None for f in flips)
    assert vsyncs_elapsed(flips[1].t_flip - flips[0].t_flip, clock.period_s) == 1
