"""The examples a lab copies, run against a served presenter: they must work as written.

The Python controllers run as child processes with the served endpoints; the C controller is built
with the system compiler and libzmq (the test command's set-up installs libzmq's headers) and run too,
and the Octave one runs in GNU Octave with octave-zeromq (the set-up installs both on Debian). On
success every one prints nothing on stderr: a lab's script that logs stderr must not fill with noise.
"""

from __future__ import annotations

import csv
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.e2e.served import ServedPresenter
from tests.facilities import OCTAVE_ARGS, c_toolchain, octave_zeromq
from tests.presenter.service.catalog_files import STIMULI

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServedPresenter]:
    presenter = ServedPresenter.paced(tmp_path_factory.mktemp("examples"))
    try:
        yield presenter
    finally:
        presenter.kill()


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, capture_output=True, text=True, check=False, timeout=300, cwd=cwd)


def test_the_minimal_controller_plays_a_trial(served: ServedPresenter, tmp_path: Path) -> None:
    done = _run([sys.executable, str(ROOT / "examples" / "controller_minimal.py"), "tp30",
                 "--commands", served.commands, "--events", served.events], tmp_path)  # fmt: skip
    assert (done.returncode, done.stderr) == (0, "")
    assert "trial-1: onset at" in done.stdout and "completed" in done.stdout


def test_the_trial_list_controller_writes_its_results(served: ServedPresenter, tmp_path: Path) -> None:
    trials = tmp_path / "trials.csv"
    trials.write_text(
        "trial_id,stimulus,delay_s,dim_after_s\na1,tp30,0.1,\na2,tp60,0.1,0.02\na3,tp30,0.2,\n", encoding="utf-8"
    )
    done = _run([sys.executable, str(ROOT / "examples" / "controller_trials.py"), str(trials), "--out", "results.csv",
                 "--commands", served.commands, "--events", served.events], tmp_path)  # fmt: skip
    assert (done.returncode, done.stderr) == (0, "")
    with (tmp_path / "results.csv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["trial_id"] for row in rows] == ["a1", "a2", "a3"]
    for row in rows:
        assert row["reason"] == "completed"
        frames = STIMULI[row["stimulus"]][0]
        shown, missed = int(row["frames_shown"]), int(row["missed_refreshes"])
        assert shown == frames if missed == 0 else 1 <= shown <= frames  # a missed refresh may drop a frame, reported
        assert float(row["t_onset_local"]) > float(row["t_trigger_local"])


REFUSED = "tp25"  # 25 fps on the 60 Hz rig: 60 / 25 is not a whole number of refreshes, so `arm` is refused


@pytest.mark.parametrize(
    ("example", "argv"),
    [
        ("controller_minimal.py", [REFUSED]),
        ("controller_trials.py", ["TRIALS", "--out", "results.csv"]),
        ("controller_demo.py", ["--stimuli", REFUSED, "--trials", "1", "--out", "results.json"]),
    ],
)
def test_a_refused_command_is_one_line_and_exit_status_1_never_a_traceback(
    served: ServedPresenter, tmp_path: Path, example: str, argv: list[str]
) -> None:
    trials = tmp_path / "trials.csv"
    trials.write_text(f"trial_id,stimulus,delay_s,dim_after_s\nr1,{REFUSED},0,\n", encoding="utf-8")
    argv = [str(trials) if arg == "TRIALS" else arg for arg in argv]
    done = _run([sys.executable, str(ROOT / "examples" / example), *argv,
                 "--commands", served.commands, "--events", served.events], tmp_path)  # fmt: skip
    assert done.returncode == 1, (done.stdout, done.stderr)
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1, done.stderr
    line = done.stderr.strip()
    assert "refused 'arm'" in line and "25" in line and "60" in line, line
    assert not (tmp_path / "results.csv").exists() and not (tmp_path / "results.json").exists()


def test_the_shipped_trial_list_has_the_columns_the_controller_reads() -> None:
    with (ROOT / "examples" / "trials.csv").open(encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        assert reader.fieldnames == ["trial_id", "stimulus", "delay_s", "dim_after_s"]
        assert all(float(row["delay_s"]) >= 0 for row in reader)


def test_the_c_controller_builds_and_plays_a_trial(served: ServedPresenter, tmp_path: Path) -> None:
    compiler = c_toolchain()
    binary = tmp_path / "controller"
    built = _run([compiler, "-std=c99", "-Wall", "-Werror", str(ROOT / "examples" / "c" / "controller.c"),
                  "-o", str(binary), "-lzmq"], tmp_path)  # fmt: skip
    assert built.returncode == 0, built.stderr
    done = _run([str(binary), served.commands, served.events, "tp30"], tmp_path)
    assert (done.returncode, done.stderr) == (0, ""), done.stdout  # its hello handshake's polls are not errors
    assert '"trial_id":"c-1"' in done.stdout and '"reason":"completed"' in done.stdout


def _octave(served: ServedPresenter, stimulus: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    call = f"mirrorstim_trial('{served.commands}', '{served.events}', '{stimulus}');"
    return _run([octave_zeromq(), *OCTAVE_ARGS, "--path", str(ROOT / "examples" / "octave"), "--eval", call], cwd)


def test_the_octave_controller_plays_the_matlab_examples_trial(served: ServedPresenter, tmp_path: Path) -> None:
    done = _octave(served, "tp30", tmp_path)
    assert (done.returncode, done.stderr) == (0, ""), done.stdout
    assert done.stdout == f"trial octave-1: {STIMULI['tp30'][0]} frames shown, 0 missed refreshes, completed\n" or (
        done.stdout.startswith("trial octave-1: ")
        and done.stdout.endswith(" completed\n")  # a missed refresh, reported
    )
    ends = [row for row in _logged(served) if row["trial_id"] == "octave-1"]
    assert [(row["controller"], row["trial_type"], row["reason"]) for row in ends] == [
        ("octave-controller", "tp30", "completed")
    ]


def test_a_refusal_stops_the_octave_controller_with_its_message(served: ServedPresenter, tmp_path: Path) -> None:
    done = _octave(served, REFUSED, tmp_path)
    assert done.returncode == 1 and done.stdout == ""
    first = done.stderr.splitlines()[0]
    assert first.startswith("error: arm refused (bad_rate): ") and "25" in first and "60" in first, done.stderr


def _logged(served: ServedPresenter) -> list[dict[str, str]]:
    """The served session's events.tsv so far (a trial's row is on disk before its trial.end goes out)."""
    with served.log_path.open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle, delimiter="\t"))
