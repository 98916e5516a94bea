"""The package boundaries: presenter and authoring depend only on protocol (and never on each other);
protocol depends on neither, nor on GL, windows or OpenCV, and only its stimulus media reader
(`protocol/stimulus/media.py`, the one reader of the format's media both programs use) imports PyAV.

What a module imports is read from its source; what importing it loads, lazily imported front doors
and other modules' imports included, is read from `sys.modules` of a fresh interpreter."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

FORBIDDEN: dict[str, set[str]] = {
    "presenter": {"authoring"},
    "authoring": {"presenter"},
    "protocol": {"presenter", "authoring", "moderngl", "glfw", "glcontext", "av", "cv2"},
}
# Modules allowed a name their package otherwise forbids: protocol's reader of the stimulus media decodes
# with PyAV (the format is the contract, so its reader lives with it rather than once in each program).
ALLOWED: dict[str, set[str]] = {"protocol/stimulus/media.py": {"av"}}


def imported_top_level(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_imports_stay_inside_its_boundary(package: str) -> None:
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, f"no Python files found in {package}/"
    crossings = {
        path.relative_to(ROOT).as_posix(): sorted(
            imported_top_level(path) & FORBIDDEN[package] - ALLOWED.get(path.relative_to(ROOT).as_posix(), set())
        )
        for path in files
    }
    crossings = {path: names for path, names in crossings.items() if names}
    assert crossings == {}, f"{package} imports across its boundary: {crossings}"


def test_boundary_checker_sees_a_crossing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("import os\nfrom authoring.model import Hand\nimport moderngl as mgl\n", encoding="utf-8")
    assert imported_top_level(bad) == {"os", "authoring", "moderngl"}


def test_only_the_media_reader_of_protocol_imports_av() -> None:
    users = sorted(
        path.relative_to(ROOT).as_posix()
        for path in (ROOT / "protocol").rglob("*.py")
        if "av" in imported_top_level(path)
    )
    assert users == ["protocol/stimulus/media.py"]
    assert all((ROOT / path).is_file() for path in ALLOWED)


def test_presenter_core_is_pure() -> None:
    pure_forbidden = {"moderngl", "glfw", "glcontext", "zmq", "av", "cv2", "authoring"}
    files = sorted((ROOT / "presenter" / "core").rglob("*.py"))
    crossings = {str(p.relative_to(ROOT)): sorted(imported_top_level(p) & pure_forbidden) for p in files}
    assert {p: n for p, n in crossings.items() if n} == {}


def loaded_by(statement: str) -> set[str]:
    """The top-level names in `sys.modules` of a fresh interpreter after it runs `statement`."""
    report = "import json, sys; print(json.dumps(sorted({name.split('.')[0] for name in sys.modules})))"
    done = subprocess.run(
        [sys.executable, "-c", f"{statement}\n{report}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout))


# What a controller that only speaks the wire, and the presenter's pure core, must not pay for.
LIGHT_IMPORTS: dict[str, set[str]] = {
    "import protocol; import protocol.wire": {"av", "zmq", "cv2", "numpy"},
    "import presenter.core": {"moderngl", "glfw", "glcontext", "zmq", "av", "cv2", "numpy", "authoring"},
}


@pytest.mark.parametrize("statement", sorted(LIGHT_IMPORTS))
def test_importing_loads_none_of_the_heavy_libraries(statement: str) -> None:
    assert sorted(loaded_by(statement) & LIGHT_IMPORTS[statement]) == []


def test_the_loaded_check_sees_a_heavy_import() -> None:
    assert {"numpy", "zmq"} <= loaded_by(
        "import protocol.stimulus; protocol.PresenterClient; protocol.stimulus.tight_planes"
    )
