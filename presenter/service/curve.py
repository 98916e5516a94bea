"""Network access: ZeroMQ's CURVE for the presenter's sockets, from key files the rig names.

    curve = server_keys(rig, commands="tcp://0.0.0.0:5555", events="tcp://0.0.0.0:5556")
    transport = ZmqTransport.bind(commands, events, curve=curve)    # None: plain sockets (loopback)

A presenter that binds anything but loopback is reachable by everyone on that network, so CURVE is on
by default there (`[network] curve = "auto"`): both sockets encrypt, and ZeroMQ's authenticator
(`zmq.auth.thread.ThreadAuthenticator`) lets in only controllers whose public key is in the rig's
`allowed_keys` folder; a controller with another key, or none, never completes the handshake and sees
no reply and no event. The keys are ZeroMQ's own certificate files, made with `presenter curve-keys`
(`zmq.auth.create_certificates`): `NAME.key` holds a public key, `NAME.key_secret` the pair.

    [network]
    commands = "tcp://0.0.0.0:5555"
    events = "tcp://0.0.0.0:5556"
    secret_key = "keys/presenter.key_secret"   # the presenter's pair (paths relative to the rig file)
    allowed_keys = "keys/controllers"           # the controllers' NAME.key files

`curve = "on"` asks for it on loopback too; `curve = "off"` turns it off even on a network (logged as
a warning: any host can then drive the presenter). A missing key file or folder is an error naming
the rig key and the file, before anything is bound.

`allowed_keys` is read when the presenter starts and again on every `rescan` command and SIGHUP
(`KeyCheck.reload`, from the service loop): a key added to the folder lets its controller in from
then on, and a removed key loses access at once. A new connection with it fails its handshake; a
controller that connected with it before is refused every further request (`not_allowed`, naming the
key's fingerprint and why): CURVE authenticates only at the handshake, so the transport reads each
request's ZAP user id (the controller's public key, `User-Id`) and asks `KeyCheck.allows`. Events it
subscribed to before keep reaching it until it disconnects (a PUB socket cannot tell its subscribers
apart), so taking a key away is for commands: restart the presenter to cut its events too. A folder
that cannot be read (or holds no key) keeps the keys read before, and says why.
Every refused handshake is logged at WARNING by `RefusalLog`, at most
one line a second per key and peer address (`CURVE refused controller key fingerprint
3f2a9c01d4e5b6a7 from 10.0.0.7 (a key not in allowed_keys): 1 handshake` and then `... 480 handshakes
in the last 1.0 s`), the fingerprint being the first 16 hex digits of the key's SHA-256, so a refused
key can be found in the folder without printing the key. The address is the ZAP request's, which
pyzmq's callback does not pass on: `KeyedAuthenticator` hands it to `KeyCheck` for the handshake it
is checking. The same lines wait in `RefusalLog.take()` for the service loop, which publishes each
as a `log` event for the controllers (the authenticator's thread may not touch the PUB socket).
"""

from __future__ import annotations

import hashlib
import logging
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import zmq
import zmq.auth
from zmq.auth.thread import ThreadAuthenticator

from presenter.rig import Rig
from presenter.service.errors import ServiceError
from presenter.service.throttle import EVERY_S, MAX_KINDS, Said, Throttle

__all__ = ["CurveServer", "KeyCheck", "KeyedAuthenticator", "RefusalLog", "fingerprint", "is_loopback", "server_keys"]

log = logging.getLogger(__name__)

_LOOPBACK_HOSTS = ("127.", "localhost", "[::1]", "::1")
REFUSALS_EVERY_S = EVERY_S  # at most one log line a key in this time
LINES_KEPT = 64  # refusal lines waiting for the service loop to publish (a flood gives one a second each)


def fingerprint(z85_key: bytes) -> str:
    """A short, stable name of a CURVE public key (z85 text): the first 16 hex digits of its SHA-256."""
    return hashlib.sha256(z85_key).hexdigest()[:16]


class RefusalLog:
    """Refused handshakes, logged at WARNING once per key and peer address per `every_s` with the
    count since (a flood gives a line a second, not a line a handshake: `presenter.service.throttle`);
    every line also waits in `take()` for the service loop to publish."""

    def __init__(self, *, every_s: float = REFUSALS_EVERY_S, now: Callable[[], float] = time.monotonic) -> None:
        self._throttle = Throttle(every_s=every_s, now=now)
        self._heads: dict[str, str] = {}  # kind -> the line's start, for a count flush() says
        self._lines: deque[str] = deque(maxlen=LINES_KEPT)  # appended and taken from two threads

    @property
    def refused(self) -> int:
        return self._throttle.total

    def refused_key(self, z85_key: bytes, peer: str = "") -> None:
        """One handshake refused: `z85_key` offered from `peer` (an IP address; '' when unknown)."""
        name = fingerprint(z85_key)
        kind = f"{name} from {peer}" if peer else name
        head = f"CURVE refused controller key fingerprint {kind} (a key not in allowed_keys)"
        if kind not in self._heads and len(self._heads) >= MAX_KINDS:
            self._heads.pop(next(iter(self._heads)))
        self._heads[kind] = head
        said = self._throttle.admit(kind)
        if said is not None:
            self._say(head, said)

    def flush(self, *, final: bool = False) -> None:
        """Say the counts a flood left unsaid once their second is over (all of them when `final`)."""
        for said in self._throttle.flush(final=final):
            self._say(self._heads.get(said.kind, f"CURVE refused controller key fingerprint {said.kind}"), said)

    def take(self) -> list[str]:
        """The lines said since the last call (oldest first; at most LINES_KEPT)."""
        taken = []
        while self._lines:
            taken.append(self._lines.popleft())
        return taken

    def _say(self, head: str, said: Said) -> None:
        line = f"{head}: {said.count} handshake{'' if said.count == 1 else 's'}{said.since()}"
        log.warning("%s", line)
        self._lines.append(line)


class KeyCheck:
    """ZeroMQ's authenticator asks `callback(domain, z85_key)` for every CURVE handshake (its
    `configure_curve_callback`): a key of `allowed` passes, any other is refused and logged.
    `reload()` reads the folder again (see the module docstring); `allows` is for requests of
    connections made before."""

    def __init__(self, allowed: frozenset[bytes], refusals: RefusalLog | None = None, *,
                 folder: Path | None = None) -> None:  # fmt: skip
        self.allowed = allowed  # replaced whole by `reload` (the authenticator thread reads it)
        self.refusals = refusals if refusals is not None else RefusalLog()
        self.folder = folder
        self.peer = ""  # the address of the handshake being checked (KeyedAuthenticator sets it)

    @classmethod
    def from_folder(cls, folder: Path) -> KeyCheck:
        """The public keys of the `NAME.key` files in `folder` (as `zmq.auth.load_certificates` reads them)."""
        return cls(_read_keys(folder), folder=folder)

    def callback(self, domain: str, z85_key: bytes) -> bool:
        if z85_key in self.allowed:
            return True
        self.refusals.refused_key(z85_key, self.peer)
        return False

    def allows(self, z85_key: bytes) -> bool:
        """Whether a connection that authenticated with `z85_key` may still be served."""
        return z85_key in self.allowed

    def reload(self) -> str:
        """Read the folder again; a line saying what changed. ServiceError (the old keys stay) when it
        cannot be read or holds no key."""
        if self.folder is None:
            return "allowed_keys: no folder to read again"
        fresh = _read_keys(self.folder)
        added, removed = fresh - self.allowed, sorted(fingerprint(key) for key in self.allowed - fresh)
        self.allowed = fresh
        line = (
            f"allowed_keys '{self.folder}' read again: {len(fresh)} key(s), {len(added)} added, {len(removed)} removed"
        )
        if removed:
            line += (f" (fingerprint {', '.join(removed[:4])}{' ...' if len(removed) > 4 else ''}: refused from now "
                     "on, also on connections made before)")  # fmt: skip
        return line


class KeyedAuthenticator(ThreadAuthenticator):
    """pyzmq's authenticator thread with `keys` as its CURVE callback, telling `keys` the peer address
    of each handshake it checks (the ZAP request's fourth frame), so that a refusal can name it."""

    def __init__(self, context: zmq.Context[zmq.Socket[bytes]], keys: KeyCheck) -> None:
        super().__init__(context)
        self.keys = keys

    def configure(self) -> None:
        """Start the thread and let `keys` decide every CURVE handshake."""
        self.start()
        self.configure_curve_callback(domain="*", credentials_provider=self.keys)

    async def handle_zap_message(self, msg: list[bytes]) -> None:
        # ZAP (RFC 27): version, request id, domain, address, identity, mechanism, credentials...;
        # the thread handles one request at a time, so the address is the one `keys` is asked about
        self.keys.peer = msg[3].decode("utf-8", "replace")[:64] if len(msg) > 3 else ""
        try:
            await super().handle_zap_message(msg)
        finally:
            self.keys.peer = ""


def _read_keys(folder: Path) -> frozenset[bytes]:
    """The public keys in `folder`; ServiceError naming it when it cannot be read or holds none."""
    try:
        keys = frozenset(zmq.auth.load_certificates(str(folder)))
    except (OSError, ValueError) as exc:
        raise ServiceError(f"allowed_keys '{folder}': cannot be read ({exc}); expected a folder of the allowed "
                           "controllers' NAME.key files; the keys read before stay") from exc  # fmt: skip
    if not keys:
        raise ServiceError(f"allowed_keys '{folder}': holds no NAME.key file; expected the allowed controllers' "
                           "public keys; the keys read before stay (to let no one in, stop the presenter)")  # fmt: skip
    return keys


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
    make = "make one with `presenter curve-keys --out DIR` and name DIR/NAME.key_secret"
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
                           "controllers' public keys (their NAME.key files from `presenter curve-keys`)")  # fmt: skip
    folder = Path(network.allowed_keys)
    count = len(list(folder.glob("*.key"))) if folder.is_dir() else 0
    if count == 0:
        raise ServiceError(f"{where} allowed_keys = '{folder}': expected a folder holding the allowed controllers' "
                           "public keys (NAME.key files from `presenter curve-keys`); "
                           + ("it has none" if folder.is_dir() else "there is no such folder"))  # fmt: skip
    log.info("CURVE on (%s): %d allowed controller key(s) in '%s'", why, count, folder)
    return CurveServer(public_key=public, secret_key=secret, allowed_keys=folder, allowed_count=count)
