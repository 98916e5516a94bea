"""Benchmark: what a controller pays to import the wire protocol (`import protocol; import protocol.wire`).

Each round starts a fresh interpreter per checkout, with that checkout first on sys.path, and times
the import statement alone (the interpreter's own start is not counted); it reports the median over
the rounds, the modules the import loaded and which of the heavy libraries among them (PyAV, numpy,
ZeroMQ, OpenCV). With --root the same is measured for another checkout in the same rounds, alternating,
and the ratio of the medians is given (the machine may be shared: only the ratio compares).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from protocol.util.command_line import add_json_option, positive_int, script_parser  # noqa: E402

STATEMENT = "import protocol; import protocol.wire"
HEAVY = ("av", "cv2", "numpy", "zmq")
# One measurement: the checkout first on sys.path, the statement timed, then what it loaded.
CHILD = (
    "import json, sys, time; sys.path.insert(0, sys.argv[1]); started = time.perf_counter(); exec(sys.argv[2]); "
    "seconds = time.perf_counter() - started; tops = {name.split('.')[0] for name in sys.modules}; "
    "print(json.dumps({'seconds': seconds, 'modules': len(sys.modules), 'heavy': sorted(tops & set(sys.argv[3:]))}))"
)


def measure_once(root: Path) -> dict[str, Any]:
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(root.resolve()), STATEMENT, *HEAVY],
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"importing the protocol of {root} failed: {done.stderr[-2000:]}")
    result: dict[str, Any] = json.loads(done.stdout)
    return result


def measure(roots: dict[str, Path], rounds: int) -> dict[str, Any]:
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in roots}
    for _ in range(rounds):
        for name, root in roots.items():
            runs[name].append(measure_once(root))
    return {
        name: {
            "root": str(roots[name]),
            "median_ms": round(statistics.median(run["seconds"] for run in found) * 1e3, 2),
            "modules": found[-1]["modules"],
            "heavy": found[-1]["heavy"],
        }
        for name, found in runs.items()
    }


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/import_cost.py                      # this checkout",
            ".venv/bin/python benchmarks/import_cost.py --root /tmp/before   # against another checkout",
            ".venv/bin/python benchmarks/import_cost.py --rounds 30 --json   # one JSON object",
        ],
    )
    parser.add_argument("--root", type=Path, metavar="DIR", help="also measure the checkout in DIR (the baseline)")
    parser.add_argument("--rounds", type=positive_int, default=15, help="fresh interpreters per checkout (default 15)")
    add_json_option(parser, "print one JSON object instead of the lines")
    args = parser.parse_args()
    roots = {"this checkout": ROOT} if args.root is None else {"baseline": args.root, "this checkout": ROOT}
    figures = measure(roots, args.rounds)
    result: dict[str, Any] = {"statement": STATEMENT, "rounds": args.rounds, "checkouts": figures}
    if args.root is not None:
        result["ratio"] = round(figures["this checkout"]["median_ms"] / figures["baseline"]["median_ms"], 3)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{STATEMENT}: median of {args.rounds} fresh interpreters")
    for name, figure in figures.items():
        heavy = ", ".join(figure["heavy"]) or "none"
        print(f"  {name} ({figure['root']}): {figure['median_ms']} ms, {figure['modules']} modules, heavy: {heavy}")
    if "ratio" in result:
        print(f"  this checkout / baseline: {result['ratio']}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
