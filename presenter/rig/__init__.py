"""Rigs: the display setups a presenter runs on, read from TOML files into frozen records.

    schema.py   the sections and keys of a rig file (types, ranges, defaults, meaning), the rules
                across sections, and command-line overrides (`with_overrides`, `with_mode`)
    values.py   the values keys take: option names, and the specs of numbers, sizes, endpoints
    geometry.py an eye's `corners_px` and `mesh` file: their specs, folds refused, mesh files read
    corners_file.py  `write_corners(path, corners)`: an eye's corners written into a rig file, the rest kept
    files.py    `load_rig(path)`, and `resolve_rig(name)` for the rigs shipped in `rigs/`
    to_core.py  `core_config(rig)`: what the pure core takes from a rig

Every refusal is a `RigError` naming the file, the section and the key, the bad value and what is
allowed:

    rig 'lab2.toml' [output] mode = 'quadbuffer': expected one of quad-buffer, dual-projector, ...
"""

from presenter.rig.files import RIGS_DIR, load_rig, resolve_rig
from presenter.rig.schema import (
    EyeConfig,
    Rig,
    default_clock,
    parse_rig,
    rig_to_dict,
    with_mode,
    with_overrides,
)
from presenter.rig.to_core import core_config, core_refresh_hz
from presenter.rig.values import CLOCK_KINDS, OUTPUT_MODES, ClockKind, DisplayKind, OutputMode

__all__ = [
    "CLOCK_KINDS",
    "OUTPUT_MODES",
    "RIGS_DIR",
    "ClockKind",
    "DisplayKind",
    "EyeConfig",
    "OutputMode",
    "Rig",
    "core_config",
    "core_refresh_hz",
    "default_clock",
    "load_rig",
    "parse_rig",
    "resolve_rig",
    "rig_to_dict",
    "with_mode",
    "with_overrides",
]
