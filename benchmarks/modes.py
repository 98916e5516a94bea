"""Benchmark: the compositor's drawing time per refresh in every output mode, at the shipped rigs' sizes.

For every distinct `[display] size_px` of the rigs in rigs/ (the offscreen rigs' 1536x576, the preview
window's 1280x720) and every output mode, the rig's compositor settings (photodiode patch included)
draw a 12-frame test-pattern stimulus of 768x576 per eye, M-JPEG decoded to YUV 4:2:0 planes as the
presenter preloads a catalog stimulus, one frame per refresh. A refresh's drawing time is from the
first GL command until glFinish returns (what a frame thread waits for before its swap). Rounds
alternate the modes, so that a change in the machine's load falls on all of them alike; the table
gives the median and p99 of every mode and the median's ratio to side-by-side in the same run (the
baseline), and beside them the CPU time the process spent on the refresh (the GL driver's threads
included: on llvmpipe the drawing itself), which a loaded machine changes much less than the wall
clock.

`--fill` draws stimuli whose display aspect is each mode's eye view (8:3 in the full-buffer modes
at 1536x576), so that every pixel of every eye samples the planes: the worst case, where the 4:3
stimulus is pillarboxed to half of the buffer in the two-buffer and combined modes.

`--baseline-root DIR` measures another checkout's presenter (e.g. main's, `git worktree add DIR main`)
in the same run: each round runs a child process for DIR and one for this tree, alternately, and
the table shows both (the stimulus is written once, by this tree).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

EYE_SIZE = (768, 576)  # the offscreen rig's eye view; the stimulus at its 4:3 display aspect
FRAMES = 12
BASELINE_MODE = "side-by-side"
TARGET_RATIO = 1.5  # every mode <= 1.5x side-by-side
TARGET_PERIOD_SHARE = 0.5  # and <= half a refresh at the offscreen rig's size
TARGET_SIZE = (1536, 576)


def rig_sizes() -> list[tuple[tuple[int, int], str, float]]:
    """(size_px, rig names, refresh_hz) for every distinct size of the shipped rigs that set one."""
    from presenter.rig import load_rig

    sizes: dict[tuple[int, int], tuple[list[str], float]] = {}
    for path in sorted((ROOT / "rigs").glob("*.toml")):
        rig = load_rig(path)
        if rig.display.size_px is None:
            continue  # fullscreen: each monitor's own mode
        size = (int(rig.display.size_px[0]), int(rig.display.size_px[1]))
        names, refresh_hz = sizes.get(size, ([], 0.0))
        names.append(path.stem)
        sizes[size] = (names, max(refresh_hz, rig.display.refresh_hz))  # the strictest period of that size
    return [(size, ", ".join(names), hz) for size, (names, hz) in sizes.items()]


def view_aspect(mode: str, size: tuple[int, int]) -> Fraction:
    """The display aspect of one eye's view in `mode` (what --fill's stimuli have)."""
    width, height = size
    if mode in ("side-by-side", "dual-projector"):
        return Fraction(width // 2, height)
    if mode == "top-bottom":
        return Fraction(width, height // 2)
    return Fraction(width, height)


def write_stimuli(folder: Path, aspects: set[Fraction]) -> dict[str, str]:
    """One M-JPEG test-pattern stimulus per display aspect; {aspect as 'n/d': manifest path}."""
    sys.path.insert(0, str(ROOT))
    from authoring.export import write_stimulus
    from protocol.testpattern import make_stereo_frames

    left, right = make_stereo_frames(FRAMES, *EYE_SIZE)
    written = {}
    for index, aspect in enumerate(sorted(aspects)):
        stimulus_id = f"pattern-{index}"
        write_stimulus(folder, stimulus_id, list(left), list(right), fps=60, display_aspect=f"{aspect}")
        written[f"{aspect}"] = str(folder / f"{stimulus_id}.stim.toml")
    return written


def measure(root: Path, manifests: dict[str, str], *, fill: bool, rounds: int, refreshes: int) -> dict[str, Any]:
    """Drawing times (s) per (size, mode) with the presenter of `root` (runs in this process)."""
    sys.path.insert(0, str(root))
    from presenter.gpu.overlays import OverlayState
    from presenter.gpu.settings import OUTPUT_MODES, CompositorSettings
    from presenter.gpu.stereo_plan import StereoPlan
    from presenter.media import open_stimulus, spec_from_manifest
    from presenter.output.offscreen import OffscreenOutput
    from presenter.rig import load_rig

    times: dict[str, dict[str, list[float]]] = {}
    for size, rigs, _ in rig_sizes():
        rig = load_rig(ROOT / "rigs" / f"{rigs.split(', ')[0]}.toml")
        base = CompositorSettings.from_rig(rig, size_px=size)
        output = OffscreenOutput(base)
        ids = {}
        for aspect, manifest in manifests.items():
            ids[aspect] = output.preload(open_stimulus(spec_from_manifest(Path(manifest)), verify_checksums=False))
        per_mode: dict[str, list[float]] = {mode: [] for mode in OUTPUT_MODES}
        per_mode_cpu: dict[str, list[float]] = {mode: [] for mode in OUTPUT_MODES}
        settings = {mode: CompositorSettings.from_rig(rig.with_mode(mode), size_px=size) for mode in OUTPUT_MODES}
        for _ in range(rounds):
            for mode in OUTPUT_MODES:
                output.settings = settings[mode]
                aspect = f"{view_aspect(mode, size) if fill else Fraction(*EYE_SIZE)}"
                stimulus_id = ids[aspect].description.stimulus_id
                plans = [
                    StereoPlan.of(stimulus_id, k, OverlayState(photodiode_white=k % 2 == 0)) for k in range(FRAMES)
                ]
                timed(output, plans, refreshes, per_mode[mode], per_mode_cpu[mode])
        output.close()
        times[f"{size[0]}x{size[1]}"] = per_mode
        times[f"{size[0]}x{size[1]} cpu"] = per_mode_cpu
    return times


def timed(output: Any, plans: list[Any], refreshes: int, wall: list[float], cpu: list[float]) -> None:
    """Draw `refreshes` of `plans` in turn after two to warm up (programs compiled, the driver's shader
    variants made), adding each one's drawing time (to glFinish) to `wall` and its CPU time to `cpu`."""
    for plan in plans[:2]:
        output.render(plan)
    output.ctx.finish()
    for k in range(refreshes):
        started, cpu_started = time.perf_counter(), time.process_time()
        output.render(plans[k % len(plans)])
        output.ctx.finish()
        wall.append(time.perf_counter() - started)
        cpu.append(time.process_time() - cpu_started)


# A child measures one checkout: it loads this file (which imports nothing of the project at its top)
# with that checkout first on sys.path, so that its presenter and protocol are the ones measured.
CHILD = "import runpy, sys; sys.path.insert(0, sys.argv[1]); runpy.run_path(sys.argv[2])['child_main'](sys.argv[1], *sys.argv[3:])"


def child_main(root: str, manifests: str, refreshes: str, fill: str) -> None:
    """The child's work (its command-line words: manifests as JSON, "fill" or ""): one JSON line of times."""
    times = measure(Path(root), json.loads(manifests), fill=fill == "fill", rounds=1, refreshes=int(refreshes))
    print(json.dumps(times))


def run_child(root: Path, manifests: dict[str, str], args: argparse.Namespace) -> dict[str, Any]:
    argv = [sys.executable, "-c", CHILD, str(root), str(Path(__file__).resolve()), json.dumps(manifests),
            str(args.refreshes), "fill" if args.fill else ""]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, check=False, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"the benchmark child for {root} failed ({done.returncode}): {done.stderr[-2000:]}")
    result: dict[str, Any] = json.loads(done.stdout.splitlines()[-1])
    return result


def renderer_name() -> str:
    """The GL renderer an offscreen context gets here (llvmpipe, a GPU's name)."""
    from presenter.output.offscreen import create_offscreen_context

    ctx = create_offscreen_context()
    renderer = str(ctx.info.get("GL_RENDERER", "unknown"))
    ctx.release()
    return renderer


def percentile(values: list[float], share: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(share * (len(ordered) - 1))))]


def summarise(times: dict[str, dict[str, list[float]]]) -> dict[str, Any]:
    """Per size and mode: median and p99 drawing time in ms, the ratio of the median to side-by-side's,
    and the same for the CPU time the process (its GL driver's threads included) spent drawing."""
    summary: dict[str, Any] = {}
    for size, per_mode in times.items():
        if size.endswith(" cpu"):
            continue
        cpu = times[f"{size} cpu"]
        baseline, cpu_baseline = statistics.median(per_mode[BASELINE_MODE]), statistics.median(cpu[BASELINE_MODE])
        summary[size] = {
            mode: {
                "median_ms": statistics.median(v) * 1e3,
                "p99_ms": percentile(v, 0.99) * 1e3,
                "ratio": statistics.median(v) / baseline,
                "cpu_median_ms": statistics.median(cpu[mode]) * 1e3,
                "cpu_ratio": statistics.median(cpu[mode]) / cpu_baseline,
                "n": len(v),
            }  # fmt: skip
            for mode, v in per_mode.items()
        }
    return summary


def merge(into: dict[str, dict[str, list[float]]], more: dict[str, dict[str, list[float]]]) -> None:
    for size, per_mode in more.items():
        for mode, values in per_mode.items():
            into.setdefault(size, {}).setdefault(mode, []).extend(values)


def targets(summary: dict[str, Any], refresh_hz: dict[str, float]) -> list[dict[str, Any]]:
    size = f"{TARGET_SIZE[0]}x{TARGET_SIZE[1]}"
    period_ms = 1e3 / refresh_hz[size]
    rows = summary[size]
    worst_ratio = max(rows.values(), key=lambda row: row["ratio"])
    worst_ms = max(row["median_ms"] for row in rows.values())
    worst_mode = max(rows, key=lambda mode: rows[mode]["ratio"])
    return [
        {"target": f"every mode <= {TARGET_RATIO}x side-by-side at {size}",
         "measured": f"{worst_ratio['ratio']:.2f}x ({worst_mode})", "met": worst_ratio["ratio"] <= TARGET_RATIO},
        {"target": f"every mode <= half a refresh ({period_ms / 2:.1f} ms) at {size}",
         "measured": f"{worst_ms:.2f} ms median", "met": worst_ms <= period_ms * TARGET_PERIOD_SHARE},
    ]  # fmt: skip


def table(result: dict[str, Any]) -> str:
    """The result as the text table (both trees side by side with --baseline-root)."""
    lines = [
        f"modes benchmark: {result['renderer']}, {result['cpus']} CPUs, LP_NUM_THREADS "
        f"{result['llvmpipe_threads'] or 'unset'}, load average {result['load_average']:.2f} at start; "
        f"{result['rounds']} rounds x {result['refreshes']} refreshes per mode; stimulus "
        f"{'filling each eye view' if result['fill'] else '768x576 per eye at 4:3'}, YUV 4:2:0"
    ]
    trees = list(result["trees"])
    for size, rigs in result["sizes"].items():
        lines += ["", f"{size} ({rigs}; refresh {1e3 / result['refresh_hz'][size]:.1f} ms)"]
        header = f"{'mode':20}" + "".join(
            f" | {tree + ' median':>14} {'p99':>7} {'x sbs':>6} {'cpu':>6} {'x sbs':>6}" for tree in trees
        )
        lines.append(header + (f" | {'after/before':>12}" if len(trees) == 2 else ""))
        for mode in result["trees"][trees[0]][size]:
            line = f"{mode:20}"
            for tree in trees:
                row = result["trees"][tree][size][mode]
                line += (f" | {row['median_ms']:11.2f} ms {row['p99_ms']:7.2f} {row['ratio']:5.2f}x "
                         f"{row['cpu_median_ms']:6.2f} {row['cpu_ratio']:5.2f}x")  # fmt: skip
            if len(trees) == 2:
                before, after = (result["trees"][tree][size][mode]["median_ms"] for tree in trees)
                line += f" | {after / before:11.2f}x"
            lines.append(line)
    lines += ["", "targets (this tree):"]
    lines += [
        f"  [{'met' if row['met'] else 'NOT met'}] {row['target']}: {row['measured']}" for row in result["targets"]
    ]
    return "\n".join(lines)


def main() -> int:
    # imported here, not at the top: a child (CHILD) loads this file with another checkout's packages
    from protocol.util.command_line import add_json_option, positive_int, script_parser

    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/modes.py                        # the table",
            ".venv/bin/python benchmarks/modes.py --json                 # one JSON object instead",
            ".venv/bin/python benchmarks/modes.py --baseline-root /tmp/main --rounds 4",
        ],
    )
    parser.add_argument("--rounds", type=positive_int, default=5, help="rounds over all modes (default 5)")
    parser.add_argument("--refreshes", type=positive_int, default=24, help="refreshes per mode and round (default 24)")
    parser.add_argument("--fill", action="store_true", help="stimuli that fill each mode's eye view (worst case)")
    parser.add_argument("--baseline-root", type=Path, metavar="DIR", help="also measure the presenter of DIR")
    add_json_option(parser, "print one JSON object instead of the table")
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    sizes = rig_sizes()
    aspects = {Fraction(*EYE_SIZE)}
    if args.fill:
        from presenter.gpu.settings import OUTPUT_MODES

        aspects |= {view_aspect(mode, size) for size, _, _ in sizes for mode in OUTPUT_MODES}
    trees = {"before": args.baseline_root, "after": ROOT} if args.baseline_root else {"this tree": ROOT}
    times: dict[str, dict[str, dict[str, list[float]]]] = {name: {} for name in trees}
    load_average = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="modes-") as folder:
        manifests = write_stimuli(Path(folder), aspects)
        for _ in range(args.rounds):
            for name, root in trees.items():
                merge(times[name], run_child(root, manifests, args))
    renderer = renderer_name()
    summaries = {name: summarise(t) for name, t in times.items()}
    refresh_hz = {f"{s[0]}x{s[1]}": hz for s, _, hz in sizes}
    result = {
        "renderer": renderer, "cpus": os.cpu_count(), "llvmpipe_threads": os.environ.get("LP_NUM_THREADS"),
        "load_average": load_average, "rounds": args.rounds, "refreshes": args.refreshes, "fill": args.fill,
        "sizes": {f"{s[0]}x{s[1]}": rigs for s, rigs, _ in sizes}, "refresh_hz": refresh_hz,
        "trees": summaries, "targets": targets(summaries[list(trees)[-1]], refresh_hz),
    }  # fmt: skip
    print(json.dumps(result) if args.json else table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
