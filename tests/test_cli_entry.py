"""Both console scripts and `python -m` entry points exist and teach with --help."""

from __future__ import annotations

import argparse
import importlib
import re
import subprocess
import sys
from pathlib import Path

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


@pytest.mark.parametrize("package", ["presenter", "authoring"])
def test_readme_lists_every_subcommand(package: str) -> None:
    """README names each console script's subcommands after `.venv/bin/NAME --help`: keep it true."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    match = re.search(rf"`\.venv/bin/{package} --help` \(([^)]*)\)", readme)
    assert match is not None, f"README.md no longer lists the {package} subcommands after `.venv/bin/{package} --help`"
    listed = {name.strip() for name in " ".join(match.group(1).split()).split(",")}
    parser = importlib.import_module(f"{package}.cli").build_parser()
    (subparsers,) = [action for action in parser._actions if isinstance(action, argparse._SubParsersAction)]
    assert listed == set(subparsers.choices)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["presenter", "serve", "--rig", "offscreen", "--catalog", ".", "--bogus"],
            "presenter: unrecognized arguments: --bogus",
        ),
        (["authoring", "render", "--frame", "many"], "authoring render: argument --frame: invalid"),
        (["authoring", "nonsense"], "authoring: argument COMMAND: invalid choice: 'nonsense'"),
    ],
)
def test_a_bad_option_is_one_line_and_exit_1(argv: list[str], message: str) -> None:
    done = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, check=False)
    assert done.returncode == 1 and done.stderr.startswith(message), done.stderr
    assert done.stderr.count("\n") == 1 and "usage:" not in done.stderr
