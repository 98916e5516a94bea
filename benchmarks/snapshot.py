"""Benchmark: a quick look at one frame of a long stimulus (`presenter snapshot`, `presenter inspect`).

A 60 s test-pattern stimulus (50 fps, 768x288 per eye, M-JPEG, separate files: 3000 frames per eye)
is written into a temporary catalog; then, each in its own process, as a user runs them:

- `presenter snapshot STIMULUS --frame N` for the first frame, the middle one and the last one;
- `presenter inspect STIMULUS`;
- the baseline: a process that imports the same libraries (PyAV, numpy, the presenter's decoder) and
  decodes the first frame of both eyes' files, nothing else.

Each command's wall time (best of `--repeats`) and peak memory (the child's maximum RSS) are printed,
with the ratio of each to the baseline. The target: a snapshot of any frame takes about the time
and memory of decoding one frame (ratio to the first frame's snapshot near 1, whatever the frame),
not that of the whole stimulus.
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
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from protocol.util.command_line import add_json_option, number_in, positive_int, script_parser  # noqa: E402

BASELINE = """
import sys
from pathlib import Path
import av
import numpy as np
from presenter.media.decode import open_stimulus
for name in sys.argv[1:]:
    with av.open(name) as container:
        frame = next(container.decode(video=0))
        np.asarray(frame.to_ndarray(format="rgb24"))
"""


def _timed(argv: list[str]) -> tuple[float, int]:
    """Wall seconds and the child's peak RSS (bytes) of one command; SystemExit if it fails."""
    started = time.perf_counter()
    process = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    seconds = time.perf_counter() - started
    stderr = process.stderr.read().decode() if process.stderr else ""
    if status != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({status}): {stderr[-2000:]}")
    return seconds, usage.ru_maxrss * 1024


def _best(argv: list[str], repeats: int) -> tuple[float, int]:
    runs = [_timed(argv) for _ in range(repeats)]
    return min(seconds for seconds, _ in runs), max(rss for _, rss in runs)


def main(argv: list[str] | None = None) -> int:
    parser = script_parser(
        __file__,
        description=__doc__.splitlines()[0],
        examples=[
            ".venv/bin/python benchmarks/snapshot.py             # the 60 s stimulus",
            ".venv/bin/python benchmarks/snapshot.py --quick     # a 10 s stimulus, one repeat",
            ".venv/bin/python benchmarks/snapshot.py --json      # one JSON object instead of the table",
        ],
    )
    parser.add_argument("--seconds", type=number_in(1, 3600, "seconds"), default=60.0,
                        help="stimulus length (default 60)")  # fmt: skip
    parser.add_argument("--repeats", type=positive_int, default=3, help="runs of each command; the best time is kept")
    parser.add_argument("--quick", action="store_true", help="a 10 s stimulus, one run of each")
    add_json_option(parser, "print one JSON object instead of the table")
    args = parser.parse_args(argv)
    seconds, repeats = (10.0, 1) if args.quick else (args.seconds, args.repeats)
    fps, frames = 50, round(seconds * 50)
    python = sys.executable
    with tempfile.TemporaryDirectory(prefix="snapshot-bench-") as tmp:
        catalog = Path(tmp) / "catalog"
        sys.stderr.write(f"writing a {seconds:g} s stimulus ({frames} frames per eye)...\n")
        made = subprocess.run(
            [python, "-m", "authoring", "testpattern", "--catalog", str(catalog), "--id", "long",
             "--frames-per-eye", str(frames), "--fps", str(fps), "--size", "768x288"],
            cwd=ROOT, capture_output=True, text=True, check=False,
        )  # fmt: skip
        if made.returncode != 0:
            raise SystemExit(f"authoring testpattern failed: {made.stderr[-2000:]}")
        media = sorted(str(p) for p in catalog.glob("long*.mkv"))
        out = Path(tmp) / "shots"
        snapshot = [python, "-m", "presenter", "snapshot", "long", "--catalog", str(catalog), "--rig", "offscreen",
                    "--out", str(out), "--frame"]  # fmt: skip
        rows = {
            "decode one frame (baseline)": _best([python, "-c", BASELINE, *media], repeats),
            "snapshot, first frame": _best([*snapshot, "0"], repeats),
            "snapshot, middle frame": _best([*snapshot, str(frames // 2)], repeats),
            "snapshot, last frame": _best([*snapshot, str(frames - 1)], repeats),
            "inspect": _best([python, "-m", "presenter", "inspect", "long", "--catalog", str(catalog)], repeats),
        }
    base_s, base_rss = rows["decode one frame (baseline)"]
    first_s, first_rss = rows["snapshot, first frame"]
    last_s, last_rss = rows["snapshot, last frame"]
    result = {
        "stimulus_s": seconds,
        "frames_per_eye": frames,
        "repeats": repeats,
        "rows": [
            {
                "command": name,
                "seconds": s,
                "peak_rss_mb": rss / 1e6,
                "time_vs_baseline": s / base_s,
                "rss_vs_baseline": rss / base_rss,
            }
            for name, (s, rss) in rows.items()
        ],  # fmt: skip
        "last_vs_first_time": last_s / first_s,
        "last_vs_first_rss": last_rss / first_rss,
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"snapshot benchmark: a {seconds:g} s stimulus, {frames} frames per eye, 768x288, M-JPEG; best of {repeats}")
    print(f"{'command':34} {'seconds':>8} {'peak RSS MB':>12} {'time / base':>12} {'RSS / base':>11}")
    for row in result["rows"]:
        print(f"{row['command']:34} {row['seconds']:8.2f} {row['peak_rss_mb']:12.0f} "
              f"{row['time_vs_baseline']:11.2f}x {row['rss_vs_baseline']:10.2f}x")  # fmt: skip
    met = result["last_vs_first_time"] <= 1.5 and result["last_vs_first_rss"] <= 1.2
    print(f"last frame / first frame: time {result['last_vs_first_time']:.2f}x, peak RSS "
          f"{result['last_vs_first_rss']:.2f}x (target: about one frame's cost whatever the frame, "
          f"<= 1.5x time, <= 1.2x memory): {'met' if met else 'NOT met'}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
