"""The frame schedule: whole holds, the refusal of a bad rate, resampling, ranges and the photodiode."""

from __future__ import annotations

import pytest

from presenter.core import (
    CoreError,
    Flip,
    Schedule,
    VsyncTracker,
    check_rate,
    make_schedule,
    photodiode_white,
    vsyncs_elapsed,
)


def _frames(refreshes: int, schedule: Schedule) -> list[int]:
    return [schedule.frame_of(schedule.position_at(r)) for r in range(refreshes)]


@pytest.mark.parametrize(("fps", "refresh_hz", "hold"), [(30, 60, 2), (60, 60, 1), (25, 100, 4), (50, 50, 1)])
def test_whole_ratio_holds_each_frame_that_many_refreshes(fps: float, refresh_hz: float, hold: int) -> None:
    rate = check_rate(stimulus_id="grasp", fps=fps, refresh_hz=refresh_hz, allow_resample=False)
    assert rate.hold_refreshes == hold and not rate.resampled and rate.warning is None
    schedule = make_schedule(stimulus_id="grasp", rate=rate, frame_count=5)
    assert schedule.total_refreshes == 5 * hold
    assert _frames(schedule.total_refreshes, schedule) == [f for f in range(5) for _ in range(hold)]
    assert schedule.duration_s == pytest.approx(5 / fps)


def test_the_photodiode_is_white_at_the_onset_then_toggles_at_each_change() -> None:
    assert [photodiode_white(k) for k in range(5)] == [True, False, True, False, True]
    with pytest.raises(CoreError, match=r"^photodiode after -1 changes since the onset: expected >= 0$"):
        photodiode_white(-1)


def test_a_non_integer_ratio_is_refused_with_the_figures() -> None:
    with pytest.raises(CoreError) as info:
        check_rate(stimulus_id="grasp", fps=24, refresh_hz=60, allow_resample=False)
    allowed = (
        "a stimulus whose fps divides 60 Hz (e.g. 60, 30, 20, 15 fps), a display whose refresh is a multiple "
        "of the fps, or `allow_resample = true` in the rig file's [display] table"
    )
    assert (
        str(info.value) == f"stimulus 'grasp' at 24 fps on a 60 Hz display: 2.5 refreshes per frame; allowed: {allowed}"
    )
    assert info.value.code == "bad_rate"
    assert (info.value.field, info.value.allowed) == ("[display] allow_resample", allowed)  # the error reply's


def test_faster_than_the_display_is_refused_too() -> None:
    with pytest.raises(CoreError, match=r"at 120 fps on a 60 Hz display: 0\.5 refreshes per frame"):
        check_rate(stimulus_id="fast", fps=120, refresh_hz=60, allow_resample=False)


def test_resampling_shows_each_frame_at_its_nearest_vsync_and_warns() -> None:
    rate = check_rate(stimulus_id="grasp", fps=24, refresh_hz=60, allow_resample=True)
    assert rate.resampled and rate.hold_refreshes is None
    assert rate.warning == (
        "stimulus 'grasp' at 24 fps on a 60 Hz display: 2.5 refreshes per frame; resampled to the "
        "nearest vsync: frames are held 2 or 3 refreshes (uneven)"
    )
    schedule = make_schedule(stimulus_id="grasp", rate=rate, frame_count=4)
    # frame p ideally starts at refresh 2.5 p: 0, 2.5, 5, 7.5 -> vsyncs 0, 3, 5, 8; 4 frames end at 10
    assert [schedule.first_refresh(p) for p in range(5)] == [0, 3, 5, 8, 10]
    assert _frames(schedule.total_refreshes, schedule) == [0, 0, 0, 1, 1, 2, 2, 2, 3, 3]


def test_resampling_faster_than_the_display_drops_frames_and_says_so() -> None:
    rate = check_rate(stimulus_id="fast", fps=90, refresh_hz=60, allow_resample=True)
    assert rate.warning is not None and rate.warning.endswith("some frames are never shown")
    schedule = make_schedule(stimulus_id="fast", rate=rate, frame_count=6)
    frames = _frames(schedule.total_refreshes, schedule)
    assert schedule.total_refreshes == 4  # 6 frames at 90 fps = 1/15 s = 4 refreshes at 60 Hz
    assert len(set(frames)) == len(frames) and frames[0] == 0  # every refresh a new frame
    assert [schedule.photodiode_at(r) for r in range(4)] == [True, False, True, False]


def test_a_ratio_within_tolerance_is_held_whole_and_the_speed_change_is_reported() -> None:
    rate = check_rate(stimulus_id="ntsc", fps=29.97, refresh_hz=60, allow_resample=False)
    assert rate.hold_refreshes == 2
    assert rate.warning is not None
    assert "held 2; it plays at 30 fps (+0.10% speed)" in rate.warning


@pytest.mark.parametrize(("name", "fps", "refresh_hz"), [("fps", 0.0, 60.0), ("refresh_hz", 30.0, float("nan"))])
def test_nonsense_rates_are_refused(name: str, fps: float, refresh_hz: float) -> None:
    with pytest.raises(CoreError, match=rf"stimulus 'x': {name} = .*expected a finite number > 0"):
        check_rate(stimulus_id="x", fps=fps, refresh_hz=refresh_hz, allow_resample=True)


def test_start_end_and_loops_make_the_played_sequence() -> None:
    rate = check_rate(stimulus_id="grasp", fps=30, refresh_hz=60, allow_resample=False)
    schedule = make_schedule(stimulus_id="grasp", rate=rate, frame_count=10, start_frame=3, end_frame=5, loops=2)
    assert schedule.positions == 6 and schedule.total_refreshes == 12
    assert _frames(12, schedule) == [3, 3, 4, 4, 5, 5, 3, 3, 4, 4, 5, 5]
    assert [schedule.loop_of(p) for p in range(6)] == [0, 0, 0, 1, 1, 1]
    # white on the onset, then a toggle at every frame change (loops included)
    assert [schedule.photodiode_at(r) for r in range(12)] == [True, True, False, False] * 3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"start_frame": 10}, r"stimulus 'grasp' \(10 frames\): start_frame = 10; allowed 0\.\.9"),
        ({"start_frame": -1}, r"start_frame = -1; allowed 0\.\.9"),
        ({"start_frame": 5, "end_frame": 4}, r"end_frame = 4 \(inclusive\); allowed start_frame\.\.9 = 5\.\.9"),
        ({"end_frame": 10}, r"end_frame = 10 \(inclusive\); allowed start_frame\.\.9 = 0\.\.9"),
        ({"loops": 0}, r"loops = 0; allowed 1\.\.1000000"),
    ],
)
def test_bad_ranges_are_refused_with_what_is_allowed(kwargs: dict[str, int], message: str) -> None:
    rate = check_rate(stimulus_id="grasp", fps=30, refresh_hz=60, allow_resample=False)
    with pytest.raises(CoreError, match=message) as info:
        make_schedule(stimulus_id="grasp", rate=rate, frame_count=10, **kwargs)
    assert info.value.code == "out_of_range"


def test_vsyncs_elapsed_rounds_flip_intervals_to_whole_periods() -> None:
    period = 1 / 60
    assert [vsyncs_elapsed(k * period, period) for k in (0.2, 1.0, 1.49, 1.51, 3.0)] == [1, 1, 1, 2, 3]


def test_tracker_counts_gaps_and_derives_counts_from_intervals() -> None:
    period = 1 / 60
    tracker = VsyncTracker(period)
    assert tracker.count(Flip(t_flip=1.0, vsync=None)).vsync == 0
    assert tracker.count(Flip(t_flip=1.0 + period, vsync=None)).missed == ()
    gap = tracker.count(Flip(t_flip=1.0 + 4 * period, vsync=None))  # 3 periods: 2 refreshes missed
    assert (gap.vsync, gap.missed) == (4, (2, 3))
    assert tracker.missed_total == 2 and tracker.flips == 3
    with pytest.raises(CoreError, match=r"flip on vsync 4 .* after a flip on vsync 4: vsync counts must increase"):
        tracker.count(Flip(t_flip=2.0, vsync=4))
