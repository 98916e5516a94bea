"""Rig files: read one (`load_rig`), or find one shipped in the repository's `rigs/` folder by name.

`load_rig(path)` reads a TOML rig with `tomllib` into a frozen `Rig` (the schema and its rules are in
`presenter.rig.schema`); anything it cannot accept is a `RigError` naming the file, the section and
the key, the bad value and what is allowed. `resolve_rig("offscreen")` finds a shipped rig by name.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from presenter.errors import RigError
from presenter.rig.colour import read_response
from presenter.rig.schema import Rig, parse_rig
from protocol.schema import load_toml

__all__ = ["RIGS_DIR", "load_rig", "resolve_rig"]

RIGS_DIR = Path(__file__).resolve().parents[2] / "rigs"  # the sample rigs shipped with the repository
MAX_RIG_BYTES = 1_000_000


def load_rig(path: str | Path) -> Rig:
    """Read and validate one rig file."""
    source = str(path)
    table = load_toml(Path(path), "rig", error=RigError, max_bytes=MAX_RIG_BYTES)
    folder = Path(path).parent
    rig = _responses_beside(_keys_beside(parse_rig(table, source=source), folder), folder)
    for eye in ("left", "right"):  # a bad response file refuses the rig here, before anything starts
        colour = getattr(rig.eyes, eye).colour
        if colour is not None and colour.response is not None:
            read_response(Path(colour.response), rig_source=source, key=f"eyes.{eye}.colour.response")
    return rig


def _keys_beside(rig: Rig, folder: Path) -> Rig:
    """Key paths relative to the rig file's folder, made absolute (so they hold from any working folder)."""

    def beside(value: str | None) -> str | None:
        return value if value is None or Path(value).is_absolute() else str(folder / value)

    network = rig.network
    moved = dataclasses.replace(
        network, secret_key=beside(network.secret_key), allowed_keys=beside(network.allowed_keys)
    )
    return rig if moved == network else dataclasses.replace(rig, network=moved)


def _responses_beside(rig: Rig, folder: Path) -> Rig:
    """The eyes' response files relative to the rig file's folder, made absolute."""
    moved = {}
    for eye in ("left", "right"):
        config = getattr(rig.eyes, eye)
        colour = config.colour
        if colour is not None and colour.response is not None and not Path(colour.response).is_absolute():
            moved[eye] = dataclasses.replace(
                config, colour=dataclasses.replace(colour, response=str(folder / colour.response))
            )
    return dataclasses.replace(rig, eyes=dataclasses.replace(rig.eyes, **moved)) if moved else rig


def resolve_rig(name_or_path: str | Path) -> Path:
    """A rig file: an existing path as given, else a rig of that name in the repository's rigs/ folder."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    bundled = RIGS_DIR / f"{path.name}.toml" if path.suffix != ".toml" else RIGS_DIR / path.name
    if path.parent == Path(".") and bundled.is_file():
        return bundled
    available = sorted(p.stem for p in RIGS_DIR.glob("*.toml")) if RIGS_DIR.is_dir() else []
    raise RigError(
        f"rig {str(name_or_path)!r}: no such file, and no rig of that name in {RIGS_DIR}; "
        f"available: {', '.join(available) or '(none)'}"
    )
