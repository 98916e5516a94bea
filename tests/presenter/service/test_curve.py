"""CURVE on the presenter's sockets: when it is on, the keys it needs, and who gets in (tcp loopback).

Who gets in is read from ZeroMQ's socket monitor (handshake succeeded / failed), never from a timeout.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
from collections.abc import Iterator
from pathlib import Path

import pytest
import zmq
import zmq.auth
from zmq.utils.monitor import recv_monitor_message

from presenter.rig import load_rig
from presenter.service.curve import CurveServer, fingerprint, is_loopback, server_keys
from presenter.service.errors import ServiceError
from presenter.service.transport import ZmqTransport
from protocol.client import ClientKeys
from protocol.errors import ClientError, ErrorCode
from tests.presenter.service.catalog_files import write_rig

WAIT_MS = 10_000  # a handshake bound, never reached when things work
OUTCOMES = {zmq.EVENT_HANDSHAKE_SUCCEEDED: "in", zmq.EVENT_HANDSHAKE_FAILED_AUTH: "refused",
            zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL: "refused", zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL: "refused"}  # fmt: skip


@dataclasses.dataclass
class Keys:
    folder: Path
    presenter: Path  # the presenter's .key_secret
    allowed: Path  # the allowed controllers' folder
    task: Path  # an allowed controller's .key_secret
    stranger: Path  # a controller whose key is not allowed


@pytest.fixture
def keys(tmp_path: Path) -> Keys:
    zmq.auth.create_certificates(tmp_path, "presenter")
    (tmp_path / "controllers").mkdir()
    zmq.auth.create_certificates(tmp_path / "controllers", "task")
    (tmp_path / "strangers").mkdir()
    zmq.auth.create_certificates(tmp_path / "strangers", "stranger")
    return Keys(folder=tmp_path, presenter=tmp_path / "presenter.key_secret", allowed=tmp_path / "controllers",
                task=tmp_path / "controllers" / "task.key_secret",
                stranger=tmp_path / "strangers" / "stranger.key_secret")  # fmt: skip


def rig_with(tmp_path: Path, network: str) -> object:
    return load_rig(write_rig(tmp_path, "[network]\n" + network))


@pytest.mark.parametrize(("endpoint", "loopback"), [
    ("tcp://127.0.0.1:5555", True), ("tcp://127.0.0.1:*", True), ("tcp://localhost:5555", True),
    ("tcp://[::1]:5555", True), ("ipc:///tmp/p", True), ("inproc://p", True),
    ("tcp://0.0.0.0:5555", False), ("tcp://*:5555", False), ("tcp://eth0:5555", False), ("tcp://10.0.0.2:5555", False),
])  # fmt: skip
def test_only_loopback_ipc_and_inproc_count_as_this_machine(endpoint: str, loopback: bool) -> None:
    assert is_loopback(endpoint) is loopback


def test_curve_is_on_beyond_loopback_and_needs_the_keys_the_rig_names(tmp_path: Path, keys: Keys) -> None:
    plain = rig_with(tmp_path, "")
    assert server_keys(plain, commands="tcp://127.0.0.1:5555", events="tcp://127.0.0.1:5556") is None  # type: ignore[arg-type]
    with pytest.raises(ServiceError) as missing:
        server_keys(plain, commands="tcp://0.0.0.0:5555", events="tcp://127.0.0.1:5556")  # type: ignore[arg-type]
    message = str(missing.value)
    assert "[network] secret_key: missing; curve = 'auto' and tcp://0.0.0.0:5555 is not loopback" in message
    assert "presenter curve-keys --out DIR" in message
    rel = rig_with(keys.folder, 'secret_key = "presenter.key_secret"\nallowed_keys = "controllers"\n')  # beside the rig
    curve = server_keys(rel, commands="tcp://0.0.0.0:5555", events="tcp://0.0.0.0:5556")  # type: ignore[arg-type]
    assert isinstance(curve, CurveServer) and curve.allowed_keys == keys.allowed and curve.allowed_count == 1
    assert (curve.public_key, curve.secret_key) == zmq.auth.load_certificate(keys.presenter)
    forced = rig_with(keys.folder, 'curve = "on"\nsecret_key = "presenter.key_secret"\nallowed_keys = "controllers"\n')
    assert server_keys(forced, commands="tcp://127.0.0.1:5555", events="tcp://127.0.0.1:5556") is not None  # type: ignore[arg-type]


@pytest.mark.parametrize(("network", "part"), [
    ('secret_key = "nope.key_secret"\nallowed_keys = "controllers"', "secret_key = '{d}/nope.key_secret': cannot be read"),
    ('secret_key = "presenter.key"\nallowed_keys = "controllers"', "holds a public key only"),
    ('secret_key = "presenter.key_secret"', "allowed_keys: missing"),
    ('secret_key = "presenter.key_secret"\nallowed_keys = "strangers/none"', "there is no such folder"),
    ('secret_key = "presenter.key_secret"\nallowed_keys = "."', None),  # the presenter's own public key: allowed
])  # fmt: skip
def test_each_missing_or_wrong_key_is_named(keys: Keys, network: str, part: str | None) -> None:
    rig = rig_with(keys.folder, network + "\n")
    if part is None:
        assert server_keys(rig, commands="tcp://*:5555", events="tcp://*:5556") is not None  # type: ignore[arg-type]
        return
    with pytest.raises(ServiceError) as caught:
        server_keys(rig, commands="tcp://*:5555", events="tcp://*:5556")  # type: ignore[arg-type]
    assert part.format(d=keys.folder) in str(caught.value) and "[network]" in str(caught.value)


def test_curve_off_on_a_network_is_allowed_but_warned_about(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="presenter.service.curve"):
        assert (
            server_keys(rig_with(tmp_path, 'curve = "off"\n'), commands="tcp://0.0.0.0:1", events="tcp://127.0.0.1:2")
            is None
        )  # type: ignore[arg-type]
    assert "curve = 'off': tcp://0.0.0.0:1 reachable by any host, unencrypted" in caplog.text


@pytest.fixture
def secured(keys: Keys) -> Iterator[ZmqTransport]:
    rig = rig_with(keys.folder, 'curve = "on"\nsecret_key = "presenter.key_secret"\nallowed_keys = "controllers"\n')
    curve = server_keys(rig, commands="tcp://127.0.0.1:*", events="tcp://127.0.0.1:*")  # type: ignore[arg-type]
    transport = ZmqTransport.bind("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", curve=curve)
    yield transport
    transport.close()


def handshake(
    context: zmq.Context[zmq.Socket[bytes]], kind: int, endpoint: str, keys: ClientKeys | None
) -> tuple[zmq.Socket[bytes], str]:
    """A controller socket connected to `endpoint`, and whether its handshake got it in."""
    sock = context.socket(kind)
    sock.setsockopt(zmq.LINGER, 0)
    if keys is not None:
        keys.apply(sock)
    monitor = sock.get_monitor_socket()
    try:
        sock.connect(endpoint)
        while True:
            assert monitor.poll(WAIT_MS), "no handshake outcome"
            event = recv_monitor_message(monitor)["event"]
            if event in OUTCOMES:
                return sock, OUTCOMES[event]
    finally:
        sock.disable_monitor()
        monitor.close(linger=0)


def test_an_allowed_controller_gets_in_and_a_stranger_or_a_plain_socket_does_not(
    secured: ZmqTransport, keys: Keys
) -> None:
    server = keys.folder / "presenter.key"
    with zmq.Context() as context:
        sockets = []
        try:
            allowed, outcome = handshake(context, zmq.DEALER, secured.commands_endpoint,
                                         ClientKeys.from_files(server, keys.task))  # fmt: skip
            sockets.append(allowed)
            assert outcome == "in"
            for who in (ClientKeys.from_files(server, keys.stranger), None):
                refused, outcome = handshake(context, zmq.DEALER, secured.commands_endpoint, who)
                sockets.append(refused)
                assert outcome == "refused"
                with contextlib.suppress(zmq.Again):  # no connection to queue it on, or queued forever
                    refused.send(b"let me in", zmq.NOBLOCK)
            allowed.send(b"hello")
            assert secured.wait(WAIT_MS / 1000)
            incoming = secured.receive()
            assert incoming is not None and incoming.body == b"hello"
            assert secured.receive() is None  # nothing from the other two reached the presenter
            secured.reply(incoming.envelope, b"welcome")
            assert allowed.poll(WAIT_MS) and allowed.recv() == b"welcome"
            sub, outcome = handshake(
                context, zmq.SUB, secured.events_endpoint, ClientKeys.from_files(server, keys.task)
            )
            sockets.append(sub)
            assert outcome == "in"
            eavesdropper, outcome = handshake(context, zmq.SUB, secured.events_endpoint, None)
            sockets.append(eavesdropper)
            assert outcome == "refused"
        finally:
            for sock in sockets:
                sock.close(linger=0)


def test_client_keys_name_the_file_that_is_wrong(keys: Keys) -> None:
    with pytest.raises(ClientError, match="ClientKeys key_pair '.*task.key': holds a public key only"):
        ClientKeys.from_files(keys.folder / "presenter.key", keys.allowed / "task.key")
    with pytest.raises(ClientError, match="ClientKeys server_public '/nonexistent.key': cannot be read"):
        ClientKeys.from_files("/nonexistent.key", keys.task)


def test_a_removed_key_loses_access_at_once_on_new_and_existing_connections(secured: ZmqTransport, keys: Keys) -> None:
    server = keys.folder / "presenter.key"
    task = ClientKeys.from_files(server, keys.task)
    task_fingerprint = fingerprint(zmq.auth.load_certificate(keys.allowed / "task.key")[0])
    zmq.auth.create_certificates(keys.allowed, "console")  # a second allowed controller, which stays
    assert "2 key(s), 1 added, 0 removed" in str(secured.reload_keys())
    with zmq.Context() as context:
        sockets = []
        try:
            before, outcome = handshake(context, zmq.DEALER, secured.commands_endpoint, task)
            sockets.append(before)
            assert outcome == "in"
            (keys.allowed / "task.key").rename(keys.folder / "task.key.removed")
            line = secured.reload_keys()
            assert line == (f"allowed_keys '{keys.allowed}' read again: 1 key(s), 0 added, 1 removed (fingerprint "
                            f"{task_fingerprint}: refused from now on, also on connections made before)")  # fmt: skip
            before.send(b"status please")
            assert secured.wait(WAIT_MS / 1000)
            incoming = secured.receive()
            assert incoming is not None and incoming.code == ErrorCode.NOT_ALLOWED and incoming.body == b""
            assert incoming.refused is not None and f"(fingerprint {task_fingerprint}) was removed" in incoming.refused
            after, outcome = handshake(context, zmq.DEALER, secured.commands_endpoint, task)
            sockets.append(after)
            assert outcome == "refused"  # a new connection with it fails its handshake
            (keys.folder / "task.key.removed").rename(keys.allowed / "task.key")
            assert "1 added, 0 removed" in str(secured.reload_keys())
            before.send(b"again")
            assert secured.wait(WAIT_MS / 1000)
            served = secured.receive()
            assert served is not None and served.refused is None and served.body == b"again"
        finally:
            for sock in sockets:
                sock.close(linger=0)


def test_a_folder_that_cannot_be_read_again_keeps_the_keys_read_before(secured: ZmqTransport, keys: Keys) -> None:
    task = ClientKeys.from_files(keys.folder / "presenter.key", keys.task)
    for path in keys.allowed.iterdir():
        path.unlink()
    with pytest.raises(ServiceError, match="holds no NAME.key file; .* the keys read before stay"):
        secured.reload_keys()
    keys.allowed.rmdir()
    with pytest.raises(ServiceError, match="cannot be read .* the keys read before stay"):
        secured.reload_keys()
    with zmq.Context() as context:
        sock, outcome = handshake(context, zmq.DEALER, secured.commands_endpoint, task)
        sock.close(linger=0)
    assert outcome == "in"
