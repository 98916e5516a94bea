"""PresenterClient against a fake presenter (ROUTER + XPUB in a thread) over tcp loopback.

No sleeps: the tests wait on handshakes (the fake's request queue, its XPUB subscription reports).
The only wall-clock waits are the client's own timeouts in the timeout tests.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator

import pytest

from protocol.client import PresenterClient
from protocol.errors import ClientError, CommandError, ErrorCode, RequestTimeoutError, ValidationError
from protocol.wire import (
    TOPICS,
    Arm,
    Blank,
    CatalogRescanned,
    CatalogResult,
    Command,
    ErrorInfo,
    ErrorReply,
    Fixation,
    FrameMissed,
    FrameShown,
    Hello,
    ListCatalog,
    ListedStimulus,
    Load,
    LogEvent,
    OkReply,
    Play,
    Request,
    Rescan,
    Shutdown,
    Status,
    StatusResult,
    Stop,
    Time,
    TimeResult,
    TrialEnd,
    Unload,
    encode_reply,
)
from tests.protocol.client_fake import RESULTS, Answer, FakePresenter, canned

TIMEOUT_S = 10.0  # never reached when things work


@pytest.fixture
def fake() -> Iterator[FakePresenter]:
    with FakePresenter() as presenter:
        yield presenter


@pytest.fixture
def client(fake: FakePresenter) -> Iterator[PresenterClient]:
    with PresenterClient(fake.commands, fake.events, timeout_s=TIMEOUT_S) as connected:
        yield connected


def log(seq: int, text: str = "hi") -> LogEvent:
    return LogEvent(seq=seq, t=1.0 + seq, level="info", message=text)


CALLS: list[tuple[Callable[[PresenterClient], object], Command]] = [
    (lambda c: c.hello("task-a"), Hello(client="task-a")),
    (lambda c: c.time(), Time()),
    (lambda c: c.catalog(), ListCatalog()),
    (
        lambda c: c.load("grasp-01", layout="row-interleaved", left_rows="even"),
        Load(stimulus="grasp-01", layout="row-interleaved", left_rows="even"),
    ),
    (lambda c: c.unload("grasp-01"), Unload(stimulus="grasp-01")),
    (
        lambda c: c.arm("grasp-01", 7, start_frame=3, end_frame=9, loops=2, on_end="hold"),
        Arm(stimulus="grasp-01", trial_id=7, start_frame=3, end_frame=9, loops=2, on_end="hold"),
    ),
    (lambda c: c.play(7, at=100.5), Play(trial_id=7, at=100.5)),
    (lambda c: c.stop("hold"), Stop(then="hold")),
    (lambda c: c.blank(), Blank()),
    (lambda c: c.fixation(x=0.25, dimmed=False), Fixation(x=0.25, dimmed=False)),
    (lambda c: c.status(), Status()),
    (lambda c: c.shutdown(), Shutdown()),
]
# What the methods return when the result is not returned whole.
UNWRAPPED: dict[str, object] = {
    "time": 100.25,
    "catalog": RESULTS["catalog"].stimuli,  # type: ignore[attr-defined]
    "shutdown": None,
}


@pytest.mark.parametrize(("call", "sent"), CALLS, ids=[sent.CMD for _, sent in CALLS])
def test_each_command_sends_its_fields_and_returns_the_typed_result(
    fake: FakePresenter, client: PresenterClient, call: Callable[[PresenterClient], object], sent: Command
) -> None:
    returned = call(client)
    received = fake.next_request()
    assert (received.id, received.command) == (1, sent)
    assert returned == UNWRAPPED.get(sent.CMD, RESULTS[sent.CMD])


def test_request_ids_increase_and_generic_request_returns_the_result(
    fake: FakePresenter, client: PresenterClient
) -> None:
    assert client.request(Status()) == RESULTS["status"]
    assert client.request(Time()) == RESULTS["time"]
    assert [fake.next_request().id, fake.next_request().id] == [1, 2]


def test_a_refusal_raises_command_error_with_code_field_and_allowed() -> None:
    info = ErrorInfo(
        code=ErrorCode.NOT_LOADED,
        message="stimulus 'x' is not loaded",
        field="stimulus",
        allowed="a loaded stimulus: grasp-01",
    )
    with FakePresenter(lambda request: info) as fake, PresenterClient(fake.commands, None, timeout_s=TIMEOUT_S) as c:
        with pytest.raises(CommandError) as caught:
            c.arm("x", trial_id="t1")
    error = caught.value
    assert (error.code, error.field, error.allowed, error.cmd, error.request_id) == (
        "not_loaded",
        "stimulus",
        "a loaded stimulus: grasp-01",
        "arm",
        1,
    )
    assert error.reason == "stimulus 'x' is not loaded"
    assert f"presenter at {fake.commands} refused 'arm' (request id 1): stimulus 'x' is not loaded" == str(error)


def test_an_error_reply_without_id_answers_the_request_in_flight() -> None:
    anonymous = encode_reply(ErrorReply(id=None, error=ErrorInfo(code=ErrorCode.BAD_JSON, message="not JSON")))
    with FakePresenter(lambda request: [anonymous]) as fake, PresenterClient(fake.commands, None) as c:
        with pytest.raises(CommandError, match="refused 'status' .*: not JSON") as caught:
            c.status()
    assert caught.value.code == "bad_json"


def test_stale_replies_with_other_ids_are_discarded(fake: FakePresenter) -> None:
    def stale_first(request: Request) -> Answer:
        wrong_type = encode_reply(OkReply(id=int(request.id) + 40, result=TimeResult(t=1.0)))  # not a StatusResult
        return [
            encode_reply(OkReply(id=int(request.id) - 1, result=RESULTS["status"])),
            wrong_type,
            encode_reply(OkReply(id=request.id, result=RESULTS["status"])),
        ]

    fake.handler = stale_first
    with PresenterClient(fake.commands, None, timeout_s=TIMEOUT_S) as c:
        assert c.status() == RESULTS["status"]
        fake.handler = canned
        assert c.time() == RESULTS["time"].t  # type: ignore[attr-defined]


def test_an_invalid_reply_to_the_request_in_flight_raises_client_error() -> None:
    bad = b'{"v":1,"id":1,"ok":true,"result":{"t":-5}}'
    with FakePresenter(lambda request: [bad]) as fake, PresenterClient(fake.commands, None) as c:
        with pytest.raises(ClientError, match=r"invalid reply to 'time' \(request id 1\) from tcp://.*'result.t' = -5"):
            c.time()


def test_arguments_are_validated_before_anything_is_sent(fake: FakePresenter, client: PresenterClient) -> None:
    with pytest.raises(ValidationError, match=r"field 'loops' = 0: expected an integer in \[1, 1000000\]"):
        client.arm("grasp-01", trial_id=1, loops=0)
    with pytest.raises(ValidationError, match="field 'x' = 1.5"):
        client.fixation(x=1.5)
    with pytest.raises(ClientError, match=r"request 'time' timeout_s = -1: expected a finite number > 0 \(seconds\)"):
        client.request(Time(), timeout_s=-1)
    with pytest.raises(ClientError, match="wait_event timeout_s = inf"):
        client.wait_event(TrialEnd, timeout_s=float("inf"))
    client.status()
    assert fake.next_request().command == Status()  # the refused calls never reached the presenter


def test_timeout_names_endpoint_and_command_then_reconnects_to_a_restarted_presenter() -> None:
    got_play = threading.Event()

    def swallow_play(request: Request) -> Answer:
        if request.command.CMD == "play":
            got_play.set()
            return None
        return canned(request)

    first = FakePresenter(swallow_play).__enter__()
    endpoints = (first.commands, first.events)
    restarted: list[FakePresenter] = []

    def restart_while_client_waits() -> None:
        got_play.wait(TIMEOUT_S)
        first.stop()
        restarted.append(FakePresenter(commands=endpoints[0], events=endpoints[1]).__enter__())

    helper = threading.Thread(target=restart_while_client_waits)
    with PresenterClient(*endpoints, timeout_s=1.0) as c:
        first.wait_subscribed(TOPICS)
        first.publish(log(0), log(1))
        assert [c.next_event(TIMEOUT_S), c.next_event(TIMEOUT_S)] == [log(0), log(1)]
        helper.start()
        with pytest.raises(RequestTimeoutError) as caught:
            c.play(trial_id=3)
        helper.join(TIMEOUT_S)
        assert got_play.is_set()
        assert str(caught.value) == (
            f"no reply from the presenter at {endpoints[0]} to 'play' (request id 1) within 1 s; "
            "the command connection was reset and the next request will try again"
        )
        second = restarted[0]
        try:
            assert c.request(Status(), timeout_s=TIMEOUT_S) == RESULTS["status"]
            assert second.next_request().id == 2
            # The SUB reconnects by itself; libzmq resends its subscriptions once the socket is used.
            deadline = time.monotonic() + TIMEOUT_S
            while not second.subscribed(TOPICS) and time.monotonic() < deadline:
                assert c.next_event(0.01) is None
            second.wait_subscribed(TOPICS, timeout_s=0)
            second.publish(log(0, "new run"))
            assert c.next_event(TIMEOUT_S) == log(0, "new run")
        finally:
            second.stop()
    gap = c.gaps[-1]
    assert (gap.topic, gap.restarted, gap.missing) == ("log", True, 0)


def test_gaps_are_reported_per_topic_and_never_hidden(fake: FakePresenter, client: PresenterClient) -> None:
    fake.wait_subscribed(TOPICS)
    frame = FrameShown(seq=0, t=2.0, trial_id=1, frame=0, loop=0, position=0, vsync=10, t_flip=2.0)
    fake.publish(log(0), log(1), frame, log(2), log(5), log(6))
    received = [client.next_event(TIMEOUT_S) for _ in range(6)]
    assert received == [log(0), log(1), frame, log(2), log(5), log(6)]  # the late events still come through
    assert len(client.gaps) == 1
    gap = client.gaps[0]
    assert (gap.topic, gap.expected, gap.received, gap.missing, gap.restarted, gap.t) == ("log", 3, 5, 2, False, 6.0)
    assert gap.describe() == "event topic 'log': 2 event(s) missed (seq 3 to 4 never arrived)"


def test_catalog_reads_every_page_of_a_big_catalog() -> None:
    entries = tuple(ListedStimulus(stimulus=f"s{i:04}", frames=10, fps=50.0, loaded=False) for i in range(7))

    def pages(request: Request) -> CatalogResult:
        assert isinstance(request.command, ListCatalog)
        start = request.command.start
        end = min(start + 3, len(entries))
        return CatalogResult(stimuli=entries[start:end], total=len(entries), next=end if end < len(entries) else None)

    with FakePresenter(pages) as fake, PresenterClient(fake.commands, fake.events, timeout_s=TIMEOUT_S) as c:
        assert c.catalog() == entries
        assert [fake.next_request().command for _ in range(3)] == [
            ListCatalog(start=0),
            ListCatalog(start=3),
            ListCatalog(start=6),
        ]


def test_rescan_returns_the_event_that_says_what_changed(fake: FakePresenter, client: PresenterClient) -> None:
    fake.wait_subscribed(TOPICS)
    done = CatalogRescanned(seq=0, t=3.0, ok=True, stimuli=2, added=("grasp-02",), removed=("old",))
    fake.publish(log(0), done)
    assert client.rescan(timeout_s=TIMEOUT_S) == done
    assert fake.next_request().command == Rescan()
    assert list(client.iter_events(timeout_s=0)) == [log(0)]


def test_wait_event_keeps_other_events_for_next_event(fake: FakePresenter, client: PresenterClient) -> None:
    fake.wait_subscribed(TOPICS)
    end = TrialEnd(
        seq=0,
        t=5.0,
        trial_id=1,
        stimulus="grasp-01",
        frames_shown=500,
        missed_refreshes=0,
        vsync=300,
        t_end=5.0,
        reason="completed",
    )
    other_end = TrialEnd(
        seq=1,
        t=6.0,
        trial_id=2,
        stimulus="grasp-01",
        frames_shown=10,
        missed_refreshes=1,
        vsync=360,
        t_end=6.0,
        reason="stopped",
    )
    fake.publish(log(0), end, log(1), other_end)
    assert client.wait_event(TrialEnd, match=lambda e: e.trial_id == 2, timeout_s=TIMEOUT_S) == other_end
    assert client.wait_event(TrialEnd, timeout_s=TIMEOUT_S) == end  # found among the kept events
    assert list(client.iter_events(timeout_s=0)) == [log(0), log(1)]


def test_wait_event_times_out_with_a_clear_error(fake: FakePresenter, client: PresenterClient) -> None:
    fake.wait_subscribed(TOPICS)
    fake.publish(log(0))
    with pytest.raises(
        RequestTimeoutError,
        match=f"no 'trial.end' event matching the condition from the presenter at {fake.events} within 0.2 s",
    ):
        client.wait_event(TrialEnd, match=lambda e: e.trial_id == 9, timeout_s=0.2)
    assert client.next_event(0) == log(0)


def test_topics_choose_events_exactly_despite_prefix_matching(fake: FakePresenter) -> None:
    missed = FrameMissed(seq=0, t=3.0, trial_id=1, vsync=12, t_flip=3.0, missed_refreshes=1, frames=(4,))
    frame = FrameShown(seq=0, t=3.1, trial_id=1, frame=5, loop=0, position=5, vsync=13, t_flip=3.1)
    with PresenterClient(fake.commands, fake.events, topics=["frame"]) as c:
        fake.wait_subscribed(["frame"])
        fake.publish(missed, log(0), frame)
        assert c.next_event(TIMEOUT_S) == frame  # frame.missed came by prefix and was dropped, log never came
        not_subscribed = r"cannot wait for 'trial.end' events: not subscribed \(topics \['frame'\]\)"
        with pytest.raises(ClientError, match=not_subscribed):
            c.wait_event(TrialEnd)


def test_an_invalid_event_raises_client_error(fake: FakePresenter, client: PresenterClient) -> None:
    fake.wait_subscribed(TOPICS)
    fake.publish_raw(b"log", b'{"v":1,"seq":0,"t":1.0,"level":"loud","message":"x"}')
    with pytest.raises(ClientError, match=r"invalid event from tcp://.*field 'level' = 'loud'"):
        client.next_event(TIMEOUT_S)
    fake.publish_raw(b"log")
    with pytest.raises(ClientError, match="with 1 frames: expected 2"):
        client.next_event(TIMEOUT_S)


def test_sync_time_bounds_the_offset_by_half_the_best_round_trip() -> None:
    offset = 1000.0

    def presenter_clock(request: Request) -> Answer:
        if isinstance(request.command, Time):
            return TimeResult(t=time.monotonic() + offset)
        return canned(request)

    with FakePresenter(presenter_clock) as fake, PresenterClient(fake.commands, None) as c:
        with pytest.raises(ClientError, match=r"to_local\(\) needs a clock offset: call sync_time\(\) first"):
            c.to_local(5.0)
        sync = c.sync_time(n=8)
    assert sync.samples == 8
    assert sync.round_trip_s >= 0
    assert abs(sync.offset_s - offset) <= sync.uncertainty_s + 1e-9
    assert c.clock_sync == sync
    assert c.to_presenter(c.to_local(1234.5)) == pytest.approx(1234.5)
    assert c.to_local(2000.0) == pytest.approx(2000.0 - sync.offset_s)
    with pytest.raises(ClientError, match="sync_time n = 0: expected an integer >= 1"):
        c.sync_time(0)


def test_constructor_and_use_refusals() -> None:
    with pytest.raises(ClientError, match=r"timeout_s = 0: expected a finite number > 0 \(seconds\)"):
        PresenterClient(timeout_s=0)
    with pytest.raises(ClientError, match=r"topics \['frames'\]: expected some of trial.onset, frame"):
        PresenterClient(topics=["frames"])
    with pytest.raises(ClientError, match="cannot connect to the presenter's commands endpoint 'nonsense'"):
        PresenterClient("nonsense").connect()
    idle = PresenterClient()
    with pytest.raises(ClientError, match="cannot send 'status': the client is not connected"):
        idle.status()
    with pytest.raises(ClientError, match="no event socket"):
        idle.next_event(0)
    idle.close()  # closing a client that never connected is harmless


def test_commands_only_client_has_no_events(fake: FakePresenter) -> None:
    with PresenterClient(fake.commands, None) as c:
        assert c.topics == frozenset()
        assert isinstance(c.status(), StatusResult)
        with pytest.raises(ClientError, match="events=None"):
            c.next_event(0)
