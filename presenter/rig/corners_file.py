"""Write eyes' `corners_px` into a rig file, keeping the rest of it as it was (comments, order, keys).

    write_corners(Path("lab.toml"), {"left": ((12.0, 4.0), (1010.0, 0.0), (1024.0, 768.0), (0.0, 760.0))})

In each `[eyes.left]` / `[eyes.right]` table named, the lines of `corners_px`, `offset_px` and `scale`
are replaced by one `corners_px = [[x, y], ...]` line (the corners place the image themselves, so
the offset and scale they were nudged from go); a table the file lacks is added at its end. The
text written is read back as a rig first and must give exactly those corners (a file that says its
eyes some other way, with dotted keys or inline tables, is refused, unchanged); the file is
replaced atomically (`protocol.util.atomic_files`).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

from presenter.errors import RigError
from presenter.rig.files import MAX_RIG_BYTES
from presenter.rig.geometry import Point, region_size
from presenter.rig.schema import parse_rig
from protocol.util.atomic_files import write_file

__all__ = ["corners_line", "with_corners", "write_corners"]

_REPLACED = ("corners_px", "offset_px", "scale")
_TABLE = re.compile(r"^\s*\[\s*([^\[\]]+?)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_-]+)\s*=")


def corners_line(corners: tuple[Point, ...]) -> str:
    """`corners_px = [[x, y], ...]`, each number as Python writes a float (exact, TOML-readable)."""
    return "corners_px = [" + ", ".join(f"[{float(x)!r}, {float(y)!r}]" for x, y in corners) + "]"


def _value_lines(lines: list[str], start: int) -> int:
    """How many lines the key's value starting at `lines[start]` spans (a multi-line array ends
    where its brackets balance)."""
    depth, index = 0, start
    while index < len(lines):
        text = lines[index].split("#", 1)[0]
        depth += text.count("[") - text.count("]")
        index += 1
        if depth <= 0:
            break
    return index - start


def with_corners(text: str, corners: Mapping[Literal["left", "right"], tuple[Point, ...]]) -> str:
    """The rig text with each eye's corners written as the module docstring says."""
    lines = text.splitlines()
    for eye, points in corners.items():
        header = next((i for i, line in enumerate(lines) if _is_table(line, f"eyes.{eye}")), None)
        if header is None:
            lines += ["", f"[eyes.{eye}]", corners_line(points)]
            continue
        index, kept = header + 1, []
        while index < len(lines) and not _TABLE.match(lines[index]):
            key = _KEY.match(lines[index])
            span = _value_lines(lines, index) if key else 1
            if not (key and key.group(1) in _REPLACED):
                kept += lines[index : index + span]
            index += span
        lines[header + 1 : index] = [corners_line(points), *kept]
    return "\n".join(lines) + "\n"


def _is_table(line: str, name: str) -> bool:
    match = _TABLE.match(line)
    return bool(match and match.group(1).replace('"', "").replace(" ", "") == name)


def write_corners(
    path: Path,
    corners: Mapping[Literal["left", "right"], tuple[Point, ...]],
    *,
    moved_in: tuple[int, int] | None = None,
) -> None:
    """Write `corners` (display eye -> four corners) into the rig file `path` (see the module
    docstring); `moved_in`: the size of the eye regions they were placed in, which must be the rig's
    (a preview in another mode or window size would write corners for other regions)."""
    where = f"writing corners_px into rig '{path}'"
    try:
        text = path.read_text(encoding="utf-8")[: MAX_RIG_BYTES + 1]
    except (OSError, UnicodeDecodeError) as exc:
        raise RigError(f"{where}: cannot read it: {exc}") from exc
    edited = with_corners(text, corners)
    try:
        rig = parse_rig(tomllib.loads(edited), source=str(path))
    except (tomllib.TOMLDecodeError, RigError) as exc:
        raise RigError(f"{where}: the edited file would not be a rig ({exc}); the file is unchanged") from exc
    size = region_size(rig.output.mode, rig.output.dual_projector, rig.display.size_px)
    if moved_in is not None and size is not None and size != moved_in:
        raise RigError(
            f"{where}: the corners were placed in eye regions of {moved_in[0]}x{moved_in[1]} px, but the rig's "
            f"[output] mode = {rig.output.mode!r} at [display] size_px = {list(rig.display.size_px or ())} has "
            f"{size[0]}x{size[1]}: expected the rig's mode and size (the file is unchanged)"
        )
    for eye, points in corners.items():
        got = (rig.eyes.left if eye == "left" else rig.eyes.right).corners_px
        if got != tuple(tuple(point) for point in points):
            raise RigError(
                f"{where}: [eyes.{eye}] is written some other way (dotted keys or an inline table): expected "
                f"a [eyes.{eye}] table; the file is unchanged"
            )
    write_file(path, edited, "rig file", error=RigError)
