"""Benchmark: what an eye's geometry (corners_px, a mesh) costs the compositor's drawing per refresh.

At the offscreen rig's 1536x576 (its compositor settings, photodiode patch included), each mode with
a region per eye draws a 12-frame 768x576-per-eye 4:3 test pattern (M-JPEG decoded to YUV 4:2:0, as a
catalog stimulus is preloaded) three ways in the same rounds, one after another: without a geometry
(the baseline), with `corners_px` on both eyes (a keystone of 2% per side, so the warped image covers
a little less than the plain one), and with a 17x17 bilinear mesh of the same homography on both.
A refresh's drawing time runs from the first GL command until glFinish returns; beside it the CPU
time of the process (llvmpipe's drawing threads included). The table gives per mode and way the
median and p99, and the median's ratio to the same mode without a geometry in the same run.

    .venv/bin/python benchmarks/warp.py                 # the table
    .venv/bin/python benchmarks/warp.py --json          # one JSON object instead
    .venv/bin/python benchmarks/warp.py --rounds 3 --refreshes 12
"""

from __future__ import annotations

import dataclasses
import json
import os
import statistics
import sys
import tempfile
from fractions import Fraction
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.modes import EYE_SIZE, FRAMES, percentile, renderer_name, timed, write_stimuli  # noqa: E402

SIZE = (1536, 576)
MODES = ("side-by-side", "top-bottom", "quad-buffer", "dual-projector", "frame-sequential", "mono-left")
WAYS = ("none", "corners", "mesh")
KEYSTONE = 0.02  # each corner moved in by this share of the picture's width and height
MESH_NODES = 17


def _geometry(picture: tuple[float, float, float, float], way: str) -> dict[str, Any]:
    """EyeTransform keys for `way` over the eye's picture rectangle (x, y, width, height, region px)."""
    from presenter.gpu.warp import homography
    from presenter.rig.geometry import Mesh

    x, y, width, height = picture
    dx, dy = width * KEYSTONE, height * KEYSTONE
    corners = ((x + dx, y + dy), (x + width - dx, y), (x + width, y + height - dy), (x, y + height))
    if way == "corners":
        return {"corners_px": corners}
    matrix = homography(((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)), corners)
    nodes = []
    for j in range(MESH_NODES):
        for i in range(MESH_NODES):
            u, v = i / (MESH_NODES - 1), j / (MESH_NODES - 1)
            px, py, w = matrix @ (u, v, 1.0)
            nodes.append((float(px / w), float(py / w)))
    mesh = Mesh(source="benchmark", rows=MESH_NODES, cols=MESH_NODES, interpolation="bilinear", points_px=tuple(nodes))
    return {"mesh": mesh}


def settings_for(base: Any, way: str) -> Any:
    """`base` with both eyes' geometry as `way` says."""
    from presenter.gpu.screen_regions import eye_regions, image_rect

    if way == "none":
        return base
    eyes = {}
    for region in eye_regions(base):
        picture = image_rect(region.rect, Fraction(*EYE_SIZE), base.transform(region.display_eye))
        rx, ry, _, _ = region.rect.pixels()
        x, y, width, height = picture.pixels()
        keys = _geometry((x - rx, y - ry, width, height), way)
        eyes[region.display_eye] = dataclasses.replace(base.transform(region.display_eye), **keys)
    return dataclasses.replace(base, **eyes)


def measure(manifest: str, *, rounds: int, refreshes: int) -> dict[str, dict[str, dict[str, list[float]]]]:
    """Drawing and CPU times (s) per mode and way."""
    from presenter.gpu.overlays import OverlayState
    from presenter.gpu.settings import CompositorSettings
    from presenter.gpu.stereo_plan import StereoPlan
    from presenter.media import open_stimulus, spec_from_manifest
    from presenter.output.offscreen import OffscreenOutput
    from presenter.rig import load_rig

    rig = load_rig(ROOT / "rigs" / "offscreen.toml")
    output = OffscreenOutput(CompositorSettings.from_rig(rig, size_px=SIZE))
    stimulus_id = output.preload(open_stimulus(spec_from_manifest(Path(manifest)), verify_checksums=False))
    plans = [StereoPlan.of(stimulus_id.description.stimulus_id, k, OverlayState(photodiode_white=k % 2 == 0))
             for k in range(FRAMES)]  # fmt: skip
    settings = {(mode, way): settings_for(CompositorSettings.from_rig(rig.with_mode(mode), size_px=SIZE), way)
                for mode in MODES for way in WAYS}  # fmt: skip
    times: dict[str, dict[str, dict[str, list[float]]]] = {
        kind: {mode: {way: [] for way in WAYS} for mode in MODES} for kind in ("wall", "cpu")
    }
    for _ in range(rounds):
        for mode in MODES:
            for way in WAYS:
                output.settings = settings[(mode, way)]
                timed(output, plans, refreshes, times["wall"][mode][way], times["cpu"][mode][way])
    output.close()
    return times


def summarise(times: dict[str, dict[str, dict[str, list[float]]]]) -> dict[str, dict[str, dict[str, float]]]:
    summary: dict[str, dict[str, dict[str, float]]] = {}
    for mode, ways in times["wall"].items():
        plain, cpu_plain = statistics.median(ways["none"]), statistics.median(times["cpu"][mode]["none"])
        summary[mode] = {
            way: {"median_ms": statistics.median(values) * 1e3, "p99_ms": percentile(values, 0.99) * 1e3,
                  "ratio": statistics.median(values) / plain,
                  "cpu_median_ms": statistics.median(times["cpu"][mode][way]) * 1e3,
                  "cpu_ratio": statistics.median(times["cpu"][mode][way]) / cpu_plain, "n": len(values)}
            for way, values in ways.items()
        }  # fmt: skip
    return summary


def table(result: dict[str, Any]) -> str:
    lines = [
        f"warp benchmark: {result['renderer']}, {result['cpus']} CPUs, load average {result['load_average']:.2f} "
        f"at start; {result['rounds']} rounds x {result['refreshes']} refreshes per mode and way; {SIZE[0]}x{SIZE[1]}, "
        f"768x576 per eye at 4:3, YUV 4:2:0; x plain: the median over the same mode without a geometry",
        f"{'mode':18}" + "".join(f" | {way + ' median':>14} {'p99':>7} {'x plain':>7} {'cpu x':>6}" for way in WAYS),
    ]
    for mode, ways in result["modes"].items():
        line = f"{mode:18}"
        for way in WAYS:
            row = ways[way]
            line += f" | {row['median_ms']:11.2f} ms {row['p99_ms']:7.2f} {row['ratio']:6.2f}x {row['cpu_ratio']:5.2f}x"
        lines.append(line)
    return "\n".join(lines)


def main() -> int:
    from protocol.util.command_line import add_json_option, positive_int, script_parser

    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/warp.py                          # the table",
            ".venv/bin/python benchmarks/warp.py --rounds 3 --refreshes 12 --json",
        ],
    )
    parser.add_argument("--rounds", type=positive_int, default=5, help="rounds over every mode and way (default 5)")
    parser.add_argument(
        "--refreshes", type=positive_int, default=24, help="refreshes per mode, way and round (default 24)"
    )
    add_json_option(parser, "print one JSON object instead of the table")
    args = parser.parse_args()
    load_average = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="warp-") as folder:
        manifest = write_stimuli(Path(folder), {Fraction(*EYE_SIZE)})[f"{Fraction(*EYE_SIZE)}"]
        times = measure(manifest, rounds=args.rounds, refreshes=args.refreshes)
    result = {"renderer": renderer_name(), "cpus": os.cpu_count(), "load_average": load_average, "rounds": args.rounds,
              "refreshes": args.refreshes, "size": f"{SIZE[0]}x{SIZE[1]}", "modes": summarise(times)}  # fmt: skip
    print(json.dumps(result) if args.json else table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
