"""`presenter curve-keys --out DIR [--name NAME]`: make a CURVE key pair for a presenter or a controller.

Writes ZeroMQ's certificate files (`zmq.auth.create_certificates`): `DIR/NAME.key`, the public key, to
hand out, and `DIR/NAME.key_secret`, the pair, to keep (readable by its owner only). An existing pair
of that name is never overwritten.

- For the presenter: name the secret file in the rig, `[network] secret_key = "DIR/NAME.key_secret"`,
  and give its `NAME.key` to every controller (it is the server key they connect with).
- For each controller: put its `NAME.key` into the folder the rig names as `[network] allowed_keys`;
  the controller connects with its own `.key_secret` and the presenter's `.key`, e.g.
  `PresenterClient(..., curve=ClientKeys.from_files("presenter.key", "task.key_secret"))`.

Paths in the rig are relative to the rig file. See protocol/PROTOCOL.md, section 1a.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path
from typing import Any

import zmq.auth

from presenter.commands import add_command
from presenter.errors import PresenterError

__all__ = ["register", "run"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


class KeyPairError(PresenterError):
    """A key pair that cannot be made where it was asked for."""


def _name(text: str) -> str:
    if _NAME.fullmatch(text) is None:
        raise argparse.ArgumentTypeError(f"{text!r}: expected 1 to 64 letters, digits, '.', '_' or '-' (a file name)")
    return text


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "curve-keys",
        help="make a CURVE key pair (for a presenter on a network, or for a controller)",
        description="\n\n".join(__doc__.split("\n\n")[1:]),
        examples=[
            "presenter curve-keys --out keys                          # keys/presenter.key, keys/presenter.key_secret",
            "presenter curve-keys --out keys/controllers --name task  # a controller's pair; its task.key is allowed",
        ],
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="the folder to write them to (created)")
    parser.add_argument("--name", type=_name, default="presenter", help="the files' name (default: presenter)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    folder: Path = args.out
    public, secret = folder / f"{args.name}.key", folder / f"{args.name}.key_secret"
    taken = [str(path) for path in (public, secret) if path.exists()]
    if taken:
        raise KeyPairError(f"--out '{folder}' --name {args.name}: {', '.join(taken)} exist(s) already; keys are never "
                        "overwritten (remove them first, or choose another --name)")  # fmt: skip
    try:
        folder.mkdir(parents=True, exist_ok=True)
        written_public, written_secret = zmq.auth.create_certificates(folder, args.name)
        os.chmod(written_secret, 0o600)
    except OSError as exc:
        raise KeyPairError(f"--out '{folder}': cannot write a key pair there: {exc}") from exc
    sys.stdout.write(
        f"presenter curve-keys: public key {written_public}, key pair {written_secret} (keep it private)\n"
    )
    return 0
