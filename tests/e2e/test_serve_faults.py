"""End to end over tcp loopback: faults a served presenter must survive (child process, virtual clock).

Garbage, oversized and unknown messages in the middle of a trial, refused commands, loading while
playing and two controllers at once (neither can start, stop or replace the other's trial without
naming it). Each is answered; none costs the playing trial a refresh.
"""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest
import zmq

from protocol import CommandError, FrameMissed, FrameShown, PresenterClient, StimulusLoaded, TrialEnd, TrialOnset
from tests.e2e.served import ServedPresenter
from tests.presenter.service.catalog_files import write_catalog, write_rig

pytestmark = pytest.mark.slow

WAIT_MS = 10_000  # a handshake bound on replies, never reached when things work


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServedPresenter]:
    folder = tmp_path_factory.mktemp("faults")
    presenter = ServedPresenter.start(
        write_rig(folder), write_catalog(folder / "catalog", broken=False), folder / "logs"
    )
    yield presenter
    presenter.kill()


def ensure_loaded(client: PresenterClient, stimulus_id: str) -> None:
    if client.load(stimulus_id).state == "loading":
        assert client.wait_event(StimulusLoaded, timeout_s=30, match=lambda e: e.stimulus == stimulus_id).ok


def start_long_trial(client: PresenterClient, trial_id: str) -> TrialOnset:
    ensure_loaded(client, "tp30")
    client.arm("tp30", trial_id, loops=100_000)  # plays until stopped
    client.play(trial_id)
    return client.wait_event(TrialOnset, timeout_s=30, match=lambda e: e.trial_id == trial_id)


def stop_and_check(client: PresenterClient, onset: TrialOnset) -> TrialEnd:
    """Stop the trial: every frame it showed was on time, held 2 refreshes, nothing missed."""
    client.stop()
    end = client.wait_event(TrialEnd, timeout_s=30, match=lambda e: e.trial_id == onset.trial_id)
    events = []
    while (event := client.next_event(0)) is not None:
        events.append(event)
    shown = [e for e in events if isinstance(e, FrameShown) and e.trial_id == onset.trial_id]
    assert not [e for e in events if isinstance(e, FrameMissed)]
    assert [e.vsync for e in shown] == list(range(onset.vsync, onset.vsync + len(shown)))
    assert [e.frame for e in shown] == [k // 2 % 10 for k in range(len(shown))]
    assert (end.reason, end.missed_refreshes, end.vsync) == ("stopped", 0, shown[-1].vsync + 1)
    return end


def test_garbage_oversized_and_unknown_messages_mid_trial_are_answered_and_cost_nothing(
    served: ServedPresenter,
) -> None:
    # The socket closes before the context's term(), which waits for every socket, also on a failure.
    with served.connect("prober") as client, zmq.Context() as context, context.socket(zmq.DEALER) as raw:
        onset = start_long_trial(client, "under-fire")
        raw.setsockopt(zmq.LINGER, 0)
        raw.connect(served.commands)
        bad = [
            b"\xff\xfe not utf-8",
            b'{"v":1,"id":"a","cmd":"status"',  # cut short
            b'{"v":1,"id":"b","cmd":"self-destruct"}',
            b'{"v":1,"id":"c","cmd":"fixation","radius":0.9}',
            b'{"v":1,"id":"d","cmd":"play","at":"soon"}',
            b'{"v":1,"id":"e","cmd":"arm","stimulus":"tp30","trial_id":"x","loops":0}',
            b'{"v":1,"id":"f","cmd":"time","id":"f"}',
            b'{"v":1,"id":"g","cmd":"status","pad":"' + b"x" * 70_000 + b'"}',
            b'{"v":1,"id":"h","cmd":"status"}',  # a good one among them
        ]
        for body in bad:
            raw.send(body)
        replies = []
        for _ in bad:
            assert raw.poll(WAIT_MS), f"only {len(replies)} replies"
            replies.append(json.loads(raw.recv()))
        codes = sorted(
            (str(r["id"]), r["ok"], r["error"]["code"] if not r["ok"] else r["result"]["state"]) for r in replies
        )
        assert codes == sorted([
            ("None", False, "bad_json"), ("None", False, "bad_json"), ("b", False, "unknown_command"),
            ("c", False, "out_of_range"), ("d", False, "bad_type"), ("e", False, "out_of_range"),
            ("None", False, "bad_json"), ("None", False, "oversize"), ("h", True, "playing"),
        ])  # fmt: skip
        radius = next(r for r in replies if r["id"] == "c")["error"]
        assert radius["field"] == "radius" and "(0, 0.5]" in radius["allowed"]
        assert client.status().state == "playing"  # still serving, still playing
        stop_and_check(client, onset)


def test_refused_commands_say_why(served: ServedPresenter) -> None:
    with served.connect("refused") as client:
        with pytest.raises(CommandError) as unknown:
            client.load("grasp-42")
        assert unknown.value.code == "unknown_stimulus" and "'grasp-42': not in the catalog" in unknown.value.reason
        client.blank()  # nothing armed from here on
        with pytest.raises(CommandError) as not_armed:
            client.play()
        assert not_armed.value.code == "not_armed" and "arm a loaded stimulus first" in not_armed.value.reason
        with pytest.raises(CommandError) as not_loaded:
            client.arm("tp25", trial_id=1)  # listed, never loaded here
        assert not_loaded.value.code == "not_loaded" and "'tp25' is not loaded" in not_loaded.value.reason


def test_loading_while_playing_finishes_during_the_trial_and_costs_it_nothing(served: ServedPresenter) -> None:
    with served.connect("loader") as client:
        onset = start_long_trial(client, "busy")
        assert client.load("tp60").state == "loading"
        loaded = client.wait_event(StimulusLoaded, timeout_s=30, match=lambda e: e.stimulus == "tp60")
        status = client.status()
        assert loaded.ok and status.state == "playing" and status.trial_id == "busy" and "tp60" in status.loaded
        end = stop_and_check(client, onset)
        assert end.t_end > loaded.t


def test_two_controllers_at_once_each_get_their_replies_and_neither_takes_the_others_trial(
    served: ServedPresenter,
) -> None:
    with served.connect("alice") as alice, served.connect("bob") as bob:
        ensure_loaded(alice, "tp30")
        alice.arm("tp30", "A1", loops=100_000)  # plays until stopped
        with pytest.raises(CommandError) as busy:
            bob.arm("tp30", trial_id="B1")  # would silently replace A1
        assert busy.value.code == "busy" and "trial 'A1' is armed by controller 'alice'" in busy.value.reason
        with pytest.raises(CommandError) as not_owner:
            bob.play()  # would start alice's trial
        assert not_owner.value.code == "not_owner" and "belongs to controller 'alice'" in not_owner.value.reason
        status = bob.status()
        assert (status.state, status.trial_id, status.owner) == ("armed", "A1", "alice")
        alice.play()  # its own trial: no id needed
        onset = alice.wait_event(TrialOnset, timeout_s=30, match=lambda e: e.trial_id == "A1")
        for _ in range(20):  # both count request ids from 1: the ROUTER keeps them apart
            assert bob.status().trial_id == "A1"
            assert alice.time() <= bob.time()
        assert bob.wait_event(TrialOnset, timeout_s=30, match=lambda e: e.trial_id == "A1").vsync == onset.vsync
        with pytest.raises(CommandError) as busy_playing:
            bob.arm("tp30", trial_id="mine")
        assert busy_playing.value.code == "busy" and "trial 'A1' is playing" in busy_playing.value.reason
        for refused in (bob.stop, bob.blank):
            with pytest.raises(CommandError) as caught:
                refused()
            assert caught.value.code == "not_owner" and "trial_id 'A1'" in caught.value.reason
        assert bob.stop(trial_id="A1").trial_id == "A1"  # named: the operator may stop it
        end = alice.wait_event(TrialEnd, timeout_s=30, match=lambda e: e.trial_id == "A1")
        assert end.reason == "stopped" and end.missed_refreshes == 0
        bob.arm("tp30", trial_id="B1", end_frame=0)  # nothing of alice's is armed now
        assert bob.play().trial_id == "B1"
        assert bob.wait_event(TrialEnd, timeout_s=30, match=lambda e: e.trial_id == "B1").reason == "completed"
        assert alice.gaps == () and bob.gaps == ()
