"""Opening a movie, a model or a calibration object from inside the window: an in-window file browser.

The toolbar's *Open movie*, *Open model* and *Open object* show the browser in place of the eye views, in
the project's folder: a path field, `..`, the folder's sub-folders and its files of that kind
(`authoring.workbench.browser`). *Open file* loads the chosen one:

- a movie (a movie file or a manifest) becomes the project's source (`authoring project source`):
  the window then shows it (`Editor` reopens the decoder when the source changes, undo included);
- a model becomes the one the keys pose (`authoring keyframes model`);
- a calibration object replaces the point list of the calibration mode (`--object`; it is not in
  the project, so undo leaves it).
"""

from __future__ import annotations

from pathlib import Path

from imgui_bundle import imgui

from authoring.errors import AuthoringError
from authoring.project import Project
from authoring.workbench import actions, posing
from authoring.workbench.browser import FileKind, list_folder
from authoring.workbench.gui.editor import Editor
from authoring.workbench.gui.widgets import button, record
from authoring.workbench.target import read_object

__all__ = ["KINDS", "draw", "open_browser"]

KINDS: dict[FileKind, str] = {"movie": "Open movie", "model": "Open model", "object": "Open object"}


def open_browser(editor: Editor, kind: FileKind) -> None:
    folder = editor.session.path.resolve().parent
    editor.set(browsing=kind, browse_path=str(folder))


def _stored(editor: Editor, path: Path) -> str:
    """A chosen file as the project stores it: relative to the project's folder when inside it."""
    base = editor.session.path.resolve().parent
    path = path.resolve()
    return path.relative_to(base).as_posix() if path.is_relative_to(base) else str(path)


def _open(editor: Editor, kind: FileKind, path: Path) -> None:
    where = _stored(editor, path)
    if kind == "object":
        try:
            editor.target = read_object(path)
        except AuthoringError as exc:
            editor.say(f"calibration object: {exc}", error=True)
            return
        editor.set(point=0, browsing=None)
        editor.say(f"calibration object {path.name}: {len(editor.target.names)} points")
        return
    if kind == "model":
        changed = editor.commit(f"model {where}", lambda p: posing.with_model(p, where, editor.session.path))
    else:

        def source(p: Project) -> Project:
            found, movie = actions.source_for(where, project_path=editor.session.path)
            movie.close()
            return p.with_source(found)

        changed = editor.commit(f"source movie {where}", source)
    if changed:
        editor.set(browsing=None)


def _body(editor: Editor, kind: FileKind) -> None:
    items, state = editor.layout.items, editor.state
    imgui.set_next_item_width(-1)
    changed, typed = imgui.input_text("##browser_path", state.browse_path)
    record(items, "browser path")
    if changed:
        editor.set(browse_path=typed)
    here = Path(state.browse_path)
    folder = here if here.is_dir() else here.parent
    listing = list_folder(folder, kind)
    if button(items, "Up a folder"):
        editor.set(browse_path=str(folder.parent))
    imgui.same_line()
    if button(items, "Open file", enabled=here.is_file()):
        _open(editor, kind, here)
    imgui.same_line()
    if button(items, "Close browser"):
        editor.set(browsing=None)
    if listing.error is not None:
        imgui.text_colored(imgui.ImVec4(1.0, 0.45, 0.4, 1.0), listing.error)
    imgui.begin_child("entries", (0, 0), imgui.ChildFlags_.borders)
    for name in listing.folders:
        if imgui.selectable(f"{name}/##folder_{name}", False)[0]:
            editor.set(browse_path=str(folder / name))
        record(items, f"folder {name}")
    for name in listing.files:
        if imgui.selectable(f"{name}##file_{name}", here.name == name)[0]:
            editor.set(browse_path=str(folder / name))
        record(items, f"file {name}")
    if listing.left_out:
        imgui.text(f"... and {listing.left_out} more (type the path)")
    imgui.end_child()


def draw(editor: Editor) -> bool:
    """The browser in place of the eye views while one is open (False: none is)."""
    kind = editor.state.browsing
    if kind is None:
        return False
    imgui.text(f"{KINDS[kind]}: choose a file, then Open file")
    _body(editor, kind)
    return True
