"""A presenter on the network (0.0.0.0): CURVE is on, an allowed controller drives it, a refused one
gets nothing, a key removed from allowed_keys loses access at SIGHUP; without keys it does not start.
`presenter curve-keys` makes the pairs (child processes)."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from presenter.service.curve import fingerprint
from protocol import ClientKeys, CommandError, LogEvent, PresenterClient, RequestTimeoutError
from tests.e2e.served import ServedPresenter, handshake
from tests.presenter.service.catalog_files import write_catalog, write_rig

pytestmark = pytest.mark.slow


def keys_command(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "presenter", "curve-keys", *args], capture_output=True, text=True,
                          timeout=60, check=False)  # fmt: skip


def on_loopback(endpoint: str) -> str:
    return endpoint.replace("0.0.0.0", "127.0.0.1")


def test_on_a_network_only_controllers_with_allowed_keys_get_in(tmp_path: Path) -> None:
    made = keys_command("--out", str(tmp_path / "keys"))
    assert made.returncode == 0 and "presenter.key_secret" in made.stdout, made.stderr
    assert keys_command("--out", str(tmp_path / "keys" / "controllers"), "--name", "task").returncode == 0
    assert keys_command("--out", str(tmp_path / "strangers"), "--name", "mallory").returncode == 0
    again = keys_command("--out", str(tmp_path / "keys"))
    assert again.returncode == 1 and "exist(s) already; keys are never overwritten" in again.stderr
    rig = write_rig(
        tmp_path, '[network]\nsecret_key = "keys/presenter.key_secret"\nallowed_keys = "keys/controllers"\n'
    )
    catalog = write_catalog(tmp_path / "catalog", broken=False)
    served = ServedPresenter.start(
        rig, catalog, tmp_path / "logs", commands="tcp://0.0.0.0:*", events="tcp://0.0.0.0:*"
    )
    commands, events = on_loopback(served.commands), on_loopback(served.events)
    server = tmp_path / "keys" / "presenter.key"
    try:
        allowed = ClientKeys.from_files(server, tmp_path / "keys" / "controllers" / "task.key_secret")
        with PresenterClient(commands, events, timeout_s=10, curve=allowed) as client:
            handshake(client, "task")  # a reply and an event: both sockets got in
            assert client.status().state == "idle"
            stranger = ClientKeys.from_files(server, tmp_path / "strangers" / "mallory.key_secret")
            for keys in (stranger, None):  # a key the presenter does not know, and no CURVE at all
                with PresenterClient(commands, None, timeout_s=1.0, curve=keys) as refused:
                    with pytest.raises(RequestTimeoutError):
                        refused.status()  # never answered: its handshake never completes
            # the stranger's refusal, said to the controllers that are in: its key's fingerprint and address
            said = f"CURVE refused controller key fingerprint {fingerprint(stranger.public)} from 127.0.0.1 "
            notice = client.wait_event(LogEvent, timeout_s=10, match=lambda e: e.message.startswith(said))
            assert notice.level == "warning" and "(a key not in allowed_keys): 1 handshake" in notice.message
            client.shutdown()
        status, _, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err
    assert said in err, err  # and in the presenter's log, at the default level


def test_on_a_network_without_keys_the_presenter_does_not_start_and_says_what_to_do(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "presenter", "serve", "--rig", str(write_rig(tmp_path)),
                           "--catalog", str(write_catalog(tmp_path / "catalog", broken=False)),
                           "--commands", "tcp://0.0.0.0:*", "--events", "tcp://127.0.0.1:*"],
                          capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    assert done.returncode == 1 and done.stderr.count("\n") == 1, done.stderr
    assert "[network] secret_key: missing; curve = 'auto' and tcp://0.0.0.0:* is not loopback" in done.stderr
    assert "presenter curve-keys --out DIR" in done.stderr


def test_sighup_reads_allowed_keys_again_and_a_removed_key_loses_access_at_once(tmp_path: Path) -> None:
    for name in ("task", "spare"):
        assert keys_command("--out", str(tmp_path / "keys" / "controllers"), "--name", name).returncode == 0
    assert keys_command("--out", str(tmp_path / "keys")).returncode == 0
    rig = write_rig(
        tmp_path, '[network]\nsecret_key = "keys/presenter.key_secret"\nallowed_keys = "keys/controllers"\n'
    )
    served = ServedPresenter.start(rig, write_catalog(tmp_path / "catalog", broken=False), tmp_path / "logs",
                                   commands="tcp://0.0.0.0:*", events="tcp://0.0.0.0:*")  # fmt: skip
    commands, events = on_loopback(served.commands), on_loopback(served.events)
    server = tmp_path / "keys" / "presenter.key"
    task = ClientKeys.from_files(server, tmp_path / "keys" / "controllers" / "task.key_secret")
    spare = ClientKeys.from_files(server, tmp_path / "keys" / "controllers" / "spare.key_secret")
    try:
        with PresenterClient(commands, events, timeout_s=30, curve=spare) as watcher, \
                PresenterClient(commands, None, timeout_s=30, curve=task) as removed:  # fmt: skip
            handshake(watcher, "watcher")
            assert removed.status().state == "idle"  # connected while its key was allowed
            (tmp_path / "keys" / "controllers" / "task.key").unlink()
            served.signal(signal.SIGHUP)
            reread = watcher.wait_event(LogEvent, timeout_s=60, match=lambda e: "read again" in e.message)
            assert "1 key(s), 0 added, 1 removed" in reread.message
            with pytest.raises(CommandError) as refused:  # the connection made before is refused from now on
                removed.status()
            assert refused.value.code == "not_allowed"
            with PresenterClient(commands, None, timeout_s=1.0, curve=task) as again:
                with pytest.raises(RequestTimeoutError):
                    again.status()  # a new handshake with the removed key never completes
            assert watcher.status().state == "idle"  # the key still allowed keeps working
            watcher.shutdown()
        status, _, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err
