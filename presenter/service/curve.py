"""Network access: ZeroMQ's CURVE for the presenter's sockets, from key files the rig names.

    curve = server_keys(rig, commands="tcp://0.0.0.0:5555", events="tcp://0.0.0.0:5556")
    transport = ZmqTransport.bind(commands, events, curve=curve)    # None: plain sockets (loopback)

A presenter that binds anything but loopback is reachable by everyone on that network, so CURVE is on
by default there (`[network] curve = "auto"`): both sockets encrypt, and ZeroMQ's authenticator
(`zmq.auth.thread.ThreadAuthenticator`) lets in only controllers whose public key is in the rig's
`allowed_keys` folder; a controller with another key, or none, never completes the handshake and sees
no reply and no event. The keys are ZeroMQ's own certificate files, made with `presenter keys`
(`zmq.auth.create_certificates`): `NAME.key` holds a public key, `NAME.key_secret` the pair.

    [network]
    commands = "tcp://0.0.0.0:5555"
    events = "tcp://0.0.0.0:5556"
    secret_key = "keys/presenter.key_secret"   # the presenter's pair (paths relative to the rig file)
    allowed_keys = "keys/controllers"           # the controllers' NAME.key files

`curve = "on"` asks for it on loopback too; `curve = "off"` turns it off even on a network (logged as
a warning: any host can then drive the presenter). A missing key file or folder is an error naming
the rig key and the file, before anything is bound.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import zmq.auth

from presenter.rig import Rig
from presenter.service.errors import ServiceError

__all__ = ["CurveServer", "is_loopback", "server_keys"]

log = logging.getLogger(__name__)

_LOOPBACK_HOSTS = ("127.", "localhost", "[::1]", "::1")


@dataclass(frozen=True, slots=True, kw_only=True)
class CurveServer:
    """The presenter's key pair and the folder of the controllers' public keys it lets in."""

    public_key: bytes
    secret_key: bytes
    allowed_keys: Path
    allowed_count: int


def is_loopback(endpoint: str) -> bool:
    """True for endpoints only this machine can reach: tcp on a loopback address, ipc, inproc."""
    scheme, _, rest = endpoint.partition("://")
    if scheme != "tcp":
        return scheme in ("ipc", "inproc")
    host = rest.rpartition(":")[0]
    return host.startswith(_LOOPBACK_HOSTS)


def server_keys(rig: Rig, *, commands: str, events: str) -> CurveServer | None:
    """The CURVE keys to bind with, or None for plain sockets (see the module docstring)."""
    network = rig.network
    exposed = [endpoint for endpoint in (commands, events) if not is_loopback(endpoint)]
    where = f"rig {rig.source!r} [network]"
    if network.curve == "off" or (network.curve == "auto" and not exposed):
        if exposed:
            log.warning("%s curve = 'off': %s reachable by any host, unencrypted", where, " and ".join(exposed))
        return None
    why = f"curve = {network.curve!r}" + (f" and {' and '.join(exposed)} is not loopback" if exposed else "")
    make = "make one with `presenter keys --out DIR` and name DIR/NAME.key_secret"
    if network.secret_key is None:
        raise ServiceError(f"{where} secret_key: missing; {why}, so the presenter needs its key pair: {make}")
    secret_path = Path(network.secret_key)
    try:
        public, secret = zmq.auth.load_certificate(secret_path)
    except (OSError, ValueError) as exc:
        raise ServiceError(
            f"{where} secret_key = '{secret_path}': cannot be read as a key pair ({exc}); {make}"
        ) from exc
    if secret is None:
        raise ServiceError(f"{where} secret_key = '{secret_path}': holds a public key only; expected the "
                           f".key_secret file of a pair ({make})")  # fmt: skip
    if network.allowed_keys is None:
        raise ServiceError(f"{where} allowed_keys: missing; {why}, so it needs the folder of the allowed "
                           "controllers' public keys (their NAME.key files from `presenter keys`)")  # fmt: skip
    folder = Path(network.allowed_keys)
    count = len(list(folder.glob("*.key"))) if folder.is_dir() else 0
    if count == 0:
        raise ServiceError(f"{where} allowed_keys = '{folder}': expected a folder holding the allowed controllers' "
                           "public keys (NAME.key files from `presenter keys`); "
                           + ("it has none" if folder.is_dir() else "there is no such folder"))  # fmt: skip
    log.info("CURVE on (%s): %d allowed controller key(s) in '%s'", why, count, folder)
    return CurveServer(public_key=public, secret_key=secret, allowed_keys=folder, allowed_count=count)
