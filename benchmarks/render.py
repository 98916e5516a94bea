"""Benchmark: rendering a scene in stereo into a stimulus, encoding included, against the render target.

The scene is `authoring render --example`'s: the default right hand reaching for and grasping the
ball, two calibrated cameras, 768x288 per eye, M-JPEG, drawn offscreen (moderngl on EGL; llvmpipe
here). Each case renders --frames stereo pairs into a fresh catalog through `render_stimulus`, the
code `authoring render` runs, and reports:

- pairs per second, from the first frame drawn to the stimulus in the catalog (checksums included);
- the share of that time in drawing (GL commands until finished), read-back, encoding (RGB -> YUV and
  M-JPEG, while the next frames draw), checksums (decoding the written file back for the manifest) and
  waiting for the background movie; stages overlap in threads, so the shares need not add up to 1;
- the machine baseline, measured in the same run just before each case: M-JPEG encoding of the same
  number of already rendered pairs (no drawing), in pairs per second, and the case's ratio to it.

Cases: without a background, and over a recorded 768x288 background movie (a test-pattern stimulus
of the same length, decoded frame for frame behind the render); with --msaa-sweep also at 1 and 2
samples per pixel. The hand is the built-in skinned one (blended in the vertex shader); each case is
also run with a rigid mannequin of the same hand (a capsule hull per phalanx
and a hull for the palm on the same skeleton and DOFs, about 7,000 faces), so `skinned / rigid` is the
cost of the skin measured in the same run. `--draw-only` times drawing and read-back alone, the two
hands interleaved, which the machine's load disturbs less than the encoding stages.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from authoring.export import Encoding, write_stimulus  # noqa: E402
from authoring.model.graph import MeshData, Node  # noqa: E402
from authoring.model.hand_shape import CHAINS, RADII_M  # noqa: E402
from authoring.model.hand_skin import SKIN_RGBA  # noqa: E402
from authoring.model.library import load_model, save_model  # noqa: E402
from authoring.model.model import Model  # noqa: E402
from authoring.render.example import write_example_scene  # noqa: E402
from authoring.render.job import RenderJob, prepare  # noqa: E402
from authoring.render.pipeline import render_frames, render_stimulus  # noqa: E402
from authoring.render.scene import load_scene  # noqa: E402
from protocol.testpattern import iter_stereo_frames  # noqa: E402
from protocol.util.command_line import add_json_option, positive_int, script_parser  # noqa: E402

TARGET_PAIRS_PER_S = 100.0


def _hull(centres: list[Any], radii: list[float], squash_z: float) -> MeshData:
    """The convex hull of squashed spheres (the rigid mannequin's segments)."""
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=1.0).vertices * np.array([1.0, 1.0, squash_z])
    points = np.concatenate([np.asarray(c) + r * sphere for c, r in zip(centres, radii, strict=True)])
    hull = trimesh.convex.convex_hull(points)
    return MeshData(vertices_m=np.asarray(hull.vertices), faces=np.asarray(hull.faces), color_rgba=SKIN_RGBA)


def rigid_hand(folder: Path) -> Path:
    """The built-in right hand's skeleton and DOFs dressed as a rigid mannequin, without a skin:
    a capsule hull per phalanx and per ulnar metacarpal, one hull for the palm (written as a .glb)."""
    model = load_model("hand-right")
    world = dict(zip(model.graph.names, model.graph.rest_world(), strict=True))
    meshes: dict[str, MeshData] = {}
    palm_centres: list[Any] = [[0.012, 0.004, 0.0], [-0.012, 0.004, 0.0]]
    palm_radii = [0.016, 0.016]
    for digit, names in CHAINS.items():
        nodes = ["r_" + n for n in names]
        radii = RADII_M[digit]
        for k, node in enumerate(nodes):
            if k + 1 < len(nodes):
                length = float(np.linalg.norm(model.graph.node(nodes[k + 1]).parent_from_node[:3, 3]))
            else:
                length = float(model.graph.node(f"r_{digit}_distal_tip").parent_from_node[1, 3])
            if digit in ("index", "middle") and k == 0:  # these metacarpals are part of the palm
                palm_centres += [world[node][:3, 3], world[nodes[1]][:3, 3]]
                palm_radii += [radii[1] + 0.002] * 2
                continue
            meshes[node] = _hull([[0.0, 0.0, 0.0], [0.0, length, 0.0]], [radii[k], radii[k + 1]], 0.85)
    meshes["r_wrist"] = _hull(palm_centres, palm_radii, 1.25)
    nodes_out = [
        Node(name=n.name, parent=n.parent, parent_from_node=n.parent_from_node, mesh=meshes.get(n.name))
        for n in model.graph.nodes if n.mesh is None or n.mesh.skin is None
    ]  # fmt: skip
    rigid = Model(name="hand-right-rigid", graph=model.graph.replace(nodes_out), dofs=model.dofs)
    path, _ = save_model(rigid, folder / "hand-rigid.glb")
    return path


def _job(folder: Path, frames: int, msaa: int, background: bool, hand: str = "skinned") -> RenderJob:
    scene_path = write_example_scene(folder / f"scene-{msaa}-{int(background)}-{hand}", frames=frames)
    if hand == "rigid":
        text = scene_path.read_text(encoding="utf-8")
        scene_path.write_text(text.replace('model = "hand-right"', f'model = "{rigid_hand(scene_path.parent).name}"'))
    scene = load_scene(scene_path)
    output = dataclasses.replace(scene.output, msaa=msaa)
    if background:
        output = dataclasses.replace(output, background_stimulus="recording", background_catalog=folder / "recording")
    return prepare(dataclasses.replace(scene, output=output))


def _baseline(pairs: list[Any], folder: Path) -> float:
    """M-JPEG encoding (and checksums) of already rendered pairs: the machine's speed right now."""
    target = folder / "baseline"
    shutil.rmtree(target, ignore_errors=True)
    started = time.perf_counter()
    write_stimulus(
        target, "baseline", [p[0] for p in pairs], [p[1] for p in pairs], fps=50, encoding=Encoding(codec="mjpeg")
    )
    return len(pairs) / (time.perf_counter() - started)


def run_case(
    folder: Path, frames: int, msaa: int, background: bool, repeat: int, hand: str = "skinned"
) -> dict[str, Any]:
    job = _job(folder, frames, msaa, background, hand)
    sample = list(render_frames(job, 0, min(frames, 50)))
    pairs = (sample * (frames // len(sample) + 1))[:frames]
    best: dict[str, Any] | None = None
    for run in range(repeat):
        baseline = _baseline(pairs, folder)
        catalog = folder / f"out-{run}"
        shutil.rmtree(catalog, ignore_errors=True)
        result = render_stimulus(job, catalog=catalog, stimulus_id="grasp")
        stages = result.stages
        seconds = result.seconds
        row = {
            "hand": hand,
            "msaa": msaa,
            "background": "recorded movie" if background else "colour",
            "pairs": result.frames,
            "pairs_per_second": round(result.pairs_per_second, 1),
            "seconds": round(seconds, 3),
            "share_draw": round(stages.draw / seconds, 3),
            "share_read_back": round(stages.read_back / seconds, 3),
            "share_encode": round(stages.encode / seconds, 3),
            "share_checksums": round(stages.checksums / seconds, 3),
            "share_background_wait": round(stages.waiting_for_background / seconds, 3),
            "baseline_encode_pairs_per_second": round(baseline, 1),
            "ratio_to_baseline": round(result.pairs_per_second / baseline, 3),
            "bytes": result.bytes,
        }
        if best is None or row["pairs_per_second"] > best["pairs_per_second"]:
            best = row
    assert best is not None
    return best


def table(result: dict[str, Any]) -> str:
    lines = [
        f"render benchmark: {result['frames']} stereo pairs of 768x288, example scene (hand grasping a ball), "
        f"M-JPEG; best of {result['repeat']}; {result['renderer']}",
        "",
        "| hand | msaa | background | pairs/s | draw | read-back | encode | checksums | bg wait | baseline encode pairs/s | ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in result["cases"]:
        lines.append(
            f"| {row['hand']} | {row['msaa']} | {row['background']} | {row['pairs_per_second']} | {row['share_draw']:.0%} | "
            f"{row['share_read_back']:.0%} | {row['share_encode']:.0%} | {row['share_checksums']:.0%} | "
            f"{row['share_background_wait']:.0%} | {row['baseline_encode_pairs_per_second']} | {row['ratio_to_baseline']} |"
        )
    met = [row for row in result["cases"] if row["msaa"] == 4 and row["hand"] == "skinned"]
    verdict = ", ".join(
        f"{row['background']}: {row['pairs_per_second']} ({'met' if row['pairs_per_second'] >= TARGET_PAIRS_PER_S else 'NOT met'})"
        for row in met
    )
    ratios = ", ".join(f"msaa {m} {b}: {r}" for (m, b), r in result["skinned_over_rigid"].items())
    lines += ["", f"target >= {TARGET_PAIRS_PER_S:g} pairs/s at msaa 4 (the default), skinned hand: {verdict}",
              f"skinned / rigid pairs per second: {ratios}", result["load_average"]]  # fmt: skip
    return "\n".join(lines)


def draw_only(folder: Path, frames: int, repeat: int) -> dict[str, Any]:
    """Drawing and read-back alone (no encoding), the skinned hand and the rigid mannequin interleaved, best of `repeat`."""
    jobs = {hand: _job(folder, frames, 4, False, hand) for hand in ("skinned", "rigid")}
    for job in jobs.values():
        list(render_frames(job, 0, min(frames, 10)))  # warm: shaders compiled, pages touched
    best = dict.fromkeys(jobs, 0.0)
    for _ in range(repeat):
        for hand, job in jobs.items():
            started = time.perf_counter()
            count = sum(1 for _ in render_frames(job, 0, frames))
            best[hand] = max(best[hand], count / (time.perf_counter() - started))
    return {"skinned": round(best["skinned"], 1), "rigid": round(best["rigid"], 1),
            "skinned_over_rigid": round(best["skinned"] / best["rigid"], 3)}  # fmt: skip


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/render.py              # the full run (200 pairs, best of 3)",
            ".venv/bin/python benchmarks/render.py --quick      # 50 pairs, one run",
            ".venv/bin/python benchmarks/render.py --json       # one JSON object instead of the table",
            ".venv/bin/python benchmarks/render.py --draw-only  # drawing alone, skinned and rigid interleaved",
        ],
    )
    add_json_option(parser, "print one JSON object")
    parser.add_argument("--quick", action="store_true", help="50 pairs, one run")
    parser.add_argument("--frames", type=positive_int, help="stereo pairs per case (default 200, --quick 50)")
    parser.add_argument(
        "--repeat", type=positive_int, help="runs per case, the fastest reported (default 3, --quick 1)"
    )
    parser.add_argument("--msaa-sweep", action="store_true", help="also 1 and 2 samples per pixel")
    parser.add_argument("--draw-only", action="store_true",
                        help="only draw and read back (no encoding), skinned and rigid interleaved: the quieter ratio")  # fmt: skip
    args = parser.parse_args()
    frames = args.frames or (50 if args.quick else 200)
    repeat = args.repeat or (1 if args.quick else 3)
    before = os.getloadavg()
    if args.draw_only:
        with tempfile.TemporaryDirectory(prefix="mirrorstim-bench-render-") as tmp:
            only = draw_only(Path(tmp), frames, repeat)
        after = os.getloadavg()
        only["load_average"] = (
            f"load average (1 min) {before[0]:.2f} before, {after[0]:.2f} after ({os.cpu_count()} CPUs)"
        )
        print(json.dumps(only) if args.json else
              f"draw + read-back only, {frames} pairs of 768x288, msaa 4, best of {repeat}: skinned {only['skinned']} pairs/s, "
              f"rigid mannequin {only['rigid']} pairs/s, skinned / rigid {only['skinned_over_rigid']}; {only['load_average']}")  # fmt: skip
        return 0
    with tempfile.TemporaryDirectory(prefix="mirrorstim-bench-render-") as tmp:
        folder = Path(tmp)
        recording = list(iter_stereo_frames(frames, 768, 288))
        write_stimulus(folder / "recording", "recording", [p[0] for p in recording], [p[1] for p in recording], fps=50,
                       catalog=folder / "recording")  # fmt: skip
        cases = []
        for msaa in (1, 2, 4) if args.msaa_sweep else (4,):
            for background in (False, True):
                for hand in ("skinned", "rigid"):
                    cases.append(run_case(folder, frames, msaa, background, repeat, hand))
        renderer = json.loads((folder / "out-0" / "grasp.stim.toml").read_text().split("renderer = ")[1].split("\n")[0])
    after = os.getloadavg()
    result = {
        "frames": frames,
        "repeat": repeat,
        "renderer": renderer,
        "cases": cases,
        "skinned_over_rigid": {
            (a["msaa"], a["background"]): round(a["pairs_per_second"] / b["pairs_per_second"], 3)
            for a in cases
            for b in cases
            if a["hand"] == "skinned"
            and b["hand"] == "rigid"
            and (a["msaa"], a["background"]) == (b["msaa"], b["background"])
        },  # fmt: skip
        "target_pairs_per_second": TARGET_PAIRS_PER_S,
        "load_average": f"load average (1 min) {before[0]:.2f} before, {after[0]:.2f} after ({os.cpu_count()} CPUs)",
        "command": " ".join(["benchmarks/render.py", *sys.argv[1:]]),
    }
    if args.json:
        result["skinned_over_rigid"] = {f"msaa {m} {b}": r for (m, b), r in result["skinned_over_rigid"].items()}
        print(json.dumps(result))
    else:
        print(table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
