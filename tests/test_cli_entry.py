"""Both console scripts and `python -m` entry points exist and teach with --help."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.parametrize("package", ["presenter", "authoring"])
def test_python_m_help(package: str) -> None:
    done = subprocess.run([sys.executable, "-m", package, "--help"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert f"usage: {package}" in done.stdout


@pytest.mark.parametrize("package", ["presenter", "authoring"])
def test_no_subcommand_prints_help_and_fails(package: str) -> None:
    done = subprocess.run([sys.executable, "-m", package], capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert f"usage: {package}" in done.stderr
