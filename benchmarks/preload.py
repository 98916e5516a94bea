"""Benchmark: preloading whole stereo stimuli onto the GPU, against the preload targets (docs/performance.md).

For the paper's case (10 s, 50 fps, 768x288 per eye, one Matroska file with two video streams) in
M-JPEG, x264 and FFV1, and for M-JPEG clips of 10, 30, 60 and 120 s, it measures in a fresh child
process per case:

- preload: the time from `spec_from_manifest` (load) until every frame of both eyes is resident in
  GPU texture arrays (`ctx.finish()` included), checksums verified; also without checksum verification,
  and verified against a copy of the manifest with sha256-planes-v1 checksums (read, never written:
  manifests get xxh3-planes-v1); "verify x" is verified / unverified;
- baseline: decoding the same file with plain PyAV on one thread (thread_count = 1, both streams from
  one container, no conversion, no upload), in the same child and run just before; and the ratio;
- for reading the figures: plain PyAV decoding one thread per eye (2-thr dec), the presenter's
  decoder alone without checksums or GPU (decoder), and allocating the stimulus' texture arrays alone
  (alloc; llvmpipe clears them, touching every page);
- GPU bytes per eye pixel, and the peak RSS of the child (ru_maxrss) against the target
  resident x 1.2 + 200 MB (llvmpipe keeps "GPU" textures in process memory, so they count in RSS).

Every case runs twice: with glibc's default malloc, and with transparent huge pages for malloc
(`GLIBC_TUNABLES=glibc.malloc.hugetlb=1`, rows marked "THP"). llvmpipe allocates and clears texture
storage in process memory, and on this VM first-touch page faults cost ~2 ms per MB with 4 KiB pages
(about 10x less with 2 MiB pages), which a real GPU's VRAM allocation never pays.

Clips are written once with `authoring.export` into --workdir (reused when present) from 50 distinct
test-pattern frame pairs, cycled. Timings are the best of --repeat runs.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import resource
import subprocess
import sys
import time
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
TARGET_RATIO = 1.6
TARGET_BYTES_PER_PIXEL = 1.5
TARGET_VERIFY_COST = 1.1  # verified preload (xxh3-planes-v1) / unverified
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


def sha256_manifest(manifest: Path) -> Path:
    """The same clip's manifest with sha256-planes-v1 checksums (the first format version's), written once."""
    from dataclasses import replace

    from authoring.export import stimulus_digests
    from protocol.stimulus import Checksums, read_manifest, write_manifest

    target = manifest.with_name(manifest.name.replace(".stim.toml", "-sha256.stim.toml"))
    if target.is_file():
        return target
    source = read_manifest(manifest)
    digests = stimulus_digests(manifest.parent, source.layout, source.media, algorithm="sha256-planes-v1")
    checksums = Checksums(algorithm="sha256-planes-v1", streams={role: tuple(d) for role, d in digests.items()})
    write_manifest(target, replace(source, checksums=checksums))
    return target


# --- the child: one case, fresh process ---------------------------------------------------------------


def baseline_decode_s(media: Path) -> tuple[float, int]:
    """Plain PyAV, one thread: decode both video streams of one container, nothing else."""
    import av

    start = time.perf_counter()
    frames = 0
    with av.open(str(media)) as container:
        streams = list(container.streams.video)
        for stream in streams:
            stream.codec_context.thread_count = 1
        for _ in container.decode(*streams):
            frames += 1
    return time.perf_counter() - start, frames


def parallel_decode_s(media: Path) -> float:
    """Plain PyAV, one thread per eye stream (what the presenter's decoder does, without its work)."""
    import threading

    import av

    def decode(index: int) -> None:
        with av.open(str(media)) as container:
            stream = container.streams.video[index]
            stream.codec_context.thread_count = 1
            for _ in container.decode(stream):
                pass

    start = time.perf_counter()
    threads = [threading.Thread(target=decode, args=(index,)) for index in (0, 1)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return time.perf_counter() - start


def decoder_only_s(manifest: Path) -> float:
    """The presenter's decoder (threads, planes, splitting; no checksums, no GPU), drained."""
    from presenter.media import open_stimulus, spec_from_manifest

    start = time.perf_counter()
    decoder = open_stimulus(spec_from_manifest(manifest), verify_checksums=False)
    while decoder.take(block=True) is not None:
        pass
    return time.perf_counter() - start


def allocation_s(ctx: Any, manifest: Path) -> float:
    """Allocating (llvmpipe: and clearing) every texture array of the stimulus, nothing uploaded."""
    from presenter.gpu.residency import Residency
    from presenter.media import probe, spec_from_manifest

    description = probe(spec_from_manifest(manifest)).description
    residency = Residency(ctx)
    start = time.perf_counter()
    pending = residency.allocate(description)
    for eye in pending.eyes.values():
        for first in range(0, description.frame_count, eye.max_layers):
            eye.writable(first)
    ctx.finish()
    elapsed = time.perf_counter() - start
    residency.discard(pending)
    return elapsed


def preload_s(ctx: Any, manifest: Path, *, verify: bool) -> tuple[float, int, int, int]:
    from presenter.gpu.preload import preload
    from presenter.gpu.residency import Residency
    from presenter.media import open_stimulus, spec_from_manifest

    residency = Residency(ctx)
    start = time.perf_counter()
    stimulus = preload(residency, open_stimulus(spec_from_manifest(manifest), verify_checksums=verify))
    ctx.finish()
    elapsed = time.perf_counter() - start
    pixels = stimulus.description.pixels
    result = (elapsed, stimulus.gpu_bytes, stimulus.description.frame_count, pixels.width * pixels.height)
    residency.release()
    return result


def child(manifest: Path, repeat: int, rss_only: bool) -> dict[str, Any]:
    from presenter.output.offscreen import create_offscreen_context
    from protocol.stimulus import read_manifest

    ctx = create_offscreen_context()
    media = manifest.parent / str(read_manifest(manifest).media.file)
    if rss_only:  # one verified preload and nothing else: the peak RSS of a load
        elapsed, gpu_bytes, frames, eye_pixels = preload_s(ctx, manifest, verify=True)
        return {"preload_s": elapsed, "gpu_bytes": gpu_bytes, "frames": frames, "eye_pixels": eye_pixels,
                "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}  # fmt: skip
    old = manifest.with_name(manifest.name.replace(".stim.toml", "-sha256.stim.toml"))
    baseline, verified, unverified, sha256, parallel, allocation, decoder = [], [], [], [], [], [], []
    for _ in range(repeat):
        baseline.append(baseline_decode_s(media)[0])
        elapsed, gpu_bytes, frames, eye_pixels = preload_s(ctx, manifest, verify=True)
        verified.append(elapsed)
        unverified.append(preload_s(ctx, manifest, verify=False)[0])
        sha256.append(preload_s(ctx, old, verify=True)[0])
        parallel.append(parallel_decode_s(media))
        allocation.append(allocation_s(ctx, manifest))
        decoder.append(decoder_only_s(manifest))
    return {
        "baseline_s": min(baseline), "preload_s": min(verified), "preload_unverified_s": min(unverified),
        "preload_sha256_s": min(sha256),
        "parallel_decode_s": min(parallel), "allocation_s": min(allocation), "decoder_only_s": min(decoder),
        "gpu_bytes": gpu_bytes, "frames": frames, "eye_pixels": eye_pixels, "file_bytes": media.stat().st_size,
    }  # fmt: skip


THP_TUNABLE = "glibc.malloc.hugetlb=1"


def run_child(manifest: Path, repeat: int, *, rss_only: bool = False, thp: bool = False) -> dict[str, Any]:
    args = [sys.executable, __file__, "--child", str(manifest), "--repeat", str(repeat)]
    if rss_only:
        args.append("--rss-only")
    env = {key: value for key, value in os.environ.items() if key != "GLIBC_TUNABLES"}
    if thp:
        env["GLIBC_TUNABLES"] = THP_TUNABLE
    done = subprocess.run(args, capture_output=True, text=True, check=False, env=env)
    if done.returncode != 0:
        raise SystemExit(f"benchmark child for {manifest.name} failed:\n{done.stderr}")
    return dict(json.loads(done.stdout))


# --- the parent: cases, table, targets ------------------------------------------------------------------


def measure(workdir: Path, seconds: float, lengths: list[float], repeat: int) -> dict[str, Any]:
    workdir.mkdir(parents=True, exist_ok=True)
    cases: list[dict[str, Any]] = []
    longer = (("mjpeg", length) for length in lengths if length != seconds)
    for codec, length in itertools.chain(((codec, seconds) for codec in CODECS), longer):
        manifest = write_clip(workdir, codec, length)
        sha256_manifest(manifest)
        for thp in (False, True):
            result = run_child(manifest, repeat, thp=thp)
            rss = run_child(manifest, 1, rss_only=True, thp=thp)
            result |= {"codec": codec, "seconds": length, "thp": thp, "peak_rss_bytes": rss["peak_rss_bytes"]}
            result["ratio"] = result["baseline_s"] / result["preload_s"]
            result["ratio_unverified"] = result["baseline_s"] / result["preload_unverified_s"]
            result["verify_cost"] = result["preload_s"] / result["preload_unverified_s"]
            result["verify_cost_sha256"] = result["preload_sha256_s"] / result["preload_unverified_s"]
            result["bytes_per_eye_pixel"] = result["gpu_bytes"] / (2 * result["frames"] * result["eye_pixels"])
            result["rss_limit_bytes"] = result["gpu_bytes"] * 1.2 + 200 * MB
            cases.append(result)
    return {"cases": cases, "targets": targets(cases, seconds)}


def case_name(case: dict[str, Any]) -> str:
    return f"{case['codec']} {case['seconds']:g} s" + (" THP" if case["thp"] else "")


def _linearity(cases: list[dict[str, Any]]) -> dict[str, Any]:
    # linear: load time per clip second, and RSS growth per clip second, stay within 25 % across lengths
    mjpeg = sorted((c for c in cases if c["codec"] == "mjpeg"), key=lambda c: c["seconds"])
    per_second = [c["preload_s"] / c["seconds"] for c in mjpeg]
    rss_per_second = [(c["peak_rss_bytes"] - mjpeg[0]["peak_rss_bytes"]) / (c["seconds"] - mjpeg[0]["seconds"])
                      for c in mjpeg[1:]]  # fmt: skip
    return {
        "load_s_per_clip_s": per_second,
        "load_time_linear": max(per_second) <= 1.25 * min(per_second) if len(per_second) > 1 else None,
        "rss_bytes_per_clip_s": rss_per_second,
        "rss_linear": max(rss_per_second) <= 1.25 * min(rss_per_second) if len(rss_per_second) > 1 else None,
    }


def targets(cases: list[dict[str, Any]], seconds: float) -> dict[str, Any]:
    paper = [c for c in cases if c["seconds"] == seconds]
    return {
        "ratio_at_least_1_6": {case_name(c): c["ratio"] >= TARGET_RATIO for c in paper},
        "ratio_at_least_1_6_unverified": {case_name(c): c["ratio_unverified"] >= TARGET_RATIO for c in paper},
        "verified_at_most_1_1x_unverified": {case_name(c): c["verify_cost"] <= TARGET_VERIFY_COST for c in paper},
        "bytes_per_eye_pixel_at_most_1_5": all(c["bytes_per_eye_pixel"] <= TARGET_BYTES_PER_PIXEL for c in cases),
        "peak_rss_within_limit": {case_name(c): c["peak_rss_bytes"] <= c["rss_limit_bytes"] for c in cases},
        "linear_default_malloc": _linearity([c for c in cases if not c["thp"]]),
        "linear_thp": _linearity([c for c in cases if c["thp"]]),
    }


def table(result: dict[str, Any]) -> str:
    rows = [
        f"{'case':<17} {'file MB':>7} {'baseline s':>10} {'preload s':>9} {'ratio':>5} {'no-verify s':>11} "
        f"{'ratio':>5} {'sha256 s':>8} {'verify x':>8} {'sha256 x':>8} {'2-thr dec s':>11} {'decoder s':>9} {'alloc s':>7} {'GPU MB':>7} {'B/eye px':>8} "
        f"{'peak RSS MB':>11} {'RSS limit MB':>12}"
    ]
    for c in result["cases"]:
        rows.append(
            f"{case_name(c):<17} {c['file_bytes'] / MB:>7.1f} {c['baseline_s']:>10.3f} {c['preload_s']:>9.3f} "
            f"{c['ratio']:>5.2f} {c['preload_unverified_s']:>11.3f} {c['ratio_unverified']:>5.2f} "
            f"{c['preload_sha256_s']:>8.3f} {c['verify_cost']:>8.2f} {c['verify_cost_sha256']:>8.2f} "
            f"{c['parallel_decode_s']:>11.3f} {c['decoder_only_s']:>9.3f} {c['allocation_s']:>7.3f} "
            f"{c['gpu_bytes'] / MB:>7.1f} {c['bytes_per_eye_pixel']:>8.2f} {c['peak_rss_bytes'] / MB:>11.1f} "
            f"{c['rss_limit_bytes'] / MB:>12.1f}"
        )
    t = result["targets"]

    def verdicts(flags: dict[str, bool]) -> str:
        return ", ".join(f"{name} {'met' if ok else 'NOT met'}" for name, ok in flags.items())

    def linear(name: str, facts: dict[str, Any]) -> str:
        return (
            f"   {name}: load s per clip s " + ", ".join(f"{v:.3f}" for v in facts["load_s_per_clip_s"])
            + f" -> {'met' if facts['load_time_linear'] else 'NOT met'}; RSS MB per clip s "
            + ", ".join(f"{v / MB:.1f}" for v in facts["rss_bytes_per_clip_s"])
            + f" -> {'met' if facts['rss_linear'] else 'NOT met'}"
        )  # fmt: skip

    rows += [
        "",
        f"load average while measuring: {result['load_average']}",
        f"target preload >= {TARGET_RATIO}x the 1-thread decode-only baseline, checksums verified: "
        f"{verdicts(t['ratio_at_least_1_6'])}",
        f"   the same without checksum verification: {verdicts(t['ratio_at_least_1_6_unverified'])}",
        f"target verified preload (xxh3-planes-v1) <= {TARGET_VERIFY_COST}x unverified: "
        f"{verdicts(t['verified_at_most_1_1x_unverified'])} (sha256 manifests: column 'sha256 x')",
        f"target <= {TARGET_BYTES_PER_PIXEL} bytes per eye pixel for 4:2:0: "
        f"{'met' if t['bytes_per_eye_pixel_at_most_1_5'] else 'NOT met'}",
        f"target peak RSS <= resident x 1.2 + 200 MB: {verdicts(t['peak_rss_within_limit'])}",
        "target linear in clip length (within 25 %):",
        linear("default malloc", t["linear_default_malloc"]),
        linear("THP malloc", t["linear_thp"]),
    ]
    return "\n".join(rows)


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/preload.py            # the full run (writes ~600 MB of clips once)",
            ".venv/bin/python benchmarks/preload.py --quick    # 2 s clips, for development",
            ".venv/bin/python benchmarks/preload.py --json     # one JSON object instead of the table",
        ],
    )
    add_json_option(parser, "print one JSON object")
    parser.add_argument("--quick", action="store_true", help="2 s paper clips and 2/4/8 s lengths")
    parser.add_argument("--repeat", type=positive_int, default=3, help="runs per case; the best is reported")
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/mirrorstim-bench-preload"), help="clip cache")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--rss-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.repeat, args.rss_only)))
        return 0
    seconds, lengths = (2.0, [2.0, 4.0, 8.0]) if args.quick else (10.0, [10.0, 30.0, 60.0, 120.0])
    before = os.getloadavg()
    result = measure(args.workdir, seconds, lengths, args.repeat)
    after = os.getloadavg()
    result["load_average"] = f"1-min {before[0]:.2f} before, {after[0]:.2f} after (2 CPUs, shared)"
    result["command"] = " ".join(["benchmarks/preload.py", *sys.argv[1:]])
    print(json.dumps(result) if args.json else table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
