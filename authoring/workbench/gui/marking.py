"""Editing a feature's marks with the mouse: drag one to move it, click one to confirm it.

A left press within `PICK_PX` (window pixels) of a mark of the frame shown, in that eye view, takes
hold of it. Released elsewhere, the mark moves there; released where it was pressed (a click), the
mark is confirmed as it is: a mark that Lucas-Kanade propagated (or flagged untrusted) becomes a
person's, trusted. Both are `actions.mark` at the mark's new or own pixel, as `authoring features
mark P.json FEATURE --frame F --eye E --uv U V` is, and undo steps back over them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from imgui_bundle import imgui

from authoring.tracking.marks import Eye, Mark
from authoring.workbench import actions
from authoring.workbench.gui.editor import Editor

__all__ = ["PICK_PX", "MarkDrag", "follow", "pick"]

PICK_PX = 8.0
_MOVED_PX = 0.5  # image pixels: a release nearer its press than this is a click


@dataclass(frozen=True, slots=True, kw_only=True)
class MarkDrag:
    """A mark held by the mouse: where it was pressed, and where it is now (image pixels)."""

    mark: Mark
    pressed: tuple[float, float]
    at: tuple[float, float]


def pick(editor: Editor, eye: Eye, uv: tuple[float, float], scale: float) -> MarkDrag | None:
    """The mark of the frame shown under a press at `uv` in `eye` (the nearest within `PICK_PX`)."""
    here = [m for m in editor.project.marks.marks if m.frame == editor.state.frame and m.eye == eye]
    if not here:
        return None
    near = min(here, key=lambda m: float(np.hypot(m.uv[0] - uv[0], m.uv[1] - uv[1])))
    if np.hypot(near.uv[0] - uv[0], near.uv[1] - uv[1]) * scale > PICK_PX:
        return None
    editor.set(feature=near.feature, pending=None)
    return MarkDrag(mark=near, pressed=uv, at=uv)


def follow(editor: Editor, drag: MarkDrag, uv: tuple[float, float]) -> MarkDrag | None:
    """The held mark follows the cursor; on release it moves (or, for a click, is confirmed)."""
    if imgui.is_mouse_down(0):
        return MarkDrag(mark=drag.mark, pressed=drag.pressed, at=uv)
    m = drag.mark
    moved = np.hypot(uv[0] - drag.pressed[0], uv[1] - drag.pressed[1]) >= _MOVED_PX
    where = (m.uv[0] + uv[0] - drag.pressed[0], m.uv[1] + uv[1] - drag.pressed[1]) if moved else m.uv
    label = (f"moved {m.feature}'s mark at frame {m.frame} in the {m.eye} eye" if moved
             else f"confirmed {m.feature}'s mark at frame {m.frame} in the {m.eye} eye")  # fmt: skip
    editor.commit(label, lambda p: actions.mark(p, m.feature, m.frame, m.eye, (float(where[0]), float(where[1]))))
    return None
