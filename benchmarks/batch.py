"""Benchmark: variant batch throughput on a process pool, 2 workers against 1 (target: >= 1.7x).

The batch is `authoring render --example`'s scene (the default hand grasping the ball, 768x288 per
eye, M-JPEG) with --frames frames, varied over --variants materials, so every variant is the same
amount of work. Each run renders the whole batch into a fresh catalog through `plan_batch` and
`run_batch` on the process pool that `authoring batch --workers N` uses (`executor_for`: spawned
workers, llvmpipe's raster threads shared out among them), after a
warm-up task per worker (process start and imports are not counted; they are reported), with the
CPU time the workers used per second of the run (2.0 is both cores) and the variants rendered per
CPU second (equal for 1 and 2 workers when parallel rendering costs nothing extra). Runs with
1 and 2 workers alternate (--rounds of each), so each ratio compares runs made under the same load
on a shared machine; the table gives every run, the ratio of each adjacent pair, and their spread.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from authoring.batch import load_batch_spec, plan_batch, run_batch  # noqa: E402
from authoring.commands.batch import executor_for  # noqa: E402
from authoring.render.example import write_example_scene  # noqa: E402
from protocol.util.command_line import add_json_option, positive_int, script_parser  # noqa: E402

TARGET_RATIO = 1.7


def _warm(_: int) -> int:
    """Import what a variant needs, so that process start-up is not timed as rendering."""
    import authoring.batch.variant  # noqa: F401
    import authoring.render.gl  # noqa: F401

    return os.getpid()


def _spec(folder: Path, frames: int, variants: int) -> Path:
    write_example_scene(folder / "scene", frames=frames)
    entries = "".join(
        f'[[material]]\nname = "m{k}"\nbase_rgb = [{0.3 + 0.1 * k:.2f}, 0.5, 0.6]\n' for k in range(variants)
    )
    path = folder / "bench.toml"
    path.write_text(f'schema_version = 1\nscene = "scene/SCENE.toml"\n{entries}', encoding="utf-8")
    return path


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _run(spec: Path, catalog: Path, workers: int) -> dict[str, Any]:
    cpu = _children_cpu_s()
    started = time.perf_counter()
    with executor_for(workers, None) as pool:
        pids = set(pool.map(_warm, range(4 * workers)))
        warm_s = time.perf_counter() - started
        plan = plan_batch(load_batch_spec(spec), catalog)
        begun = time.perf_counter()
        report = run_batch(plan, pool)
        render_s = time.perf_counter() - begun
    cpu_s = _children_cpu_s() - cpu
    cores = cpu_s / (time.perf_counter() - started)  # the pool's CPU seconds per second
    if report.failed:
        raise SystemExit(f"batch failed: {report.failed[0].id}: {report.failed[0].error}")
    frames = sum(o.frames for o in report.rendered)
    load = os.getloadavg()[0]
    return {
        "workers": workers, "processes_used": len(pids), "variants": len(report.rendered), "seconds": round(render_s, 3),
        "variants_per_s": round(len(report.rendered) / render_s, 4), "pairs_per_s": round(frames / render_s, 1),
        "startup_s": round(warm_s, 2), "workers_cores": round(cores, 2),
        "variants_per_cpu_s": round(len(report.rendered) / cpu_s, 4), "load_1min_after": round(load, 2),
    }  # fmt: skip


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/batch.py              # 6 variants x 100 frames, 3 rounds",
            ".venv/bin/python benchmarks/batch.py --quick      # 4 variants x 40 frames, 2 rounds",
            ".venv/bin/python benchmarks/batch.py --json       # one JSON object",
        ],
    )
    parser.add_argument("--quick", action="store_true", help="4 variants x 40 frames, 2 rounds")
    parser.add_argument("--frames", type=positive_int, help="frames per variant (default 100)")
    parser.add_argument("--variants", type=positive_int, help="variants per batch (default 6)")
    parser.add_argument("--rounds", type=positive_int, help="runs of each worker count (default 3)")
    add_json_option(parser, "print one JSON object")
    args = parser.parse_args()
    frames = args.frames or (40 if args.quick else 100)
    variants = args.variants or (4 if args.quick else 6)
    rounds = args.rounds or (2 if args.quick else 3)
    runs = []
    with tempfile.TemporaryDirectory(prefix="batch-bench-") as tmp:
        spec = _spec(Path(tmp), frames, variants)
        for round_ in range(rounds):
            for workers in (1, 2):
                runs.append(_run(spec, Path(tmp) / f"catalog-{round_}-{workers}", workers))
    ratios = [runs[i + 1]["variants_per_s"] / runs[i]["variants_per_s"] for i in range(0, len(runs), 2)]
    result = {
        "frames_per_variant": frames, "variants": variants, "eye_size": [768, 288], "cpus": os.cpu_count(),
        "runs": runs, "ratios": [round(r, 3) for r in ratios], "median_ratio": round(statistics.median(ratios), 3),
        "min_ratio": round(min(ratios), 3), "max_ratio": round(max(ratios), 3), "target_ratio": TARGET_RATIO,
    }  # fmt: skip
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"batch of {variants} variants x {frames} frames (768x288, M-JPEG), {os.cpu_count()} CPUs")
    print(
        "| round | workers | seconds | variants/s | pairs/s | start-up s | cores the workers used | variants per CPU s | load after |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for i, run in enumerate(runs):
        print(f"| {i // 2 + 1} | {run['workers']} | {run['seconds']:.2f} | {run['variants_per_s']:.3f} | "
              f"{run['pairs_per_s']:.1f} | {run['startup_s']:.2f} | {run['workers_cores']:.2f} | "
              f"{run['variants_per_cpu_s']:.3f} | {run['load_1min_after']:.2f} |")  # fmt: skip
    verdict = "met" if result["median_ratio"] >= TARGET_RATIO else "not met"
    print(f"2 workers / 1 worker: {', '.join(f'{r:.2f}' for r in ratios)} (median {result['median_ratio']:.2f}, "
          f"min {result['min_ratio']:.2f}, max {result['max_ratio']:.2f}); target >= {TARGET_RATIO}: {verdict}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
