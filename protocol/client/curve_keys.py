"""CURVE keys for a controller: how `PresenterClient` connects to a presenter that uses CURVE.

    keys = ClientKeys.from_files("keys/presenter.key", "keys/task.key_secret")
    with PresenterClient("tcp://rig-pc:5555", "tcp://rig-pc:5556", curve=keys) as presenter: ...

A presenter that binds beyond loopback encrypts both sockets with ZeroMQ's CURVE and lets in only the
controllers whose public key it has (protocol/PROTOCOL.md, section 1a). The controller needs the
presenter's public key (`presenter.key`) and its own key pair (`NAME.key_secret`), both files written
by `presenter curve-keys`; its `NAME.key` goes to the presenter's `allowed_keys` folder. Without the right
keys no handshake completes: requests time out and no event arrives.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import zmq
import zmq.auth

from protocol.errors import ClientError

__all__ = ["ClientKeys"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ClientKeys:
    """The presenter's public key and this controller's key pair, each a Z85 key of 40 bytes."""

    server_public: bytes
    public: bytes
    secret: bytes

    @classmethod
    def from_files(cls, server_public: Path | str, key_pair: Path | str) -> ClientKeys:
        """Read `presenter curve-keys` files: the presenter's `.key` and this controller's `.key_secret`."""
        server, _ = _load(Path(server_public), "server_public")
        public, secret = _load(Path(key_pair), "key_pair")
        if secret is None:
            raise ClientError(f"ClientKeys key_pair '{key_pair}': holds a public key only; expected a "
                              "NAME.key_secret file (made by `presenter curve-keys`)")  # fmt: skip
        return cls(server_public=server, public=public, secret=secret)

    def apply(self, sock: zmq.Socket[bytes]) -> None:
        """Make `sock` a CURVE client of the presenter (before it connects)."""
        sock.curve_serverkey = self.server_public
        sock.curve_publickey = self.public
        sock.curve_secretkey = self.secret


def _load(path: Path, what: str) -> tuple[bytes, bytes | None]:
    try:
        return zmq.auth.load_certificate(path)
    except (OSError, ValueError) as exc:
        raise ClientError(f"ClientKeys {what} '{path}': cannot be read as a key file made by `presenter curve-keys` "
                          f"({exc})") from exc  # fmt: skip
