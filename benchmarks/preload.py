"""Benchmark: preloading whole stereo stimuli onto the GPU, against decoding alone on the same threads.

For the paper's case (10 s, 50 fps, 768x288 per eye, one Matroska file with two video streams) in
M-JPEG, x264 and FFV1, and for M-JPEG clips of 10, 30, 60 and 120 s, it measures in a fresh child
process per case, round by round (baseline, verified, unverified) so that both sides share the load:

- baseline: decode-only on the threads the preload uses: one thread per stored stream, each opening
  its stream and setting FFmpeg's threading as the presenter's decoder does (`configure_threads`), and
  dropping every decoded frame (no checksum, conversion, hand-over or upload);
- preload: from `spec_from_manifest` until every frame of both eyes is resident in GPU texture arrays
  (`ctx.finish()` included), checksums verified, and the same unverified; "ratio" is baseline /
  preload (target >= 0.8), "verify x" verified / unverified (target <= 1.1, every case), "user x" the
  same in user CPU seconds;
- the process's CPU seconds (getrusage, user + system) and page faults for both: CPU seconds change
  least with the load of a shared machine ("CPU ratio": baseline / preload);
- the profile of one more verified load (`presenter.media.stages`): CPU seconds per stage summed over
  threads (decode, checksum, convert, hand-over: the queue and the GL thread's wait, allocate,
  upload), the page faults and the system time, beside the baseline's; "probe" is reading the
  manifest and probing the file, which the preload does first;
- load time against clip length: the least-squares line through the M-JPEG lengths' load times and
  the largest deviation from it (target <= 10 %), and the baseline's, which shows the run's noise;
- fresh memory: the time to write as many bytes of memory new to the process as the stimulus takes
  (an anonymous mapping filled once and unmapped, in the same child, after each round's loads): what
  the kernel and, on a virtual machine, its host charge for memory alone. On the development VM that
  is not linear in the amount (memory the host has taken back through the balloon's free page
  reporting costs about 5x more per page once the guest's recently used pages run out), so the
  preload's time less this one is given beside its own line;
- GPU bytes per eye pixel, and the peak RSS of a child that only loads (ru_maxrss) against the target
  resident x 1.2 + 200 MB (llvmpipe keeps "GPU" textures in process memory, so they count in RSS).

Each load ends with `malloc_trim(0)`, so that every load gets its texture memory fresh from the
kernel (page faults included), as the first load of a session does.

Clips are written once with `authoring.export` into --workdir (reused when present) from 50 distinct
test-pattern frame pairs, cycled. Timings are the best of --repeat rounds.
"""

from __future__ import annotations

import argparse
import itertools
import json
import mmap
import os
import resource
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from protocol.util.command_line import add_json_option, positive_int, script_parser  # noqa: E402

EYE_SIZE = (768, 288)
FPS = 50
DISTINCT_FRAMES = 50
CODECS = ("mjpeg", "h264", "ffv1")
TARGET_RATIO = 0.8  # preload / decode-only on the same threads, as speeds
TARGET_BYTES_PER_PIXEL = 1.5
TARGET_VERIFY_COST = 1.1  # verified preload / unverified
TARGET_LINEARITY = 0.10  # the largest deviation of a load time from the line through them
MB = 1e6


def clip_name(codec: str, seconds: float) -> str:
    return f"paper-{codec}-{seconds:g}s"


def write_clip(folder: Path, codec: str, seconds: float) -> Path:
    """The clip's manifest, writing the clip first if it is not in `folder` yet."""
    from authoring.export import Encoding, write_stimulus
    from protocol.testpattern import make_stereo_frames

    name = clip_name(codec, seconds)
    manifest = folder / f"{name}.stim.toml"
    if manifest.is_file():
        return manifest
    left, right = make_stereo_frames(DISTINCT_FRAMES, *EYE_SIZE)
    frames = int(round(seconds * FPS))
    write_stimulus(
        folder, name,
        (left[k % DISTINCT_FRAMES] for k in range(frames)),
        (right[k % DISTINCT_FRAMES] for k in range(frames)),
        fps=FPS, encoding=Encoding(codec=codec), display_aspect="4/3", overwrite=True,
    )  # fmt: skip
    return manifest


# --- the child: one case, fresh process ---------------------------------------------------------------


def _usage() -> dict[str, float]:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return {"wall_s": time.perf_counter(), "cpu_s": usage.ru_utime + usage.ru_stime, "sys_s": usage.ru_stime,
            "faults": usage.ru_minflt + usage.ru_majflt}  # fmt: skip


def _since(before: dict[str, float]) -> dict[str, float]:
    after = _usage()
    return {key: after[key] - value for key, value in before.items()}


def decode_only(manifest: Path) -> dict[str, float]:
    """Decode-only on the preload's threads: one per stored stream, opened and threaded as the decoder does."""
    from presenter.media import StreamProbe, probe, spec_from_manifest
    from presenter.media.decode import configure_threads
    from presenter.media.probe import open_eye_stream

    probed = probe(spec_from_manifest(manifest))

    def decode(stream: StreamProbe) -> None:
        container, video = open_eye_stream(stream.source, probed.spec.where)
        with container:
            configure_threads(video, probed)
            for _ in container.decode(video):
                pass

    threads = [threading.Thread(target=decode, args=(stream,)) for stream in probed.streams]
    before = _usage()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return _since(before)


def fresh_memory(nbytes: int) -> dict[str, float]:
    """Write `nbytes` of memory new to the process once (an anonymous mapping, filled, unmapped)."""
    import numpy as np

    before = _usage()
    mapping = mmap.mmap(-1, nbytes)
    try:
        view = np.frombuffer(mapping, dtype=np.uint8)
        view.fill(1)
        del view
    finally:
        mapping.close()
    return _since(before)


def load(ctx: Any, manifest: Path, *, verify: bool, profile: Any = None) -> tuple[dict[str, float], dict[str, int]]:
    """One preload (timed, with its CPU seconds and faults) and the stimulus' facts; freed and trimmed after."""
    from presenter.gpu.preload import preload
    from presenter.gpu.residency import Residency
    from presenter.media import open_stimulus, spec_from_manifest
    from presenter.service.memory import malloc_trim

    residency = Residency(ctx)
    before = _usage()
    source = open_stimulus(spec_from_manifest(manifest), verify_checksums=verify, profile=profile)
    stimulus = preload(residency, source, profile=profile)
    ctx.finish()
    measured = _since(before)
    pixels = stimulus.description.pixels
    facts = {"gpu_bytes": stimulus.gpu_bytes, "frames": stimulus.description.frame_count,
             "eye_pixels": pixels.width * pixels.height}  # fmt: skip
    residency.release()
    if malloc_trim is not None:  # the next load gets fresh memory too (glibc would keep some for reuse)
        malloc_trim(0)
    return measured, facts


def child(manifest: Path, repeat: int, rss_only: bool) -> dict[str, Any]:
    from dataclasses import asdict

    from presenter.media import probe, spec_from_manifest
    from presenter.media.stages import StageProfile
    from presenter.output.offscreen import create_offscreen_context
    from protocol.stimulus import read_manifest

    ctx = create_offscreen_context()
    if rss_only:  # one verified preload and nothing else: the peak RSS of a load
        _, facts = load(ctx, manifest, verify=True)
        return facts | {"peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}
    runs: dict[str, list[dict[str, float]]] = {"baseline": [], "verified": [], "unverified": [], "fresh_memory": []}
    for _ in range(repeat):
        runs["baseline"].append(decode_only(manifest))
        verified, facts = load(ctx, manifest, verify=True)
        runs["verified"].append(verified)
        runs["unverified"].append(load(ctx, manifest, verify=False)[0])
        runs["fresh_memory"].append(fresh_memory(int(facts["gpu_bytes"])))
    profile = StageProfile()
    profiled, _ = load(ctx, manifest, verify=True, profile=profile)
    before = _usage()
    probe(spec_from_manifest(manifest))
    probe_s = _since(before)["wall_s"]
    best = {name: {key: min(run[key] for run in group) for key in group[0]} for name, group in runs.items()}
    media = manifest.parent / str(read_manifest(manifest).media.file)
    return facts | {"runs": best, "profiled": profiled, "probe_s": probe_s, "file_bytes": media.stat().st_size,
                    "stages": {stage: asdict(totals) for stage, totals in profile.totals().items()}}  # fmt: skip


def run_child(manifest: Path, repeat: int, *, rss_only: bool = False) -> dict[str, Any]:
    args = [sys.executable, __file__, "--child", str(manifest), "--repeat", str(repeat)]
    if rss_only:
        args.append("--rss-only")
    done = subprocess.run(args, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"benchmark child for {manifest.name} failed:\n{done.stderr}")
    return dict(json.loads(done.stdout))


# --- the parent: cases, tables, targets ------------------------------------------------------------------


def measure(
    workdir: Path, seconds: float, lengths: list[float], repeat: int, on_case: Callable[[], None]
) -> dict[str, Any]:
    workdir.mkdir(parents=True, exist_ok=True)
    cases: list[dict[str, Any]] = []
    longer = (("mjpeg", length) for length in lengths if length != seconds)
    for codec, length in itertools.chain(((codec, seconds) for codec in CODECS), longer):
        manifest = write_clip(workdir, codec, length)
        case = run_child(manifest, repeat)
        runs = case["runs"]
        case |= {
            "codec": codec,
            "seconds": length,
            "peak_rss_bytes": run_child(manifest, 1, rss_only=True)["peak_rss_bytes"],
        }
        case["ratio"] = runs["baseline"]["wall_s"] / runs["verified"]["wall_s"]
        case["ratio_unverified"] = runs["baseline"]["wall_s"] / runs["unverified"]["wall_s"]
        case["cpu_ratio"] = runs["baseline"]["cpu_s"] / runs["verified"]["cpu_s"]
        case["verify_cost"] = runs["verified"]["wall_s"] / runs["unverified"]["wall_s"]
        case["verify_cost_user"] = _user_s(runs["verified"]) / _user_s(runs["unverified"])
        case["bytes_per_eye_pixel"] = case["gpu_bytes"] / (2 * case["frames"] * case["eye_pixels"])
        case["rss_limit_bytes"] = case["gpu_bytes"] * 1.2 + 200 * MB
        cases.append(case)
        on_case()
    return {"cases": cases, "targets": targets(cases)}


def _user_s(run: dict[str, float]) -> float:
    """CPU seconds in the process's own code (user time): what the kernel's and host's page costs leave out."""
    return run["cpu_s"] - run["sys_s"]


def case_name(case: dict[str, Any]) -> str:
    return f"{case['codec']} {case['seconds']:g} s"


def linearity(lengths: list[float], times: list[float]) -> dict[str, Any]:
    """The least-squares line time = intercept + slope x length, and each time's deviation from it."""
    import numpy as np

    slope, intercept = np.polyfit(lengths, times, 1)
    deviations = [
        float(abs(t - (intercept + slope * x)) / (intercept + slope * x)) for x, t in zip(lengths, times, strict=True)
    ]
    return {"intercept_s": float(intercept), "s_per_clip_s": float(slope), "deviations": deviations,
            "max_deviation": max(deviations)}  # fmt: skip


def targets(cases: list[dict[str, Any]]) -> dict[str, Any]:
    mjpeg = sorted((c for c in cases if c["codec"] == "mjpeg"), key=lambda c: c["seconds"])
    lengths = [c["seconds"] for c in mjpeg]
    load_line = linearity(lengths, [c["runs"]["verified"]["wall_s"] for c in mjpeg])
    rss_growth = [(c["peak_rss_bytes"] - mjpeg[0]["peak_rss_bytes"]) / (c["seconds"] - mjpeg[0]["seconds"])
                  for c in mjpeg[1:]]  # fmt: skip
    return {
        "ratio_at_least_0_8": {case_name(c): c["ratio"] >= TARGET_RATIO for c in cases},
        "verified_at_most_1_1x_unverified": {case_name(c): c["verify_cost"] <= TARGET_VERIFY_COST for c in cases},
        "load_line": load_line | {"met": load_line["max_deviation"] <= TARGET_LINEARITY},
        "baseline_line": linearity(lengths, [c["runs"]["baseline"]["wall_s"] for c in mjpeg]),
        "fresh_memory_line": linearity(lengths, [c["runs"]["fresh_memory"]["wall_s"] for c in mjpeg]),
        "load_less_fresh_memory_line": linearity(
            lengths, [c["runs"]["verified"]["wall_s"] - c["runs"]["fresh_memory"]["wall_s"] for c in mjpeg]
        ),
        "load_user_cpu_line": linearity(lengths, [_user_s(c["runs"]["verified"]) for c in mjpeg]),
        "rss_bytes_per_clip_s": rss_growth,
        "rss_linear": max(rss_growth) <= 1.25 * min(rss_growth),
        "bytes_per_eye_pixel_at_most_1_5": all(c["bytes_per_eye_pixel"] <= TARGET_BYTES_PER_PIXEL for c in cases),
        "peak_rss_within_limit": {case_name(c): c["peak_rss_bytes"] <= c["rss_limit_bytes"] for c in cases},
    }


def _deviations(line: dict[str, Any]) -> str:
    return ", ".join(f"{d:.1%}" for d in line["deviations"])


def _verdicts(flags: dict[str, bool]) -> str:
    return ", ".join(f"{name} {'met' if ok else 'NOT met'}" for name, ok in flags.items())


def table(result: dict[str, Any]) -> str:
    rows = [f"{'case':<12} {'file MB':>7} {'base s':>7} {'preload s':>9} {'ratio':>5} {'no-verify s':>11} "
            f"{'ratio':>5} {'verify x':>8} {'user x':>6} {'fresh s':>7} {'base CPU':>8} {'CPU':>6} {'CPU ratio':>9} {'GPU MB':>7} "
            f"{'B/eye px':>8} {'peak RSS MB':>11} {'limit MB':>8}"]  # fmt: skip
    for c in result["cases"]:
        base, verified, unverified = c["runs"]["baseline"], c["runs"]["verified"], c["runs"]["unverified"]
        rows.append(
            f"{case_name(c):<12} {c['file_bytes'] / MB:>7.1f} {base['wall_s']:>7.3f} {verified['wall_s']:>9.3f} "
            f"{c['ratio']:>5.2f} {unverified['wall_s']:>11.3f} {c['ratio_unverified']:>5.2f} {c['verify_cost']:>8.2f} "
            f"{c['verify_cost_user']:>6.2f} {c['runs']['fresh_memory']['wall_s']:>7.3f} "
            f"{base['cpu_s']:>8.3f} {verified['cpu_s']:>6.3f} {c['cpu_ratio']:>9.2f} {c['gpu_bytes'] / MB:>7.1f} "
            f"{c['bytes_per_eye_pixel']:>8.2f} {c['peak_rss_bytes'] / MB:>11.1f} {c['rss_limit_bytes'] / MB:>8.1f}"
        )
    rows += ["", "CPU seconds per stage of one profiled verified load (all threads), page faults and system time:",
             f"{'case':<12} {'probe s':>7} {'decode':>7} {'checksum':>8} {'convert':>7} {'hand-over':>9} "
             f"{'allocate':>8} {'upload':>7} {'faults':>8} {'sys s':>6} | {'base CPU':>8} {'base faults':>11}"]  # fmt: skip
    for c in result["cases"]:
        stage = {name: totals["cpu_s"] for name, totals in c["stages"].items()}
        faults = sum(totals["minor_faults"] + totals["major_faults"] for totals in c["stages"].values())
        base = c["runs"]["baseline"]
        rows.append(
            f"{case_name(c):<12} {c['probe_s']:>7.3f} {stage['decode']:>7.3f} {stage['checksum']:>8.3f} "
            f"{stage['convert']:>7.3f} {stage['queue'] + stage['wait']:>9.3f} {stage['allocate']:>8.3f} "
            f"{stage['upload']:>7.3f} {faults:>8.0f} {c['profiled']['sys_s']:>6.3f} | {base['cpu_s']:>8.3f} "
            f"{base['faults']:>11.0f}"
        )
    t = result["targets"]
    line, base_line = t["load_line"], t["baseline_line"]
    rows += [
        "",
        f"load average while measuring: {result['load_average']}",
        f"target preload >= {TARGET_RATIO}x decode-only on the same threads: {_verdicts(t['ratio_at_least_0_8'])}",
        f"target verified preload <= {TARGET_VERIFY_COST}x unverified: {_verdicts(t['verified_at_most_1_1x_unverified'])}",
        f"target load time linear in clip length (within {TARGET_LINEARITY:.0%} of its line): "
        f"{line['intercept_s']:.3f} s + {line['s_per_clip_s']:.4f} s per clip s, deviations "
        + ", ".join(f"{d:.1%}" for d in line["deviations"]) + f" -> {'met' if line['met'] else 'NOT met'}"
        + " (the baseline's: " + ", ".join(f"{d:.1%}" for d in base_line["deviations"]) + ")",
        "  beside it, the same lengths: writing as much fresh memory as each stimulus takes, deviations "
        + _deviations(t["fresh_memory_line"]) + "; the load less that, " + _deviations(t["load_less_fresh_memory_line"])
        + "; the load's user CPU seconds, " + _deviations(t["load_user_cpu_line"]),
        f"target <= {TARGET_BYTES_PER_PIXEL} bytes per eye pixel for 4:2:0: "
        f"{'met' if t['bytes_per_eye_pixel_at_most_1_5'] else 'NOT met'}",
        f"target peak RSS <= resident x 1.2 + 200 MB: {_verdicts(t['peak_rss_within_limit'])}",
        "target RSS linear in clip length (within 25 %): MB per clip s "
        + ", ".join(f"{v / MB:.1f}" for v in t["rss_bytes_per_clip_s"]) + f" -> {'met' if t['rss_linear'] else 'NOT met'}",
    ]  # fmt: skip
    return "\n".join(rows)


def main() -> int:
    from protocol.util.progress import Progress

    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/preload.py            # the full run (writes ~600 MB of clips once)",
            ".venv/bin/python benchmarks/preload.py --quick    # 2 s clips and 2/4/8 s lengths, for development",
            ".venv/bin/python benchmarks/preload.py --json     # one JSON object instead of the tables",
        ],
    )
    add_json_option(parser, "print one JSON object")
    parser.add_argument("--quick", action="store_true", help="2 s paper clips and 2/4/8 s lengths")
    parser.add_argument("--repeat", type=positive_int, default=3, help="rounds per case; the best is reported")
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/mirrorstim-bench-preload"), help="clip cache")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--rss-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.repeat, args.rss_only)))
        return 0
    seconds, lengths = (2.0, [2.0, 4.0, 8.0]) if args.quick else (10.0, [10.0, 30.0, 60.0, 120.0])
    before = os.getloadavg()
    with Progress(len(CODECS) + len(lengths) - 1, "preload benchmark", unit="cases") as progress:
        result = measure(args.workdir, seconds, lengths, args.repeat, progress.update)
    after = os.getloadavg()
    result["load_average"] = f"1-min {before[0]:.2f} before, {after[0]:.2f} after (2 CPUs, shared)"
    result["command"] = " ".join(["benchmarks/preload.py", *sys.argv[1:]])
    print(json.dumps(result) if args.json else table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
