"""The docs name only what exists: every module path and dotted name in the pages is in the tree.

A page names code in two ways, and both are checked against the repository as it is:

- a path under one of the repository's folders (`presenter/gpu/compositor.py`, `authoring/workbench/`,
  `rigs/offscreen.toml`): the file or folder must exist;
- a dotted name under one of the packages (`presenter.rig.load_rig`, `protocol.client.PresenterClient`,
  `presenter.core.PresenterCore.plan`): its longest importable prefix is imported and the rest must be
  attributes of it (a dataclass's fields count).

The pages are README.md, docs/ (every page, recursively) and protocol/PROTOCOL.md. What a reader is
told to create (a rig of their own, a scratch folder) is not under those folders, so it is not taken
for a name of the tree.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = tuple(
    sorted(
        str(p.relative_to(ROOT))
        for p in (ROOT / "README.md", ROOT / "protocol" / "PROTOCOL.md", *(ROOT / "docs").rglob("*.md"))
    )
)
PACKAGES = ("protocol", "presenter", "authoring")
FOLDERS = (*PACKAGES, "tests", "benchmarks", "scripts", "examples", "rigs", "docs")

# A path: one of the folders (after any `../` of a relative link), then path segments; a dotted name: a
# package, then identifiers. Neither may follow a character that would make it part of a longer word,
# path or URL.
_PATH = re.compile(rf"(?<![\w./-])(?:\.\./)*((?:{'|'.join(FOLDERS)})/[\w./-]*)")
_DOTTED = re.compile(rf"(?<![\w./-])(?:{'|'.join(PACKAGES)})(?:\.[A-Za-z_]\w*)+")
_FENCE = re.compile(r"^```.*?^```", re.MULTILINE | re.DOTALL)
_IMPORT = re.compile(r"^\s*(?:from\s+(\S+)\s+import\s+([\w, ]+)|import\s+(\S+))", re.MULTILINE)
# `presenter.key`, `lab.toml`: file names that start like a package are not dotted names.
_FILE_SUFFIXES = frozenset({"key", "key_secret", "toml", "json", "md", "py", "tsv", "csv", "png", "mkv", "txt"})


def names_in(text: str) -> tuple[set[str], set[str]]:
    """The repository paths and the dotted names that `text` mentions.

    In prose every dotted name counts; in a fenced block (code, where `presenter` may be a variable
    holding a client) only what its import statements import.
    """
    paths = {match.rstrip(".,:;)") for match in _PATH.findall(text)}
    prose = _FENCE.sub("", text)
    dotted = {name for name in _DOTTED.findall(prose) if name.rsplit(".", 1)[1] not in _FILE_SUFFIXES}
    for block in _FENCE.findall(text):
        for module, imported, plain in _IMPORT.findall(block):
            if plain:
                dotted.add(plain)
            elif module.split(".")[0] in PACKAGES:
                dotted.update(f"{module}.{name.strip()}" for name in imported.split(",") if name.strip())
    return {path for path in paths if path}, {name for name in dotted if name.split(".")[0] in PACKAGES}


def _resolves(dotted: str) -> bool:
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attribute in parts[cut:]:
            if hasattr(obj, attribute):
                obj = getattr(obj, attribute)
            elif dataclasses.is_dataclass(obj) and attribute in {f.name for f in dataclasses.fields(obj)}:
                return attribute == parts[-1]  # a field's value has no attributes to look further into
            elif isinstance(obj, type) and attribute in getattr(obj, "__annotations__", {}):
                return attribute == parts[-1]
            else:
                return False
        return True
    return False


def missing(text: str) -> list[str]:
    """What `text` names that the repository does not have, sorted."""
    paths, dotted = names_in(text)
    absent = [path for path in paths if not (ROOT / path).exists()]
    absent += [name for name in dotted if not _resolves(name)]
    return sorted(absent)


@pytest.mark.parametrize("page", PAGES)
def test_every_module_path_and_dotted_name_of_the_page_exists(page: str) -> None:
    text = (ROOT / page).read_text(encoding="utf-8")
    assert missing(text) == [], f"{page} names what the tree does not have"


def test_a_planted_bad_name_is_caught() -> None:
    text = (
        "The rig's fields are in `presenter.rig_fields`; the pass is `presenter/gpu/compositor.py`,\n"
        "drawn by `presenter/gpu/no_such_pass.py`; `presenter.rig.load_rig` reads a rig and\n"
        "`protocol.client.PresenterClient.no_such_call` is not a method; `authoring/workbench/` holds the GUI.\n"
    )
    assert missing(text) == [
        "presenter.rig_fields",
        "presenter/gpu/no_such_pass.py",
        "protocol.client.PresenterClient.no_such_call",
    ]


def test_names_are_taken_whole_and_code_counts_only_its_imports() -> None:
    text = (
        "See https://example.org/docs/x.md, [it](../protocol/PROTOCOL.md), presenter.core. and `presenter.key`.\n"
        "```python\n"
        "from protocol.client import PresenterClient, ClientKeys\n"
        "presenter = PresenterClient()\n"
        "presenter.sync_time(n=16)\n"
        "```\n"
    )
    paths, dotted = names_in(text)
    assert paths == {"protocol/PROTOCOL.md"}
    assert dotted == {"presenter.core", "protocol.client.PresenterClient", "protocol.client.ClientKeys"}
