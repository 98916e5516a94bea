"""Benchmark: the built-in hand's skin over random poses (its tip-to-skin target), and its cost.

Over --poses random poses, uniform within every DOF's limits (seeded), it reports for the right hand:

- tip-to-skin distance (each tip node to the nearest point of the posed skin), linear and
  dual-quaternion blending: the largest and the 99th percentile, against the target <= 1 mm;
- the smallest share of its rest volume any joint region keeps (`authoring.model.skin_checks`);
- how deep the fingers press into each other from rest to fist;
- the time to build the hand (skin, weights, tips, nails) in a fresh process, and the skin's size.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from authoring.animation.pose_animations import fist_animation  # noqa: E402
from authoring.model.hand import SKIN_NODE  # noqa: E402
from authoring.model.library import load_model  # noqa: E402
from authoring.model.skin_checks import joint_volumes_m3, penetration_m, tip_distances_m  # noqa: E402
from protocol.util.command_line import add_json_option, non_negative_int, positive_int, script_parser  # noqa: E402

TARGET_TIP_M = 0.001
_BUILD = "import time; t = time.perf_counter(); from authoring.model.hand import right_hand; right_hand(); print(time.perf_counter() - t)"


def measure(poses: int, seed: int) -> dict[str, Any]:
    model = load_model("hand-right")
    lo, hi = model.dofs.limits()
    q = np.random.default_rng(seed).uniform(lo, hi, size=(poses, len(lo)))
    out: dict[str, Any] = {"poses": poses, "seed": seed}
    for method in ("linear", "dual-quaternion"):
        d = tip_distances_m(model, q, method)  # type: ignore[arg-type]
        out[f"tip_max_mm_{method}"] = round(float(d.max()) * 1000, 4)
        out[f"tip_p99_mm_{method}"] = round(float(np.percentile(d, 99)) * 1000, 4)
        out[f"tip_max_mm_per_tip_{method}"] = {
            t: round(float(v) * 1000, 4) for t, v in zip(model.tips, d.max(axis=0), strict=True)
        }
    joints = ["r_thumb1", "r_thumb2", "r_thumb3"] + [
        f"r_{f}{k}" for f in ("index", "middle", "ring", "pinky") for k in (1, 2, 3)
    ]
    rest = joint_volumes_m3(model, np.zeros((1, len(lo))), joints)[0]
    sample = q[: min(poses, 200)]
    for method in ("linear", "dual-quaternion"):
        kept = (joint_volumes_m3(model, sample, joints, method) / rest).min(axis=0)  # type: ignore[arg-type]
        out[f"volume_kept_min_{method}"] = {j: round(float(v), 3) for j, v in zip(joints, kept, strict=True)}
    fist = fist_animation(model, frames=25).frames(model).dofs_rad
    pairs = [
        ("index", "middle"),
        ("middle", "ring"),
        ("ring", "pinky"),
        ("pinky", "ring"),
        ("thumb", "index"),
        ("thumb", "middle"),
    ]
    out["fist_penetration_mm"] = {
        f"{a}>{b}": round(float(penetration_m(model, fist, a, b).max()) * 1000, 2) for a, b in pairs
    }
    mesh = model.graph.node(SKIN_NODE).mesh
    assert mesh is not None
    out["skin_vertices"], out["skin_faces"] = len(mesh.vertices_m), len(mesh.faces)
    builds = [float(subprocess.run([sys.executable, "-c", _BUILD], capture_output=True, text=True, check=True, cwd=ROOT).stdout)
              for _ in range(3)]  # fmt: skip
    out["build_seconds_best_of_3"] = round(min(builds), 3)
    out["tip_target_met"] = (
        out["tip_max_mm_linear"] <= TARGET_TIP_M * 1000 and out["tip_max_mm_dual-quaternion"] <= TARGET_TIP_M * 1000
    )
    return out


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/skin.py              # 1000 poses",
            ".venv/bin/python benchmarks/skin.py --poses 100  # quicker",
            ".venv/bin/python benchmarks/skin.py --json       # one JSON object instead of the lines",
        ],
    )
    parser.add_argument("--poses", type=positive_int, default=1000, help="random poses (default 1000)")
    parser.add_argument("--seed", type=non_negative_int, default=19, help="the poses' random seed (default 19)")
    add_json_option(parser, "print one JSON object")
    args = parser.parse_args()
    result = measure(args.poses, args.seed)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"skin benchmark: hand-right, {args.poses} random poses within the limits (seed {args.seed}); "
          f"skin {result['skin_vertices']} vertices, {result['skin_faces']} faces; built in {result['build_seconds_best_of_3']} s")  # fmt: skip
    for method in ("linear", "dual-quaternion"):
        print(
            f"tip-to-skin distance, {method}: max {result[f'tip_max_mm_{method}']} mm, p99 {result[f'tip_p99_mm_{method}']} mm"
        )
    print(f"target <= 1 mm over every pose: {'met' if result['tip_target_met'] else 'NOT met'}")
    for method in ("linear", "dual-quaternion"):
        kept = result[f"volume_kept_min_{method}"]
        print(
            f"joint regions, smallest share of rest volume kept ({method}): "
            + ", ".join(f"{j} {v:.0%}" for j, v in kept.items())
        )
    print(
        "fingers into fingers, rest to fist (mm): "
        + ", ".join(f"{k} {v}" for k, v in result["fist_penetration_mm"].items())
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
