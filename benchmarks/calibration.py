"""Benchmark: the display calibration's cost, every correction on against none, in the same run.

The corrections come from a rig file (`--rig`, default benchmarks/calibration-rig.toml: a measured
response in the left eye, a per-channel gamma in the right, gains, matrices, crosstalk with a floor in
both, and each eye's keystone, corners_px); "off" is the same rig without any of the keys
calibrate-display writes ([eyes.*.colour], crosstalk, crosstalk_floor, corners_px, mesh:
presenter.calibration.screen's CALIBRATION_KEYS). The corners are the rig's own mode's pixels; the
other modes draw the same keystone over their own picture of the test pattern (`settings_in_mode`),
and the combined modes, which take no geometry, draw "on" without it.

- draw: the compositor's drawing time per refresh (first GL command to glFinish) and the CPU time the
  process spent on it (the GL driver's threads included: on llvmpipe the drawing itself), in every
  output mode at the rig's size, of a 12-frame 768x576 M-JPEG test pattern (YUV 4:2:0) per eye;
  rounds alternate off and on and the modes, so that the machine's load falls on both alike. The
  target: on <= 1.1x off in every mode (the median's ratio).
- onsets (`--triggers` per block, 0: skipped): `presenter serve` on the rig off, then on, `--blocks`
  times; trials armed and played after a random delay (benchmarks/latency.py's triggers case): the
  share of onsets on the first vsync after the receipt (among receipts >= 2 ms before it). The
  target: the same with the corrections on as off.

    .venv/bin/python benchmarks/calibration.py                      # the table
    .venv/bin/python benchmarks/calibration.py --json               # one JSON object instead
    .venv/bin/python benchmarks/calibration.py --rounds 2 --triggers 0   # the draw case only, short
"""

from __future__ import annotations

import dataclasses
import json
import os
import random
import statistics
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.latency import Presenter, ready, run_triggers, write_catalog  # noqa: E402
from benchmarks.modes import EYE_SIZE, FRAMES, percentile, write_stimuli  # noqa: E402

TARGET_RATIO = 1.1
GEOMETRY_KEYS = ("corners_px", "mesh")


def _without(rig: Any, keys: tuple[str, ...], source: str) -> Any:
    """`rig` without the eyes' `keys`."""
    from presenter.rig import parse_rig, rig_to_dict

    data = rig_to_dict(rig)
    for eye in ("left", "right"):
        for key in keys:
            data["eyes"][eye].pop(key, None)
    return parse_rig(data, source=source)


def rigs(path: Path) -> dict[str, Any]:
    """{'off': the rig without any correction calibrate-display writes, 'on': the rig as it is}."""
    from presenter.calibration.screen import CALIBRATION_KEYS
    from presenter.rig import load_rig

    on = load_rig(path)
    return {"off": _without(on, CALIBRATION_KEYS, f"{path} (without calibration)"), "on": on}


def settings_in_mode(rig: Any, mode: str) -> Any:
    """The compositor settings of `rig` in output `mode`. Its corners_px are pixels of its own mode's
    regions: in another mode each eye's corners are the same shares of the eye's picture (the 4:3
    test pattern's rectangle there); the combined modes take no geometry (both eyes share the screen's
    pixels), and a mesh is drawn in the rig's own mode only."""
    from presenter.gpu.screen_regions import COMBINED_MODES, eye_regions
    from presenter.gpu.settings import CompositorSettings

    own_mode = mode == rig.output.mode and mode not in COMBINED_MODES
    flat = rig if own_mode else _without(rig, GEOMETRY_KEYS, f"{rig.source} (without geometry)")
    settings = CompositorSettings.from_rig(flat.with_mode(mode))
    if own_mode or mode in COMBINED_MODES:
        return settings
    plain = CompositorSettings.from_rig(flat)  # the rig's own mode, where its corners are pixels
    shares: dict[str, list[tuple[float, float]]] = {}
    for region in eye_regions(plain):
        corners = getattr(rig.eyes, region.display_eye).corners_px
        if corners is not None:
            x, y, width, height = _picture(plain, region)
            shares[region.display_eye] = [((cx - x) / width, (cy - y) / height) for cx, cy in corners]
    eyes: dict[str, Any] = {}
    for region in eye_regions(settings):
        if region.display_eye in shares:
            x, y, width, height = _picture(settings, region)
            corners = tuple((x + u * width, y + v * height) for u, v in shares[region.display_eye])
            eyes[region.display_eye] = dataclasses.replace(settings.transform(region.display_eye), corners_px=corners)
    return dataclasses.replace(settings, **eyes)


def _picture(settings: Any, region: Any) -> tuple[float, float, float, float]:
    """The eye's picture of the test pattern without a geometry: x, y, width, height in its region."""
    from presenter.gpu.screen_regions import image_rect

    picture = image_rect(region.rect, EYE_SIZE[0] / EYE_SIZE[1], settings.transform(region.display_eye))
    return picture.x - region.rect.x, picture.y - region.rect.y, picture.width, picture.height


def measure_draw(variants: dict[str, Any], manifest: Path, *, rounds: int, refreshes: int) -> dict[str, Any]:
    """Per mode and variant: drawing times and CPU times (s) of every refresh."""
    from presenter.gpu.overlays import OverlayState
    from presenter.gpu.settings import OUTPUT_MODES
    from presenter.gpu.stereo_plan import StereoPlan
    from presenter.media import open_stimulus, spec_from_manifest
    from presenter.output.offscreen import OffscreenOutput

    settings = {(mode, name): settings_in_mode(rig, mode) for mode in OUTPUT_MODES for name, rig in variants.items()}
    times: dict[str, dict[str, dict[str, list[float]]]] = {
        mode: {n: {"wall": [], "cpu": []} for n in variants} for mode in OUTPUT_MODES
    }
    output = OffscreenOutput(next(iter(settings.values())))
    try:
        stimulus_id = output.preload(
            open_stimulus(spec_from_manifest(manifest), verify_checksums=False)
        ).description.stimulus_id
        plans = [StereoPlan.of(stimulus_id, k, OverlayState(photodiode_white=k % 2 == 0)) for k in range(FRAMES)]
        for round_index in range(rounds):
            order = list(variants) if round_index % 2 == 0 else list(reversed(variants))
            for mode in OUTPUT_MODES:
                for name in order:
                    output.settings = settings[(mode, name)]
                    for plan in plans[:2]:  # warm up: programs compiled, the driver's shader variants made
                        output.render(plan)
                    output.ctx.finish()
                    for k in range(refreshes):
                        started, cpu_started = time.perf_counter(), time.process_time()
                        output.render(plans[k % FRAMES])
                        output.ctx.finish()
                        times[mode][name]["wall"].append(time.perf_counter() - started)
                        times[mode][name]["cpu"].append(time.process_time() - cpu_started)
        renderer = str(output.ctx.info.get("GL_RENDERER", "unknown"))
    finally:
        output.close()
    summary: dict[str, Any] = {}
    for mode, per_variant in times.items():
        row = {}
        for name, samples in per_variant.items():
            row[name] = {"median_ms": statistics.median(samples["wall"]) * 1e3,
                         "p99_ms": percentile(samples["wall"], 0.99) * 1e3,
                         "cpu_median_ms": statistics.median(samples["cpu"]) * 1e3, "n": len(samples["wall"])}  # fmt: skip
        row["ratio"] = row["on"]["median_ms"] / row["off"]["median_ms"]
        row["cpu_ratio"] = row["on"]["cpu_median_ms"] / row["off"]["cpu_median_ms"]
        summary[mode] = row
    return {"renderer": renderer, "modes": summary}


def measure_onsets(variants: dict[str, Any], workdir: Path, *, blocks: int, triggers: int) -> dict[str, Any]:
    """Per variant: the triggers case of benchmarks/latency.py on `presenter serve`, in alternate blocks."""
    import tomli_w

    from presenter.rig import rig_to_dict
    from protocol import PresenterClient

    catalog = write_catalog(workdir / "catalog")
    files = {}
    for name, rig in variants.items():
        files[name] = workdir / f"calibration-{name}.toml"
        files[name].write_bytes(tomli_w.dumps(rig_to_dict(rig)).encode("utf-8"))
    rng = random.Random(29)
    counts = {name: {"eligible": 0, "on_first_vsync": 0, "latency_ms": []} for name in variants}
    for block in range(blocks):
        for name in variants:
            presenter = Presenter(files[name], catalog, workdir / f"logs-{name}-{block}", "normal", None)
            try:
                with PresenterClient(presenter.commands, presenter.events, timeout_s=10) as client:
                    ready(client, f"calibration-benchmark-{name}")
                    result = run_triggers(client, triggers, rng)
                    client.shutdown()
            finally:
                presenter.close()
            counts[name]["eligible"] += result["eligible"]
            counts[name]["on_first_vsync"] += result["on_first_vsync"]
            counts[name]["latency_ms"].append(result["latency_ms"]["median_ms"])
    return {name: {"eligible": c["eligible"], "on_first_vsync": c["on_first_vsync"],
                   "share_first_vsync": c["on_first_vsync"] / c["eligible"] if c["eligible"] else 0.0,
                   "latency_median_ms_per_block": c["latency_ms"]} for name, c in counts.items()}  # fmt: skip


def targets(result: dict[str, Any]) -> list[dict[str, Any]]:
    modes = result["draw"]["modes"]
    worst = max(modes, key=lambda mode: modes[mode]["ratio"])
    rows = [{"target": f"draw time per refresh, on <= {TARGET_RATIO}x off, every mode",
             "measured": f"{modes[worst]['ratio']:.2f}x ({worst})", "met": modes[worst]["ratio"] <= TARGET_RATIO}]  # fmt: skip
    onsets = result.get("onsets")
    if onsets:
        off, on = onsets["off"], onsets["on"]
        rows.append({"target": "onsets on the first vsync: on as off",
                     "measured": f"{on['share_first_vsync']:.2%} of {on['eligible']} on, "
                                 f"{off['share_first_vsync']:.2%} of {off['eligible']} off",
                     "met": on["share_first_vsync"] >= off["share_first_vsync"]})  # fmt: skip
    return rows


def table(result: dict[str, Any]) -> str:
    lines = [f"calibration benchmark: {result['draw']['renderer']}, {result['cpus']} CPUs, load average "
             f"{result['load_average']:.2f} at start; rig {result['rig']} ({result['size']}); {result['rounds']} "
             f"rounds x {result['refreshes']} refreshes per mode and variant; 768x576 per eye at 4:3, YUV 4:2:0", "",
             f"{'mode':20} | {'off median':>10} {'p99':>7} {'cpu':>6} | {'on median':>10} {'p99':>7} {'cpu':>6} | "
             f"{'on/off':>6} {'cpu':>6}"]  # fmt: skip
    for mode, row in result["draw"]["modes"].items():
        off, on = row["off"], row["on"]
        lines.append(f"{mode:20} | {off['median_ms']:7.2f} ms {off['p99_ms']:7.2f} {off['cpu_median_ms']:6.2f} | "
                     f"{on['median_ms']:7.2f} ms {on['p99_ms']:7.2f} {on['cpu_median_ms']:6.2f} | "
                     f"{row['ratio']:5.2f}x {row['cpu_ratio']:5.2f}x")  # fmt: skip
    if result.get("onsets"):
        lines.append("")
        for name, row in result["onsets"].items():
            blocks = ", ".join(f"{v:.2f}" for v in row["latency_median_ms_per_block"])
            lines.append(f"onsets, corrections {name:3}: {row['on_first_vsync']} of {row['eligible']} on the first "
                         f"vsync ({row['share_first_vsync']:.2%}); median onset - receipt per block {blocks} ms")  # fmt: skip
    lines += ["", "targets:"]
    lines += [
        f"  [{'met' if row['met'] else 'NOT met'}] {row['target']}: {row['measured']}" for row in result["targets"]
    ]
    return "\n".join(lines)


def main() -> int:
    from protocol.util.command_line import add_json_option, non_negative_int, positive_int, script_parser

    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/calibration.py                      # the table",
            ".venv/bin/python benchmarks/calibration.py --json               # one JSON object instead",
            ".venv/bin/python benchmarks/calibration.py --rounds 2 --triggers 0   # the draw case only, short",
        ],
    )
    parser.add_argument("--rig", type=Path, default=ROOT / "benchmarks" / "calibration-rig.toml",
                        help="a rig file with the corrections (default benchmarks/calibration-rig.toml)")  # fmt: skip
    parser.add_argument("--rounds", type=positive_int, default=4, help="rounds over all modes, off and on (default 4)")
    parser.add_argument(
        "--refreshes", type=positive_int, default=24, help="refreshes per mode, variant and round (default 24)"
    )
    parser.add_argument(
        "--blocks", type=positive_int, default=2, help="served blocks per variant, alternating (default 2)"
    )
    parser.add_argument(
        "--triggers", type=non_negative_int, default=150, help="triggers per block (default 150; 0: no onsets)"
    )
    add_json_option(parser, "print one JSON object instead of the table")
    args = parser.parse_args()
    variants = rigs(args.rig)
    load_average = os.getloadavg()[0]
    size = variants["on"].display.size_px
    with tempfile.TemporaryDirectory(prefix="calibration-") as folder:
        workdir = Path(folder)
        manifest = Path(write_stimuli(workdir, {Fraction(*EYE_SIZE)})[f"{Fraction(*EYE_SIZE)}"])
        result: dict[str, Any] = {
            "rig": str(args.rig.relative_to(ROOT) if args.rig.is_relative_to(ROOT) else args.rig),
            "size": f"{size[0]}x{size[1]}", "cpus": os.cpu_count(), "load_average": load_average,
            "rounds": args.rounds, "refreshes": args.refreshes,
            "draw": measure_draw(variants, manifest, rounds=args.rounds, refreshes=args.refreshes),
        }  # fmt: skip
        if args.triggers > 0:
            result["onsets"] = measure_onsets(variants, workdir, blocks=args.blocks, triggers=args.triggers)
    result["load_average_end"] = os.getloadavg()[0]
    result["targets"] = targets(result)
    print(json.dumps(result) if args.json else table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
