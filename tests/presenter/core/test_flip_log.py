"""The trial log's flips: read back exactly as published, counted as they come, invisible to the GC."""

from __future__ import annotations

import gc

import pytest

from presenter.core import CoreError, FlipLog, FrameFlip, StimulusInfo, TrialEnd, VirtualClock
from tests.presenter.core.driver import make_core, refresh, run_until_end

LOOP = StimulusInfo(stimulus_id="loop", frame_count=3, fps=30.0)  # each frame held 2 refreshes at 60 Hz


def _trial(loops: int, *, slow_swap: int | None = None) -> tuple[list[FrameFlip], TrialEnd]:
    clock = VirtualClock(60.0)
    core = make_core(LOOP)
    refresh(core, clock)
    if slow_swap is not None:
        clock.inject_slow(clock.swaps + slow_swap, 2)  # that swap of the trial misses two vsyncs
    core.arm("loop", trial_id="t", loops=loops)
    core.play("t", t_received=clock.now(), next_vsync=clock.next_vsync())
    steps, end = run_until_end(core, clock)
    return [e for s in steps for e in s.events if isinstance(e, FrameFlip)], end


def test_the_log_reads_back_every_published_flip_in_order() -> None:
    published, end = _trial(loops=2)
    log = end.log.flips
    assert len(log) == len(published) == 12
    assert list(log) == published
    assert log[0] == published[0] and log[-1] == published[-1]
    assert log[2:5] == tuple(published[2:5])
    assert isinstance(log[3].photodiode, bool)
    with pytest.raises(IndexError):
        log[12]


def test_frames_shown_counts_distinct_positions_across_loops() -> None:
    _, end = _trial(loops=2)
    assert end.frames_shown == end.log.frames_shown == 6  # 3 frames x 2 loops, each a position


def test_frames_shown_leaves_out_a_position_that_missed_refreshes_dropped() -> None:
    published, end = _trial(loops=1, slow_swap=1)
    positions = [f.position for f in published]
    assert end.missed_refreshes == 2
    assert positions == [0, 0, 2, 2]  # refresh 1's image lands on refresh 3; refreshes 2-3 (position 1) lost
    assert end.frames_shown == 2


def test_a_sealed_log_takes_no_more_flips() -> None:
    published, end = _trial(loops=1)
    with pytest.raises(CoreError, match="sealed"):
        end.log.flips.append(published[0])


def test_logs_compare_by_content() -> None:
    _, first = _trial(loops=1)
    _, second = _trial(loops=1)
    assert first.log.flips == second.log.flips
    other = FlipLog(trial_id="t", stimulus_id="loop")
    assert other != first.log.flips and len(other) == 0


def test_a_long_trial_adds_no_objects_for_the_garbage_collector_to_walk() -> None:
    """A full collection between trials walks every tracked object: the log must not grow that set."""

    def tracked_after(loops: int) -> int:
        end = _trial(loops=loops)[1]  # the published flips are dropped, as the publisher drops them
        gc.collect()
        count = len(gc.get_objects())
        assert len(end.log.flips) == 6 * loops  # the log is alive while counting
        return count

    short, long = tracked_after(1), tracked_after(500)  # 6 against 3,000 flips
    assert long - short < 50
