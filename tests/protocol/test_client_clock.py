"""The client's pure parts: the best-of-N clock offset and the per-topic seq gap tracker."""

from __future__ import annotations

import random

import pytest

from protocol.client import ClockSync, SeqGap, TimeSample, estimate_offset
from protocol.client.event_queue import SeqTracker
from protocol.errors import ClientError


def test_the_shortest_round_trip_wins_and_its_error_is_bounded() -> None:
    rng = random.Random(7)
    true_offset = 5000.25
    samples = []
    t = 10.0
    for _ in range(50):
        out_s, back_s = rng.uniform(1e-5, 5e-3), rng.uniform(1e-5, 5e-3)  # asymmetric network delays
        samples.append(TimeSample(t_send=t, t_presenter=t + out_s + true_offset, t_receive=t + out_s + back_s))
        t += 1.0
    sync = estimate_offset(samples)
    best = min(samples, key=lambda s: s.round_trip_s)
    assert sync.round_trip_s == best.round_trip_s and sync.offset_s == best.offset_s
    assert sync.samples == 50 and sync.t_local == (best.t_send + best.t_receive) / 2
    assert abs(sync.offset_s - true_offset) <= sync.uncertainty_s
    assert all(abs(s.offset_s - true_offset) <= s.round_trip_s / 2 + 1e-9 for s in samples)


def test_offset_conversions_are_inverse() -> None:
    sync = ClockSync(offset_s=-3.5, round_trip_s=0.002, samples=4, t_local=100.0)
    assert sync.to_presenter(100.0) == 96.5
    assert sync.to_local(96.5) == 100.0
    assert sync.uncertainty_s == 0.001


def test_ties_keep_the_earliest_sample() -> None:
    first = TimeSample(t_send=0.0, t_presenter=11.0, t_receive=2.0)
    second = TimeSample(t_send=5.0, t_presenter=17.0, t_receive=7.0)
    assert estimate_offset([first, second]).offset_s == 10.0


def test_refusals() -> None:
    with pytest.raises(ClientError, match="clock sync from 0 time samples: expected at least 1"):
        estimate_offset([])
    backwards = TimeSample(t_send=2.0, t_presenter=1.0, t_receive=1.0)
    message = "t_receive 1.0 before t_send 2.0: expected a local clock that never goes back"
    with pytest.raises(ClientError, match=message):
        estimate_offset([backwards])


def test_seq_tracker_reports_gaps_and_restarts_per_topic() -> None:
    tracker = SeqTracker()
    assert tracker.observe("log", 7, 1.0) is None  # a late subscriber: the first event sets the baseline
    assert tracker.observe("frame", 0, 1.0) is None  # topics count separately
    assert tracker.observe("log", 8, 1.1) is None
    gap = tracker.observe("log", 11, 1.2)
    assert gap == SeqGap(topic="log", expected=9, received=11, t=1.2)
    assert (gap.missing, gap.restarted) == (2, False)
    assert tracker.observe("log", 12, 1.3) is None  # the run continues from the new value
    restart = tracker.observe("log", 3, 2.0)
    assert restart is not None and (restart.restarted, restart.missing) == (True, 3)
    assert restart.describe() == (
        "event topic 'log': seq went back from 12 to 3 (presenter restarted); 3 event(s) of the new run missed"
    )
    assert tracker.observe("frame", 1, 2.0) is None
    tracker.reset()
    assert tracker.observe("frame", 50, 3.0) is None
