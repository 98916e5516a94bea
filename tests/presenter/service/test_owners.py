"""Controllers told apart by their connection: hello names, whose trial it is, what the other may do, and
the allowed keys read again on `rescan` and SIGHUP."""

from __future__ import annotations

from typing import Any

from presenter.core import CoreConfig, PresenterCore, VirtualClock
from presenter.service.errors import ServiceError
from presenter.service.handlers import MAX_NAMES
from presenter.service.server import LoopConfig, Service
from protocol import wire as msg
from tests.presenter.service.fakes import FakeOutput, FakeTransport, make_resident, served_catalog

A, B, C = b"\x00\x80\x00\x00\x01", b"\x00\x80\x00\x00\x02", b"\x00\x80\x00\x00\x03"


def make_service(*, allow_takeover: bool = False) -> tuple[Service, FakeTransport]:
    transport = FakeTransport()
    core = PresenterCore(CoreConfig(refresh_hz=60.0, allow_takeover=allow_takeover))
    make_resident(core, "tp", 4, 30.0)
    service = Service(core=core, clock=VirtualClock(60.0), output=FakeOutput(), transport=transport,
                      catalog=served_catalog(("tp", 4, 30.0)), event_log=None, rig_name="test",
                      config=LoopConfig(lockstep=True))  # fmt: skip
    service.refresh()
    return service, transport


def ask(
    service: Service, transport: FakeTransport, sender: bytes, command: msg.Command, request_id: int
) -> dict[str, Any]:
    transport.send(command, request_id=request_id, sender=sender)
    service.refresh()
    (reply,) = [body for envelope, body in transport.replies if envelope == (sender,) and body["id"] == request_id]
    return reply


def test_the_issues_two_controller_run_neither_replaces_nor_starts_the_others_trial() -> None:
    service, transport = make_service()
    assert ask(service, transport, A, msg.Hello(client="task-a"), 1)["ok"]
    assert ask(service, transport, B, msg.Hello(client="task-b"), 1)["ok"]  # the same request id: another connection
    assert ask(service, transport, A, msg.Arm(stimulus="tp", trial_id="A1"), 2)["ok"]
    busy = ask(service, transport, B, msg.Arm(stimulus="tp", trial_id="B1"), 2)["error"]
    assert busy["code"] == "busy" and "trial 'A1' is armed by controller 'task-a'" in busy["message"]
    assert ask(service, transport, C, msg.Status(), 3)["result"]["owner"] == "task-a"
    refused = ask(service, transport, B, msg.Play(), 3)["error"]
    assert refused["code"] == "not_owner" and "belongs to controller 'task-a'" in refused["message"]
    played = ask(service, transport, A, msg.Play(), 4)["result"]
    assert played["trial_id"] == "A1"
    assert ask(service, transport, B, msg.Stop(), 4)["error"]["code"] == "not_owner"
    assert ask(service, transport, B, msg.Stop(trial_id="A1"), 5)["result"]["trial_id"] == "A1"
    while not transport.of(msg.TrialEnd):
        service.refresh()
    assert [(e.trial_id, e.reason) for e in transport.of(msg.TrialEnd)] == [("A1", "stopped")]
    assert ask(service, transport, B, msg.Status(), 6)["result"]["owner"] is None


def test_an_unnamed_controller_is_shown_by_its_connection_and_a_later_hello_names_it() -> None:
    service, transport = make_service()
    ask(service, transport, C, msg.Arm(stimulus="tp", trial_id=9), 1)
    assert ask(service, transport, A, msg.Status(), 1)["result"]["owner"] == ""
    message = ask(service, transport, A, msg.Blank(), 2)["error"]["message"]
    assert f"a controller that gave no hello name (connection {C.hex()})" in message
    ask(service, transport, C, msg.Hello(client="late"), 2)
    assert ask(service, transport, A, msg.Status(), 3)["result"]["owner"] == "late"
    assert ask(service, transport, A, msg.Blank(trial_id=9), 4)["ok"]
    assert ask(service, transport, A, msg.Status(), 5)["result"]["state"] == "idle"


def test_a_rig_that_allows_takeover_lets_the_other_controller_arm() -> None:
    service, transport = make_service(allow_takeover=True)
    ask(service, transport, A, msg.Arm(stimulus="tp", trial_id="A1"), 1)
    assert ask(service, transport, B, msg.Arm(stimulus="tp", trial_id="B1"), 1)["ok"]
    assert ask(service, transport, A, msg.Play(), 2)["error"]["code"] == "not_owner"  # B1 is B's now


def test_hello_names_are_kept_for_a_bounded_number_of_connections() -> None:
    service, transport = make_service()
    for index in range(MAX_NAMES + 5):
        transport.send(msg.Hello(client=f"c{index}"), request_id=index, sender=index.to_bytes(5, "big"))
    for _ in range(3):
        service.refresh()
    names = service.commands.names
    assert len(names) == MAX_NAMES and next(iter(names.values())) == "c5"


class KeyedTransport(FakeTransport):
    """A transport whose allowed keys can be read again (the CURVE one's `reload_keys`), counting the reads."""

    def __init__(self) -> None:
        super().__init__()
        self.reloads = 0

    def reload_keys(self) -> str | None:
        self.reloads += 1
        if self.reloads == 2:
            raise ServiceError("allowed_keys 'keys': holds no NAME.key file; the keys read before stay")
        return f"allowed_keys 'keys' read again: read {self.reloads}"


def test_rescan_and_sighup_read_the_allowed_keys_again_and_say_so() -> None:
    transport = KeyedTransport()
    service = Service(core=PresenterCore(CoreConfig(refresh_hz=60.0)), clock=VirtualClock(60.0), output=FakeOutput(),
                      transport=transport, catalog=served_catalog(("tp", 4, 30.0)), event_log=None, rig_name="test",
                      config=LoopConfig(lockstep=True))  # fmt: skip
    try:
        service.refresh()
        assert ask(service, transport, A, msg.Rescan(), 1)["ok"] and transport.reloads == 1
        service.request_reload()  # what the SIGHUP handler calls: acted on at the next refresh
        assert transport.reloads == 1
        service.refresh()
        assert transport.reloads == 2
        service.request_reload()
        service.refresh()
        logged = [
            (event.level, event.message) for event in transport.of(msg.LogEvent) if "allowed_keys" in event.message
        ]
        assert logged == [("info", "allowed_keys 'keys' read again: read 1"),
                          ("error", "allowed_keys 'keys': holds no NAME.key file; the keys read before stay"),
                          ("info", "allowed_keys 'keys' read again: read 3")]  # fmt: skip
    finally:
        service.close()
