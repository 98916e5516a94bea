"""Set-up time from nothing: installing uv.lock (scripts/setup.sh) against pip resolving pyproject.toml.

Each round makes two fresh clones of this checkout's HEAD, each with no .venv and an empty package
cache, and times in each the part of the set-up that differs (the Debian packages are installed
before and cost the same either way):
- `pip`: what the set-up did before the lock: `python3 -m venv .venv` and
  `.venv/bin/pip install -e '.[dev]'`, resolving pyproject.toml's ranges against the index that day;
- `lock`: `scripts/setup.sh` as the README's commands run it: venv, uv from scripts/uv-bootstrap.txt,
  the lock check and `uv sync --frozen` of exactly uv.lock.

The two run alternately in the same process and report lock / pip (target: <= 1.0, not slower).
Both download from the package index, so the figures depend on the network as much as the machine.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run by any python3: the command-line builder needs only the standard library
    sys.path.insert(0, str(ROOT))

from protocol.util.command_line import add_json_option, positive_int, script_parser  # noqa: E402


def _clone(base: Path, name: str) -> Path:
    folder = base / name
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(folder)], check=True, timeout=300)
    return folder


def _timed(argv: list[str], cwd: Path, env: dict[str, str]) -> float:
    start = time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=1800, check=False)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"setup_time: {' '.join(argv)} failed in {cwd}: {done.stderr.strip()[-2000:]}")
    return elapsed


def one_round(base: Path, round_number: int) -> dict[str, float]:
    python = os.environ.get("PYTHON", "python3")
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "UV_CACHE_DIR")}
    env |= {"PIP_NO_CACHE_DIR": "1", "UV_CACHE_DIR": str(base / f"uv-cache-{round_number}")}
    pip_clone, lock_clone = _clone(base, f"pip-{round_number}"), _clone(base, f"lock-{round_number}")
    pip_s = _timed(["bash", "-c", f"{python} -m venv .venv && .venv/bin/pip install -q -e '.[dev]'"], pip_clone, env)
    lock_s = _timed(["bash", "-c", "source scripts/setup.sh"], lock_clone, env)
    return {"pip_s": pip_s, "lock_s": lock_s}


def main(argv: list[str] | None = None) -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            "python benchmarks/setup_time.py --rounds 2    # downloads every wheel twice a round, takes minutes",
            "python benchmarks/setup_time.py --json        # one JSON object",
        ],
    )
    parser.add_argument("--rounds", type=positive_int, default=2, help="alternating rounds, 1 to 10 (default 2)")
    add_json_option(parser, "print one JSON object")
    args = parser.parse_args(argv)
    if not 1 <= args.rounds <= 10:
        parser.error(f"--rounds {args.rounds}: expected 1 to 10")
    rounds = []
    with tempfile.TemporaryDirectory(prefix="mirrorstim-setup-time-") as base:
        for number in range(args.rounds):
            rounds.append(one_round(Path(base), number))
            print(f"round {number + 1}/{args.rounds}: pip {rounds[-1]['pip_s']:.1f} s, "
                  f"lock {rounds[-1]['lock_s']:.1f} s", file=sys.stderr)  # fmt: skip
    pip_s = min(r["pip_s"] for r in rounds)
    lock_s = min(r["lock_s"] for r in rounds)
    result = {"rounds": rounds, "pip_best_s": pip_s, "lock_best_s": lock_s, "ratio": lock_s / pip_s, "target": 1.0}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"set-up from nothing (best of {args.rounds}): pip {pip_s:.1f} s, lock {lock_s:.1f} s, "
              f"lock / pip {lock_s / pip_s:.2f}x (target <= 1.0: {'met' if lock_s <= pip_s else 'NOT met'})")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
