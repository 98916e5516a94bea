"""The service loop on a paced (wall) clock, with scripted time: when commands act, what is drawn when.

No GL and no sockets: `FakeOutput` charges `draw_s` of scripted time per render and `FakeTransport`
delivers requests at chosen times, so each test places a command at an exact phase of a refresh.

Time here is scripted, never the machine's: a `missed_refreshes == 0` below is what the loop guarantees
for that schedule of draw times, wake-ups and arrivals, not a bet on the machine's load, and the
`no_wall_clock` fixture makes any reading of the real clock by the loop fail the test.
"""

from __future__ import annotations

import types
from collections.abc import Iterator

import pytest

from presenter.core import CoreConfig, PacedClock, PresenterCore
from presenter.service.server import LoopConfig, Service
from presenter.service.transport import Incoming
from protocol import wire as msg
from tests.presenter.service.fakes import FakeOutput, FakeTransport, ScriptedTime, make_resident, served_catalog

T0 = 100.0
HZ = 60.0
PERIOD = 1.0 / HZ


@pytest.fixture(autouse=True)
def no_wall_clock(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The loop's only wall-clock users (the paced clock's defaults, the zmq transport's waits) fail."""

    def refuse(*args: object) -> float:
        raise AssertionError("the loop read the wall clock in a scripted-time test")

    wall = types.SimpleNamespace(monotonic=refuse, sleep=refuse, perf_counter=refuse)
    monkeypatch.setattr("presenter.service.transport.time", wall)
    monkeypatch.setattr("presenter.core.clock.time", wall)
    yield


def vsync_time(k: int) -> float:
    return T0 + k * PERIOD


def make_service(
    draw_s: float = 0.008,
    *,
    speculate: bool = True,
    window: bool = False,
    spin_s: float = LoopConfig().spin_s,
    output: FakeOutput | None = None,
) -> tuple[Service, FakeTransport, FakeOutput]:
    """A service on scripted time, after its first refresh; `output` replaces the `FakeOutput` made here."""
    time = ScriptedTime(T0)
    if output is None:
        output = FakeOutput(keeps_images=not window, copies_standby=window)
    output.time, output.draw_s = time, draw_s
    transport = FakeTransport(time=time)
    clock = PacedClock(HZ, time_fn=time.now, sleep_fn=time.sleep, t0_s=T0, present=output.present)
    core = PresenterCore(CoreConfig(refresh_hz=HZ))
    make_resident(core, "tp", 10, 30.0)
    service = Service(
        core=core, clock=clock, output=output, transport=transport, catalog=served_catalog(("tp", 10, 30.0)),
        event_log=None, rig_name="test", config=LoopConfig(speculate=speculate, spin_s=spin_s),
    )  # fmt: skip
    service.refresh()  # vsync 1
    return service, transport, output


def run_until(service: Service, transport: FakeTransport, kind: type[msg.Event], limit: int = 200) -> msg.Event:
    for _ in range(limit):
        service.refresh()
        found = transport.of(kind)
        if found:
            return found[-1]
    raise AssertionError(f"no {kind.TOPIC} within {limit} refreshes")


def test_a_play_read_3_ms_before_a_vsync_starts_on_it_though_drawing_takes_8_ms() -> None:
    service, transport, output = make_service(draw_s=0.008)
    transport.send(msg.Arm(stimulus="tp", trial_id="a"), request_id=1)
    transport.send(msg.Play(), request_id=2, at=vsync_time(3) - 0.003)
    onset = run_until(service, transport, msg.TrialOnset)
    played = transport.reply_to(2)["result"]
    assert played["t_receipt"] == vsync_time(3) - 0.003
    assert played["target_vsync"] == 3 and played["t_target"] == vsync_time(3)
    assert (onset.vsync, onset.t_flip) == (3, vsync_time(3))
    assert service.late_draws == 0  # the onset had been drawn in the standby image since the arm
    assert output.presented[2] is not None and output.presented[2].overlays.photodiode_white


def test_a_play_read_after_the_switch_point_starts_one_vsync_later() -> None:
    service, transport, _ = make_service(draw_s=0.008)
    transport.send(msg.Arm(stimulus="tp", trial_id="b"), request_id=1)
    transport.send(msg.Play(), request_id=2, at=vsync_time(3) - 0.0005)  # inside the last millisecond
    onset = run_until(service, transport, msg.TrialOnset)
    played = transport.reply_to(2)["result"]
    assert played["t_receipt"] == vsync_time(3) - 0.0005  # read at once: vsync 3's image was final
    assert played["target_vsync"] == 4 and onset.vsync == 4 and onset.t_flip == vsync_time(4)


def test_while_armed_the_last_moments_are_spun_so_late_wakeups_do_not_delay_the_onset() -> None:
    service, transport, _ = make_service(draw_s=0.008)
    transport.oversleep = 0.0025  # every sleep ends 2.5 ms late (spin_s is 3 ms)
    transport.send(msg.Arm(stimulus="tp", trial_id="s"), request_id=1)
    transport.send(msg.Play(), request_id=2, at=vsync_time(3) - 0.002)
    onset = run_until(service, transport, msg.TrialOnset)
    assert transport.reply_to(2)["result"]["target_vsync"] == 3 and onset.vsync == 3
    spun = len(transport.spins)
    run_until(service, transport, msg.TrialEnd)
    assert len(transport.spins) == spun  # playing and idle refreshes sleep


def test_a_play_that_came_while_a_stall_overran_the_vsync_starts_on_the_next_one() -> None:
    service, transport, _ = make_service(draw_s=0.008)
    transport.send(msg.Arm(stimulus="tp", trial_id="o"), request_id=1)
    service.refresh()  # vsync 2: armed, the onset drawn in standby
    transport.spin_overrun = 0.003  # the spin before vsync 3's switch ends 2 ms after vsync 3
    transport.send(msg.Play(), request_id=2, at=vsync_time(3) + 0.0005)  # arrives during the stall
    onset = run_until(service, transport, msg.TrialOnset)
    played = transport.reply_to(2)["result"]
    assert played["t_receipt"] == pytest.approx(vsync_time(3) + 0.002)
    assert played["target_vsync"] == 4 and (onset.vsync, onset.t_flip) == (4, vsync_time(4))
    assert service.late_draws == 0


def test_a_play_read_early_queues_its_onset_at_once_so_a_late_wakeup_costs_nothing() -> None:
    service, transport, _ = make_service(draw_s=0.008, spin_s=0.0)  # no spin to hide the stall
    transport.send(msg.Arm(stimulus="tp", trial_id="p"), request_id=1)
    service.refresh()  # vsync 2: armed, the onset drawn in standby
    transport.send(msg.Play(), request_id=2, at=vsync_time(3) - 0.006)
    transport.oversleep = 0.004  # the play is read at vsync 3 - 2 ms; the next wait ends after vsync 3
    onset = run_until(service, transport, msg.TrialOnset)
    assert transport.reply_to(2)["result"]["target_vsync"] == 3
    assert (onset.vsync, onset.t_flip) == (3, vsync_time(3))


def test_an_arm_is_answered_after_the_swap_once_its_onset_is_drawn_in_standby() -> None:
    # The long standby draw gets a refresh of its own: the arming controller cannot play before the
    # reply, so that refresh needs no choice at the switch and its image is queued right away.
    service, transport, output = make_service(draw_s=0.012)
    transport.send(msg.Arm(stimulus="tp", trial_id="h"), request_id=1)
    service.refresh()  # vsync 2: arm applied, onset drawn into standby, the shown image queued
    assert transport.reply_to(1)["ok"] is True
    assert output.images[1 - output.shown] is not None and output.images[1 - output.shown].left is not None
    assert not transport.spins  # no choice at this switch
    transport.send(msg.Play(), request_id=2, at=vsync_time(3) - 0.003)
    onset = run_until(service, transport, msg.TrialOnset)
    assert (onset.vsync, service.late_draws) == (3, 0)
    assert [f.vsync for f in transport.of(msg.FrameShown)][:1] == [3]


def test_the_arm_refresh_queues_its_image_before_drawing_the_onset_so_a_long_draw_misses_nothing() -> None:
    service, transport, output = make_service(draw_s=0.025)
    v = service.clock.last_vsync
    missed = service.core.status().missed_refreshes  # the first blank image took 25 ms to draw
    transport.send(msg.Arm(stimulus="tp", trial_id="l"), request_id=1)
    service.refresh()  # the blank image is queued, then the onset drawn until past that vsync
    assert service.clock.last_vsync == v + 1 and service.clock.now() > vsync_time(v + 1)
    assert [plan.left.frame for plan in output.standby_drawn if plan.left] == [0]
    service.refresh()  # armed, nothing to draw
    assert service.clock.last_vsync == v + 2 and service.core.status().missed_refreshes == missed


def test_a_queued_frame_flips_on_its_vsync_though_the_thread_wakes_late() -> None:
    # Playing, each frame is final once drawn: the clock holds its vsync while the loop waits for
    # commands, so a wait that ends after the vsync (a descheduled thread) costs no refresh.
    service, transport, _ = make_service(draw_s=0.004)
    transport.send(msg.Arm(stimulus="tp", trial_id="q"), request_id=1)
    transport.send(msg.Play(), request_id=2)
    run_until(service, transport, msg.TrialOnset)
    transport.oversleep = 0.0015  # each wait ends 0.5 ms after the vsync it was meant to precede
    end = run_until(service, transport, msg.TrialEnd)
    assert end.missed_refreshes == 0 and end.frames_shown == 10
    frames = transport.of(msg.FrameShown)
    assert [f.vsync for f in frames] == list(range(frames[0].vsync, frames[0].vsync + 20))


def test_a_backlog_of_requests_is_answered_after_the_image_is_queued_not_before() -> None:
    # A stalled loop finds a pile of requests (a 1 kHz status flood) when it wakes; answering them all
    # before queueing its image would push that image past its vsync.
    service, transport, _ = make_service(draw_s=0.004)
    transport.send(msg.Arm(stimulus="tp", trial_id="b"), request_id=1)
    transport.send(msg.Play(), request_id=2)
    run_until(service, transport, msg.TrialOnset)
    service.refresh()
    transport.reply_s = 0.0005  # each reply costs 0.5 ms: 40 of them take more than a refresh
    for request_id in range(100, 140):
        transport.send(msg.Status(), request_id=request_id)
    end = run_until(service, transport, msg.TrialEnd)
    assert end.missed_refreshes == 0
    answered = [body["id"] for _, body in transport.replies if isinstance(body["id"], int) and body["id"] >= 100]
    assert answered == list(range(100, 140))  # all of them, in order


def test_commands_that_change_the_image_wait_out_the_last_moments_before_a_vsync() -> None:
    service, transport, output = make_service(draw_s=0.008)
    transport.send(msg.Arm(stimulus="tp", trial_id="c"), request_id=1)
    service.refresh()  # vsync 2: armed
    transport.send(msg.Fixation(visible=True), request_id=2, at=vsync_time(3) - 0.003)
    service.refresh()  # vsync 3
    assert [body["id"] for _, body in transport.replies] == [1]  # deferred, not lost
    service.refresh()  # vsync 4
    assert transport.reply_to(2)["result"]["visible"] is True
    assert output.presented[2] is not None and output.presented[2].overlays.fixation is None  # vsync 3
    assert output.presented[3] is not None and output.presented[3].overlays.fixation is not None  # vsync 4


@pytest.mark.parametrize("speculate", [True, False])
def test_a_trials_frames_are_drawn_a_refresh_ahead_so_a_12_ms_draw_misses_nothing(speculate: bool) -> None:
    service, transport, _ = make_service(draw_s=0.012, speculate=speculate)
    transport.send(msg.Arm(stimulus="tp", trial_id="d", loops=2), request_id=1)
    transport.send(msg.Play(), request_id=2)
    end = run_until(service, transport, msg.TrialEnd)
    frames = transport.of(msg.FrameShown)
    assert end.missed_refreshes == 0 and end.frames_shown == 20
    assert [f.frame for f in frames] == [k // 2 % 10 for k in range(40)]  # each frame held 2 refreshes
    assert [f.vsync for f in frames] == list(range(frames[0].vsync, frames[0].vsync + 40))
    assert not transport.of(msg.FrameMissed)


@pytest.mark.parametrize("speculate", [True, False])
def test_held_frames_are_drawn_ahead_in_standby_so_a_25_ms_draw_misses_nothing(speculate: bool) -> None:
    # Each frame is held 2 refreshes: drawn into standby in the refresh before its own, a draw may take
    # up to two refreshes. Without standby images a frame is drawn in its own refresh: 25 ms misses.
    service, transport, output = make_service(draw_s=0.025, speculate=speculate)
    transport.send(msg.Arm(stimulus="tp", trial_id="g"), request_id=1)
    service.refresh()
    service.refresh()  # the arm is answered: the controller plays
    transport.send(msg.Play(), request_id=2, at=service.clock.now() + 0.002)
    end = run_until(service, transport, msg.TrialEnd)
    if speculate:
        frames = transport.of(msg.FrameShown)
        assert end.missed_refreshes == 0 and end.frames_shown == 10
        assert [f.frame for f in frames] == [k // 2 for k in range(20)]
        assert [f.vsync for f in frames] == list(range(frames[0].vsync, frames[0].vsync + 20))
        assert [plan.left.frame for plan in output.standby_drawn if plan.left] == list(range(10))  # onset too
    else:
        assert end.missed_refreshes > 0


def test_a_draw_longer_than_two_refreshes_is_reported_with_the_frames_it_hit() -> None:
    service, transport, output = make_service(draw_s=0.004)
    transport.send(msg.Arm(stimulus="tp", trial_id="e"), request_id=1)
    transport.send(msg.Play(), request_id=2)
    onset = run_until(service, transport, msg.TrialOnset)
    service.refresh()  # onset + 1: frame 0 again; frame 1 is drawn ahead
    service.refresh()  # onset + 2: frame 1, promoted; frame 1 is next too: nothing to draw
    output.draw_s = 0.040  # onset + 3: frame 2 drawn ahead, until past the vsync of onset + 4
    service.refresh()
    output.draw_s = 0.004
    end = run_until(service, transport, msg.TrialEnd)
    missed = transport.of(msg.FrameMissed)
    assert len(missed) == 1 and missed[0].missed_refreshes == 1
    assert missed[0].vsync == onset.vsync + 5 and missed[0].frames == (2,)  # vsync onset + 4 missed
    assert end.missed_refreshes == 1
    warnings = [e.message for e in transport.of(msg.LogEvent) if e.level == "warning"]
    assert any("1 refresh(es) missed" in text and "trial 'e'" in text for text in warnings)


def test_bad_messages_during_playback_are_answered_and_the_trial_plays_on() -> None:
    service, transport, _ = make_service(draw_s=0.004)
    transport.send(msg.Arm(stimulus="tp", trial_id="f"), request_id=1)
    transport.send(msg.Play(), request_id=2)
    run_until(service, transport, msg.TrialOnset)
    t = vsync_time(8)
    transport.send(b"not json {", at=t)
    transport.send(b'{"v":1,"id":7,"cmd":"dance"}', at=t + 0.001)
    transport.send(b'{"v":1,"id":8,"cmd":"status","verbose":true}', at=t + 0.002)
    transport.send(b'{"v":2,"id":9,"cmd":"status"}', at=t + 0.003)
    transport.send(b'{"v":1,"id":10,"cmd":"time","pad":"' + b"x" * 70_000 + b'"}', at=t + 0.004)
    end = run_until(service, transport, msg.TrialEnd)
    errors = {(body["id"], body["error"]["code"]) for _, body in transport.replies if not body["ok"]}
    assert errors == {(None, "bad_json"), (7, "unknown_command"), (8, "unknown_field"), (9, "bad_version"),
                      (None, "oversize")}  # fmt: skip
    assert end.missed_refreshes == 0 and end.frames_shown == 10 and end.reason == "completed"


def test_stop_and_blank_name_the_first_vsync_without_the_trial() -> None:
    service, transport, _ = make_service(draw_s=0.004)
    transport.send(msg.Arm(stimulus="tp", trial_id="g", on_end="hold"), request_id=1)
    transport.send(msg.Play(), request_id=2)
    onset = run_until(service, transport, msg.TrialOnset)
    transport.send(msg.Stop(then="hold"), request_id=3, at=vsync_time(onset.vsync + 2) + 0.004)
    end = run_until(service, transport, msg.TrialEnd)
    stopped = transport.reply_to(3)["result"]
    assert stopped["trial_id"] == "g" and stopped["target_vsync"] == end.vsync == onset.vsync + 4
    assert end.reason == "stopped" and end.frames_shown == 2
    transport.send(msg.Blank(), request_id=4)
    service.refresh()
    assert transport.reply_to(4)["result"]["target_vsync"] == service.core.status().last_vsync


def test_on_a_window_like_output_every_refresh_presents_exactly_what_the_core_planned() -> None:
    service, transport, output = make_service(draw_s=0.003, window=True)  # back buffers lost at each swap
    for trial in range(3):
        transport.send(msg.Arm(stimulus="tp", trial_id=trial, end_frame=1), request_id=10 * trial + 1)
        service.refresh()
        transport.send(msg.Play(), request_id=10 * trial + 2, at=service.clock.next_vsync().t_predicted - 0.003)
        while len(transport.of(msg.TrialEnd)) <= trial:
            service.refresh()
        service.refresh()
    frames = {(e.trial_id, e.vsync): e.frame for e in transport.of(msg.FrameShown)}
    for vsync, image in enumerate(output.presented, start=1):
        shown = {ref.frame for ref in (image.left, image.right) if ref} if image is not None else {"nothing"}
        expected = {frames[key] for key in frames if key[1] == vsync}
        assert shown == expected, (vsync, image)  # trial frames where planned, blank everywhere else
    assert len(transport.of(msg.TrialOnset)) == 3 and service.late_draws == 0


def test_a_flood_of_megabyte_requests_is_read_a_bounded_amount_per_refresh_and_every_one_answered() -> None:
    service, transport, _ = make_service(draw_s=0.004)
    transport.send(msg.Arm(stimulus="tp", trial_id="flood", loops=3), request_id=1)
    transport.send(msg.Play(), request_id=2)
    run_until(service, transport, msg.TrialOnset)
    megabyte = memoryview(b"x" * 1_000_000)  # as the transport hands on a body over the limit: uncopied
    t = service.clock.now()
    for index in range(30):
        transport.send_frames(Incoming(envelope=(b"flooder",), body=megabyte), at=t + index * 1e-5)
        transport.send_frames(Incoming(envelope=(b"flooder",), body=b"", refused="51 frames"), at=t + index * 1e-5)
    transport.send(msg.Status(), request_id=3, at=t + 1e-4, sender=b"task")
    end = run_until(service, transport, msg.TrialEnd)
    budget = service.config.max_bytes_per_refresh
    assert transport.allowed == [budget] * len(transport.allowed)  # every refresh, the same allowance
    assert max(transport.received) <= budget + 1_000_007  # the allowance, plus the one request that spent it
    assert sum(transport.received) >= 30 * 1_000_000
    codes = [body["error"]["code"] for envelope, body in transport.replies if envelope == (b"flooder",)]
    assert codes.count("oversize") == 30 and codes.count("bad_envelope") == 30
    assert transport.reply_to(3)["ok"] and end.missed_refreshes == 0 and end.frames_shown == 30
