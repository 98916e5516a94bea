"""The locked environment (docs/design.md, "The locked environment"): uv.lock agrees with pyproject.toml,
the set-up's lock check refuses an edited dependency without a refreshed lock and names the fix, and
the pins that live outside the lock (uv's bootstrap, the build backend, the Python) are the lock's."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
UV = Path(sys.executable).parent / "uv"
LOCK_FILES = ("pyproject.toml", "uv.lock", ".python-version", "scripts/lib.sh", "scripts/uv-bootstrap.txt")


def locked_versions() -> dict[str, str]:
    lock = tomllib.loads((ROOT / "uv.lock").read_text(encoding="utf-8"))
    return {package["name"]: package.get("version", "") for package in lock["package"]}


def check_lock(folder: Path) -> subprocess.CompletedProcess[str]:
    """scripts/lib.sh's check_lock (what scripts/test.sh runs first), run in `folder`."""
    return subprocess.run(["bash", "-c", "source scripts/lib.sh && check_lock"], cwd=folder, capture_output=True,
                          text=True, timeout=120, check=False, stdin=subprocess.DEVNULL)  # fmt: skip


@pytest.fixture
def lock_copy(tmp_path: Path) -> Path:
    """A folder with copies of the lock's files and this environment's uv in .venv/bin."""
    if not UV.is_file():
        pytest.fail(f"no uv beside {sys.executable}: scripts/setup.sh installs it (the setup group)", pytrace=False)
    folder = tmp_path / "checkout"
    for name in LOCK_FILES:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, folder / name)
    (folder / ".venv" / "bin").mkdir(parents=True)
    (folder / ".venv" / "bin" / "uv").symlink_to(UV)
    return folder


def test_the_committed_lock_matches_pyproject(lock_copy: Path) -> None:
    done = check_lock(lock_copy)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ('"numpy>=2.4",', '"numpy>=2.4",\n    "requests>=2.0",'),  # a dependency added
        ('"numpy>=2.4",', '"numpy>=2.4,<2.4.6",'),  # a bound that the locked version no longer meets
        ('"pytest>=9.2",', '"pytest>=9.2",\n    "tox>=4",'),  # a dev tool added
    ],
)
def test_an_edited_dependency_without_a_refreshed_lock_fails_naming_the_fix(
    lock_copy: Path, old: str, new: str
) -> None:
    pyproject = lock_copy / "pyproject.toml"
    text = pyproject.read_text(encoding="utf-8")
    assert old in text
    pyproject.write_text(text.replace(old, new, 1), encoding="utf-8")
    done = check_lock(lock_copy)
    assert done.returncode == 1
    last = done.stderr.strip().splitlines()[-1]
    assert last == (
        "mirrorstim: uv.lock does not match pyproject.toml (uv's reason above): "
        "refresh it with 'bash scripts/lock.sh' and commit both"
    )


def test_the_bootstrap_installs_the_locked_uv_with_the_locks_hashes() -> None:
    exported = subprocess.run([str(UV), "export", "--frozen", "--quiet", "--only-group", "setup", "--no-emit-project",
                               "--format", "requirements-txt"], cwd=ROOT, capture_output=True, text=True, timeout=120,
                              check=False, stdin=subprocess.DEVNULL, env=dict(os.environ, UV_OFFLINE="1"))  # fmt: skip
    assert exported.returncode == 0, exported.stderr
    body = (ROOT / "scripts" / "uv-bootstrap.txt").read_text(encoding="utf-8")
    assert body.split("\n", 2)[2] == exported.stdout.split("\n", 2)[2], "run: bash scripts/lock.sh"
    versions = locked_versions()
    assert f"uv=={versions['uv']} " in body and f"setuptools=={versions['setuptools']} " in body
    assert body.count("--hash=sha256:") >= 10  # every uv wheel of the release, so pip checks the one it picks


def test_pins_outside_the_lock_are_the_locks() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    versions = locked_versions()
    assert project["build-system"]["requires"] == [f"setuptools=={versions['setuptools']}"]
    assert project["tool"]["uv"]["required-version"] == f"=={versions['uv']}"
    assert f"uv=={versions['uv']}" in project["dependency-groups"]["setup"]
    minor = (ROOT / ".python-version").read_text(encoding="utf-8").strip()
    assert re.fullmatch(r"3\.\d+", minor)
    major, minor_number = minor.split(".")
    assert project["project"]["requires-python"] == f">={minor},<{major}.{int(minor_number) + 1}"
    assert f"{sys.version_info.major}.{sys.version_info.minor}" == minor  # the suite runs on the pinned Python


def test_the_environment_is_exactly_the_lock() -> None:
    done = subprocess.run([str(UV), "pip", "list", "--python", sys.executable, "--format", "freeze"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=False, stdin=subprocess.DEVNULL)  # fmt: skip
    assert done.returncode == 0, done.stderr
    installed = dict(line.split("==", 1) for line in done.stdout.split() if "==" in line)
    versions = locked_versions()
    for name in ("numpy", "scipy", "moderngl", "av", "pyzmq", "mypy", "ruff", "pytest", "setuptools", "uv"):
        assert installed[name] == versions[name], name
