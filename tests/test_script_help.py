"""The scripts of benchmarks/ and scripts/ take options as the commands do (protocol.util.command_line's
`script_parser`): a --help with examples that run the script, a bad option refused in one line with exit
status 1, and, for every benchmark, --json for one JSON object.

All of them run in one fresh interpreter (each as `__main__`, as `python benchmarks/NAME.py` runs it),
so that the libraries they import are loaded once."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(
    path.relative_to(ROOT).as_posix()
    for folder in ("benchmarks", "scripts")
    for path in (ROOT / folder).glob("*.py")
    if 'if __name__ == "__main__":' in path.read_text(encoding="utf-8")
)
RUNNER = """
import contextlib, io, json, runpy, sys
results = {}
for path in sys.argv[1:]:
    for case, argv in (("help", ["--help"]), ("bad", ["--no-such-option"])):
        out, err, code = io.StringIO(), io.StringIO(), None
        sys.argv = [path, *argv]
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                runpy.run_path(path, run_name="__main__")
            except SystemExit as exc:
                code = exc.code
        results[path + " " + case] = [code, out.getvalue(), err.getvalue()]
print(json.dumps(results))
"""


@pytest.fixture(scope="module")
def runs() -> dict[str, list[object]]:
    """'<script> help' / '<script> bad' -> [exit code, stdout, stderr] of `--help` and of a bad option."""
    done = subprocess.run(
        [sys.executable, "-c", RUNNER, *SCRIPTS], cwd=ROOT, capture_output=True, text=True, timeout=600, check=False
    )
    assert done.returncode == 0, done.stderr[-3000:]
    results: dict[str, list[object]] = json.loads(done.stdout.splitlines()[-1])
    return results


def test_the_scripts_are_found() -> None:
    assert {"benchmarks/latency.py", "benchmarks/codec.py", "scripts/demo.py"} <= set(SCRIPTS)
    assert len(SCRIPTS) >= 10


@pytest.mark.parametrize("script", SCRIPTS)
def test_help_has_examples_that_run_the_script(script: str, runs: dict[str, list[object]]) -> None:
    code, out, _ = runs[f"{script} help"]
    assert code == 0 and isinstance(out, str)
    assert out.startswith(f"usage: {script}") and "options:" in out
    examples = out.split("\nexamples:\n", 1)[1].splitlines() if "\nexamples:\n" in out else []
    assert examples, f"{script} --help shows no examples"
    assert all(script in line for line in examples if line.strip()), examples
    if script.startswith("benchmarks/"):
        assert "--json" in out and "one JSON object" in " ".join(out.split())


@pytest.mark.parametrize("script", SCRIPTS)
def test_a_bad_option_is_one_line_and_status_1(script: str, runs: dict[str, list[object]]) -> None:
    code, out, err = runs[f"{script} bad"]
    assert (code, out) == (1, "")
    assert isinstance(err, str) and len(err.splitlines()) == 1
    assert err.startswith(f"{script}: unrecognized arguments: --no-such-option")
