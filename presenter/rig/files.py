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
from presenter.rig.geometry import outside_region, read_mesh, region_size
from presenter.rig.schema import EyeConfig, Rig, parse_rig
from protocol.schema import load_toml

__all__ = ["RIGS_DIR", "load_rig", "resolve_rig"]

RIGS_DIR = Path(__file__).resolve().parents[2] / "rigs"  # the sample rigs shipped with the repository
MAX_RIG_BYTES = 1_000_000


def load_rig(path: str | Path) -> Rig:
    """Read and validate one rig file."""
    source = str(path)
    table = load_toml(Path(path), "rig", error=RigError, max_bytes=MAX_RIG_BYTES)
    folder = Path(path).parent
    rig = _files_beside(parse_rig(table, source=source), folder)
    size = region_size(rig.output.mode, rig.output.dual_projector, rig.display.size_px)
    for name, eye in (("left", rig.eyes.left), ("right", rig.eyes.right)):
        if eye.mesh is not None:  # a bad mesh file refuses the rig, as a bad key does
            where = f"rig {source!r} [eyes.{name}] mesh"
            far = None if size is None else outside_region(read_mesh(eye.mesh, where).points_px, size)
            if far is not None:
                raise RigError(f"{where}: mesh file '{eye.mesh}': expected {far}")
        if eye.colour is not None and eye.colour.response is not None:  # so does a bad response file
            read_response(Path(eye.colour.response), rig_source=source, key=f"eyes.{name}.colour.response")
    return rig


def _files_beside(rig: Rig, folder: Path) -> Rig:
    """The rig's file paths (keys, meshes, responses) relative to the rig file's folder, made absolute
    (so they hold from any working folder)."""

    def beside(value: str | None) -> str | None:
        return value if value is None or Path(value).is_absolute() else str(folder / value)

    network, eyes = rig.network, rig.eyes
    moved = dataclasses.replace(
        network, secret_key=beside(network.secret_key), allowed_keys=beside(network.allowed_keys)
    )

    def eye_beside(eye: EyeConfig) -> EyeConfig:  # its mesh file and its measured response
        colour = eye.colour
        if colour is not None:
            colour = dataclasses.replace(colour, response=beside(colour.response))
        return dataclasses.replace(eye, mesh=beside(eye.mesh), colour=colour)

    files = dataclasses.replace(eyes, left=eye_beside(eyes.left), right=eye_beside(eyes.right))
    return dataclasses.replace(rig, network=moved, eyes=files) if (moved, files) != (network, eyes) else rig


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
