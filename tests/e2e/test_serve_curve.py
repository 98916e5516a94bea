"""A presenter on the network (0.0.0.0): CURVE is on, an allowed controller drives it, a refused one
gets nothing; without keys it does not start. `presenter keys` makes the pairs (child processes)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from protocol import ClientKeys, PresenterClient, RequestTimeoutError
from tests.e2e.served import ServedPresenter, handshake
from tests.presenter.service.catalog_files import write_catalog, write_rig

pytestmark = pytest.mark.slow


def keys_command(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "presenter", "keys", *args], capture_output=True, text=True,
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
            client.shutdown()
        status, _, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err


def test_on_a_network_without_keys_the_presenter_does_not_start_and_says_what_to_do(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "presenter", "serve", "--rig", str(write_rig(tmp_path)),
                           "--catalog", str(write_catalog(tmp_path / "catalog", broken=False)),
                           "--commands", "tcp://0.0.0.0:*", "--events", "tcp://127.0.0.1:*"],
                          capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    assert done.returncode == 1 and done.stderr.count("\n") == 1, done.stderr
    assert "[network] secret_key: missing; curve = 'auto' and tcp://0.0.0.0:* is not loopback" in done.stderr
    assert "presenter keys --out DIR" in done.stderr
