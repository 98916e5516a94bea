"""Benchmark: rendering a scene in stereo into a stimulus, against the simplest loop doing the same work.

The scene is `authoring render --example`'s: the default skinned right hand reaching for and grasping
the ball, two calibrated cameras, 768x288 per eye, 4x MSAA, M-JPEG, drawn offscreen (moderngl on EGL;
llvmpipe here). Two loops draw the same prepared scene's frames:

- *ours*: `render_stimulus`, the code `authoring render` runs (the stimulus in a catalog, checksums
  decoded back from the written file, manifest);
- *minimal*: `benchmarks/render_minimal.py`, the loop one writes first (the hand posed on the CPU
  and uploaded per pair, Lambert shading, a 4x MSAA framebuffer per eye, resolve, read-back, M-JPEG
  in a second thread; no linear light, no checksums).

Start-up (context, shaders, encoder, the first frames) is excluded: each loop renders frames
0:--frames and 0:--short, and the rate is the extra frames over the extra seconds. The loops
alternate (their order flips every repeat), over a colour and over a recorded 768x288 background
movie (a test-pattern stimulus decoded frame for frame behind the render). Reported per case: the
median pairs per second of each loop and their spread over --repeat runs, the median of the
per-repeat ratios ours / minimal with its spread, CPU milliseconds per pair (the process' user and
system time, extra frames only: less swayed by other jobs than the wall clock), ours' stage shares
and the load average before and after.
"""

from __future__ import annotations

import dataclasses
import json
import os
import resource
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from authoring.export import write_stimulus  # noqa: E402
from authoring.render.example import write_example_scene  # noqa: E402
from authoring.render.job import RenderJob, prepare  # noqa: E402
from authoring.render.pipeline import StageSeconds, render_stimulus  # noqa: E402
from authoring.render.scene import load_scene  # noqa: E402
from benchmarks.render_minimal import render_minimal  # noqa: E402
from protocol.testpattern import iter_stereo_frames  # noqa: E402
from protocol.util.command_line import add_json_option, positive_int, script_parser  # noqa: E402

TARGET_PAIRS_PER_S = 100.0
TARGET_RATIO = 1.0
AIM_RATIO = 1.5


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _job(folder: Path, frames: int, background: bool) -> RenderJob:
    scene = load_scene(write_example_scene(folder / f"scene-{int(background)}", frames=frames))
    if background:
        output = dataclasses.replace(
            scene.output, background_stimulus="recording", background_catalog=folder / "recording"
        )
        scene = dataclasses.replace(scene, output=output)
    return prepare(scene)


def _timed(run: Callable[[int], StageSeconds | None], frames: int) -> tuple[float, float, StageSeconds | None]:
    started, cpu = time.perf_counter(), _cpu_s()
    stages = run(frames)
    return time.perf_counter() - started, _cpu_s() - cpu, stages


def run_case(folder: Path, frames: int, short: int, background: bool, repeat: int) -> dict[str, Any]:
    job = _job(folder, frames, background)
    movie = folder / "recording" / "recording.mkv" if background else None

    def ours(count: int) -> StageSeconds:
        catalog = folder / "ours"
        shutil.rmtree(catalog, ignore_errors=True)
        return render_stimulus(job, catalog=catalog, stimulus_id="grasp", frames=(0, count)).stages

    def minimal(count: int) -> None:
        render_minimal(job, 0, count, folder / "minimal.mkv", movie)

    loops = {"ours": ours, "minimal": minimal}
    rates: dict[str, list[float]] = {name: [] for name in loops}
    cpu_ms: dict[str, list[float]] = {name: [] for name in loops}
    stages: list[StageSeconds] = []
    seconds_long: list[float] = []
    for run in range(repeat):
        for name in list(loops) if run % 2 == 0 else list(loops)[::-1]:
            wall_long, cpu_long, staged = _timed(loops[name], frames)
            wall_short, cpu_short, _ = _timed(loops[name], short)
            rates[name].append((frames - short) / (wall_long - wall_short))
            cpu_ms[name].append(1e3 * (cpu_long - cpu_short) / (frames - short))
            if staged is not None:
                stages.append(staged)
                seconds_long.append(wall_long)
    ratios = [a / b for a, b in zip(rates["ours"], rates["minimal"], strict=True)]
    shares = {
        stage: round(statistics.median(getattr(s, stage) / t for s, t in zip(stages, seconds_long, strict=True)), 3)
        for stage in ("draw", "read_back", "encode", "checksums", "waiting_for_background")
    }
    return {
        "background": "recorded movie" if background else "colour",
        "pairs_per_second": {name: round(statistics.median(r), 1) for name, r in rates.items()},
        "pairs_per_second_range": {name: [round(min(r), 1), round(max(r), 1)] for name, r in rates.items()},
        "cpu_ms_per_pair": {name: round(statistics.median(c), 1) for name, c in cpu_ms.items()},
        "ratio": round(statistics.median(ratios), 3),
        "ratio_range": [round(min(ratios), 3), round(max(ratios), 3)],
        "ours_shares_of_wall": shares,
    }


def table(result: dict[str, Any]) -> str:
    lines = [
        f"render benchmark: frames 0:{result['frames']} minus 0:{result['short']} (start-up excluded), "
        f"{result['repeat']} interleaved repeats, 768x288 per eye, 4x MSAA, M-JPEG; {result['renderer']}",
        "",
        "| background | ours pairs/s | minimal pairs/s | ours / minimal | ours CPU ms/pair | minimal CPU ms/pair | ours: draw, read-back, encode, checksums |",
        "|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for row in result["cases"]:
        pps, spread, cpu, share = (row[k] for k in ("pairs_per_second", "pairs_per_second_range", "cpu_ms_per_pair",
                                                    "ours_shares_of_wall"))  # fmt: skip
        lines.append(
            f"| {row['background']} | {pps['ours']} ({spread['ours'][0]}-{spread['ours'][1]}) | {pps['minimal']} "
            f"({spread['minimal'][0]}-{spread['minimal'][1]}) | {row['ratio']:.2f}x ({row['ratio_range'][0]:.2f}-"
            f"{row['ratio_range'][1]:.2f}) | {cpu['ours']} | {cpu['minimal']} | {share['draw']:.0%}, "
            f"{share['read_back']:.0%}, {share['encode']:.0%}, {share['checksums']:.0%} |"
        )
    verdicts = ", ".join(
        f"{row['background']}: {row['ratio']:.2f}x ({'met' if row['ratio'] >= TARGET_RATIO else 'NOT met'}), "
        f"{row['pairs_per_second']['ours']} pairs/s ({'met' if row['pairs_per_second']['ours'] >= TARGET_PAIRS_PER_S else 'NOT met'})"
        for row in result["cases"]
    )  # fmt: skip
    lines += ["", f"targets: ours / minimal >= {TARGET_RATIO:g}x (aim {AIM_RATIO:g}x); >= {TARGET_PAIRS_PER_S:g} "
              f"pairs/s (a GPU's): {verdicts}", result["load_average"]]  # fmt: skip
    return "\n".join(lines)


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/render.py              # 0:125 minus 0:25, 5 repeats per case",
            ".venv/bin/python benchmarks/render.py --quick      # 0:60 minus 0:20, 2 repeats",
            ".venv/bin/python benchmarks/render.py --json       # one JSON object instead of the table",
        ],
    )
    add_json_option(parser, "print one JSON object")
    parser.add_argument("--quick", action="store_true", help="frames 0:60 minus 0:20, 2 repeats")
    parser.add_argument("--frames", type=positive_int, help="the long run's pairs (default 125, --quick 60)")
    parser.add_argument("--short", type=positive_int, help="the start-up run's pairs (default 25, --quick 20)")
    parser.add_argument("--repeat", type=positive_int, help="interleaved runs per loop and case (default 5, --quick 2)")
    parser.add_argument("--background", choices=("both", "colour", "movie"), default="both",
                        help="which cases (default both)")  # fmt: skip
    args = parser.parse_args()
    frames = args.frames or (60 if args.quick else 125)
    short = args.short or (20 if args.quick else 25)
    repeat = args.repeat or (2 if args.quick else 5)
    if not 0 < short < frames:
        print(f"render benchmark: --short {short} --frames {frames}: expected 0 < short < frames", file=sys.stderr)
        return 1
    before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="mirrorstim-bench-render-") as tmp:
        folder = Path(tmp)
        recording = list(iter_stereo_frames(frames, 768, 288))
        write_stimulus(folder / "recording", "recording", [p[0] for p in recording], [p[1] for p in recording], fps=50,
                       catalog=folder / "recording")  # fmt: skip
        cases = [
            run_case(folder, frames, short, background, repeat)
            for background in {"both": (False, True), "colour": (False,), "movie": (True,)}[args.background]
        ]
        renderer = json.loads((folder / "ours" / "grasp.stim.toml").read_text().split("renderer = ")[1].split("\n")[0])
    after = os.getloadavg()
    result = {
        "frames": frames,
        "short": short,
        "repeat": repeat,
        "renderer": renderer,
        "cases": cases,
        "target_ratio": TARGET_RATIO,
        "target_pairs_per_second": TARGET_PAIRS_PER_S,
        "load_average": f"load average (1 min) {before[0]:.2f} before, {after[0]:.2f} after ({os.cpu_count()} CPUs)",
        "command": " ".join(["benchmarks/render.py", *sys.argv[1:]]),
    }
    print(json.dumps(result) if args.json else table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
