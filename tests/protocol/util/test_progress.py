"""`protocol.util.progress.Progress`: what it writes on a terminal and elsewhere, driven by a virtual clock."""

from __future__ import annotations

import io

import pytest

from protocol.util.progress import Progress, format_seconds


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def run(progress: Progress, clock: Clock, steps: int, dt: float) -> None:
    for _ in range(steps):
        clock.now += dt
        progress.update()


def test_lines_every_interval_when_not_a_terminal() -> None:
    clock, out = Clock(), io.StringIO()  # steps of 1/8 s: exact in binary, so the due times are too
    progress = Progress(64, "verify grasp", stream=out, clock=clock, tty=False, interval_s=4.0)
    run(progress, clock, 31, 0.125)  # 3.875 s: nothing due yet
    assert out.getvalue() == ""
    run(progress, clock, 1, 0.125)  # 4 s, 32 frames at 8 frames/s
    assert out.getvalue() == "verify grasp: 32/64 frames (50%), 8.0 frames/s, 4 s left\n"
    run(progress, clock, 31, 0.125)  # the next line is due at 8 s
    assert out.getvalue().count("\n") == 1
    run(progress, clock, 1, 0.125)
    progress.close()
    lines = out.getvalue().splitlines()
    assert lines[1:] == ["verify grasp: 64/64 frames (100%), 8.0 frames/s, done in 8 s"] * 2
    progress.close()  # idempotent
    assert len(out.getvalue().splitlines()) == 3


def test_a_note_says_what_is_being_worked_on_until_the_end() -> None:
    clock, out = Clock(), io.StringIO()
    progress = Progress(4, "batch", unit="variants", stream=out, clock=clock, tty=False, interval_s=1.0)
    clock.now += 2.0
    progress.update(1, note="rendering grasp-x2-red")
    clock.now += 2.0
    progress.update(0)  # a redraw only: the count and the note stay
    clock.now += 2.0
    progress.update(3, note="")
    progress.close()
    assert out.getvalue().splitlines() == [
        "batch: 1/4 variants (25%), 0.5 variants/s, 6 s left, rendering grasp-x2-red",
        "batch: 1/4 variants (25%), 0.2 variants/s, 12 s left, rendering grasp-x2-red",
        "batch: 4/4 variants (100%), 0.7 variants/s, done in 6 s",
        "batch: 4/4 variants (100%), 0.7 variants/s, done in 6 s",
    ]


def test_redraws_in_place_on_a_terminal_and_ends_the_line() -> None:
    clock, out = Clock(), io.StringIO()
    with Progress(1000, "render", unit="pairs", stream=out, clock=clock, tty=True, redraw_s=0.5) as progress:
        run(progress, clock, 4, 0.125)
        run(progress, clock, 996, 1 / 1024)
    text = out.getvalue()
    assert "\n" not in text[:-1] and text.endswith("\n")
    draws = text[:-1].split("\r")[1:]
    assert draws[0] == "render: 4/1000 pairs (0%), 8.0 pairs/s, 2 min 05 s left"  # 996 / 8 = 124.5 s
    rate = 1000 / (0.5 + 996 / 1024)
    assert draws[-1].rstrip() == f"render: 1000/1000 pairs (100%), {rate:.1f} pairs/s, done in 2 s"
    assert len(draws) > 2 and len(draws[-1]) >= len(draws[0])  # padded: no end of a longer line is left


def test_quick_work_shows_nothing() -> None:
    out = io.StringIO()
    clock = Clock()
    with Progress(3, "tiny", stream=out, clock=clock, tty=True) as progress:
        run(progress, clock, 3, 0.01)
    assert out.getvalue() == ""


def test_unknown_total_shows_count_and_rate_only() -> None:
    clock, out = Clock(), io.StringIO()
    progress = Progress(None, "decode", stream=out, clock=clock, tty=False, interval_s=1.0)
    run(progress, clock, 16, 0.0625)
    assert out.getvalue() == "decode: 16 frames, 16.0 frames/s\n"
    progress.close()
    assert out.getvalue().splitlines()[-1] == "decode: 16 frames, 16.0 frames/s, done in 1 s"


def test_asks_the_stream_whether_it_is_a_terminal() -> None:
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    clock, out = Clock(), Terminal()
    progress = Progress(10, "x", stream=out, clock=clock, redraw_s=0.1)
    run(progress, clock, 2, 0.125)
    assert out.getvalue().startswith("\rx: 1/10 frames")


def test_refuses_a_negative_total() -> None:
    with pytest.raises(ValueError, match="total = -1"):
        Progress(-1, "x", stream=io.StringIO())


@pytest.mark.parametrize(("seconds", "text"), [(0.2, "1 s"), (59, "59 s"), (125, "2 min 05 s"), (3780, "1 h 03 min")])
def test_format_seconds(seconds: float, text: str) -> None:
    assert format_seconds(seconds) == text


def test_work_that_ends_in_an_error_or_a_stop_does_not_say_done() -> None:
    clock, out = Clock(), io.StringIO()
    with pytest.raises(KeyError), Progress(64, "render grasp", stream=out, clock=clock, tty=False, interval_s=1.0) as p:
        run(p, clock, 16, 0.125)
        raise KeyError("stopped")
    assert out.getvalue().splitlines()[-1] == "render grasp: 16/64 frames (25%), 8.0 frames/s, ended after 2 s"
