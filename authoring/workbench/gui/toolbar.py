"""The toolbar: the modes, undo and redo, the file browser's buttons, the stereo view, the curve
view's switch, the status line."""

from __future__ import annotations

from imgui_bundle import imgui

from authoring.workbench.gui import curves, files
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.widgets import button, choose
from authoring.workbench.stereo import STEREO_VIEWS

__all__ = ["MODE_KEYS", "draw"]

MODE_KEYS = {imgui.Key.f1: "calibration", imgui.Key.f2: "features", imgui.Key.f3: "pose"}


def draw(editor: Editor) -> None:
    items = editor.layout.items
    for key, mode in MODE_KEYS.items():
        label = f"{mode.capitalize()} (F{list(MODE_KEYS).index(key) + 1})"
        if button(items, label):
            editor.set(mode=mode, pending=None)
        imgui.same_line()
    if button(items, "Undo", enabled=editor.session.history.can_undo):
        editor.undo()
    imgui.same_line()
    if button(items, "Redo", enabled=editor.session.history.can_redo):
        editor.redo()
    for kind, label in files.KINDS.items():
        imgui.same_line()
        if button(items, label):
            files.open_browser(editor, kind)
    imgui.same_line()
    imgui.set_next_item_width(110)
    views = list(STEREO_VIEWS)
    k = choose(items, "stereo", views, views.index(editor.state.stereo))
    if k is not None:
        editor.set(stereo=views[k])
    imgui.same_line()
    if button(items, "Curves"):
        curves.toggle(editor)
    imgui.same_line()
    colour_ = (1.0, 0.45, 0.4, 1.0) if editor.state.error else (0.7, 0.9, 0.7, 1.0)
    imgui.text_colored(imgui.ImVec4(*colour_), editor.state.status or f"project {editor.session.path.name}: saved")
