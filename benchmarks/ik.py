"""Benchmark of the IK solvers on tracked-hand-like sequences, against the IK targets.

The default right hand (25 DOFs) follows a smooth random motion for N frames at 50 fps (every DOF a
sum of two sinusoids inside its limits, the root drifting and turning; the root is known to the solver,
as the animator's). Goals are the 5 fingertips of the true pose plus 2 mm Gaussian noise per axis.
Each solver is warm-started from its own previous frame (the first frame from rest) and minimises the
same cost (eq. 2 + barrier eq. 3 + prior, default parameters). Reported per solver: median and p99
time per frame, median final cost, iterations, converged frames; then the fast solver's cost against
the paper's on the same frames (ratio, share of frames where it is no higher) and the time ratio;
then time per frame against the number of active DOFs (finger chains added one by one).
"""

from __future__ import annotations

import json
import os
import platform
import time
from typing import Any

import numpy as np

from authoring.ik import IKProblem, solve
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.model import Model
from authoring.model.rotations import quaternion_from_axis_angle, rigid_transform
from protocol.util.command_line import add_json_option, non_negative_int, positive_int, script_parser

FPS = 50.0
NOISE_M = 0.002
CHAINS = {
    "index": ("r_index",),
    "+middle": ("r_index", "r_middle"),
    "+thumb": ("r_index", "r_middle", "r_thumb"),
    "+ring": ("r_index", "r_middle", "r_thumb", "r_ring"),
    "+pinky": ("r_index", "r_middle", "r_thumb", "r_ring", "r_pinky"),
    "+wrist": ("r_index", "r_middle", "r_thumb", "r_ring", "r_pinky", "r_wrist"),
}


def sequence(model: Model, frames: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """True DOFs `(F, D)` and root transforms `(F, 4, 4)` of a smooth random motion."""
    rng = np.random.default_rng(seed)
    lo, hi = model.dofs.limits()
    t = np.arange(frames) / FPS
    d = len(lo)
    f1, f2 = rng.uniform(0.1, 0.6, d), rng.uniform(0.6, 1.5, d)
    p1, p2 = rng.uniform(0, 2 * np.pi, (2, d))
    wave = 0.65 * np.sin(2 * np.pi * f1 * t[:, None] + p1) + 0.35 * np.sin(2 * np.pi * f2 * t[:, None] + p2)
    q = lo + (hi - lo) * (0.5 + 0.42 * wave)
    position = np.stack([0.05 * np.sin(0.3 * t), 0.03 * np.cos(0.2 * t), 0.5 + 0.02 * np.sin(0.5 * t)], axis=1)
    quat = quaternion_from_axis_angle(np.tile([0.3, 1.0, 0.2], (frames, 1)), 0.4 * np.sin(0.4 * t))
    return q, rigid_transform(position, quat)


def run_solver(
    model: Model,
    goals: np.ndarray,
    roots: np.ndarray,
    solver: str,
    frames: int,
    active: list[str] | None = None,
    start: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Warm-started solves of the first `frames` frames; per-frame seconds, cost, iterations, converged."""
    x = model.dofs.rest() if start is None else start.copy()
    seconds, cost, iterations, converged, solutions = [], [], [], [], []
    for f in range(frames):
        t0 = time.perf_counter()  # the frame's whole cost: building the problem, solving, the report
        problem = IKProblem(
            model, dict(zip(model.tips, goals[f], strict=True)), world_from_model=roots[f], active=active
        )
        result = solve(problem, solver=solver, start=x)  # type: ignore[arg-type]
        seconds.append(time.perf_counter() - t0)
        x = result.dofs_rad
        cost.append(result.cost)
        iterations.append(result.iterations)
        converged.append(result.converged)
        solutions.append(x)
    return {
        "seconds": np.array(seconds), "cost": np.array(cost), "iterations": np.array(iterations),
        "converged": np.array(converged), "dofs": np.array(solutions),
    }  # fmt: skip


def summary(r: dict[str, np.ndarray]) -> dict[str, float]:
    ms = r["seconds"] * 1e3
    return {
        "frames": int(ms.size), "median_ms": float(np.median(ms)), "p99_ms": float(np.percentile(ms, 99)),
        "median_cost": float(np.median(r["cost"])), "mean_cost": float(np.mean(r["cost"])),
        "median_iterations": float(np.median(r["iterations"])), "converged_share": float(np.mean(r["converged"])),
    }  # fmt: skip


def dof_scaling(
    model: Model, q_true: np.ndarray, roots: np.ndarray, frames: int, seed: int, paper_frames: int
) -> list[dict[str, Any]]:
    """Median time per frame against the number of active DOFs (inactive DOFs held at rest)."""
    kin = Kinematics(model)
    rows = []
    for label, prefixes in CHAINS.items():
        active = [n for n in model.dofs.names if n.startswith(prefixes)]
        q = q_true[:frames].copy()
        idle = np.array([n not in active for n in model.dofs.names])
        q[:, idle] = model.dofs.rest()[idle]
        goals = kin.tips(q, roots[:frames]) + np.random.default_rng(seed + 1).normal(
            0, NOISE_M, (frames, len(model.tips), 3)
        )
        fast = run_solver(model, goals, roots, "fast", frames, active)
        row: dict[str, Any] = {
            "chains": label,
            "dofs": len(active),
            "fast_median_ms": float(np.median(fast["seconds"]) * 1e3),
        }
        if paper_frames:
            paper = run_solver(model, goals, roots, "paper", min(paper_frames, frames), active)
            row["paper_median_ms"] = float(np.median(paper["seconds"]) * 1e3)
            row["cost_ratio_fast_over_paper"] = float(np.median(fast["cost"][: paper["cost"].size] / paper["cost"]))
        rows.append(row)
    return rows


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__,
        examples=[
            ".venv/bin/python benchmarks/ik.py --frames 500 --paper-frames 40 --dof-frames 40 --dof-paper-frames 5",
            ".venv/bin/python benchmarks/ik.py --frames 100 --paper-frames 10 --dof-paper-frames 0   # quicker",
            ".venv/bin/python benchmarks/ik.py --json                                                # one JSON object",
        ],
    )
    parser.add_argument("--frames", type=positive_int, default=500, help="frames of the sequence (default 500)")
    parser.add_argument("--paper-frames", type=positive_int, default=500, help="frames for the paper's (slow) solver")
    parser.add_argument("--dof-frames", type=positive_int, default=100, help="frames per row of the DOF-count table")
    parser.add_argument(
        "--dof-paper-frames", type=non_negative_int, default=20, help="paper-solver frames per DOF-count row (0: skip)"
    )
    parser.add_argument("--seed", type=non_negative_int, default=1, help="the motion's random seed (default 1)")
    add_json_option(parser, "print one JSON object instead of the tables")
    args = parser.parse_args()

    model = load_model("hand-right")
    q_true, roots = sequence(model, args.frames, args.seed)
    tips = Kinematics(model).tips(q_true, roots)
    goals = tips + np.random.default_rng(args.seed).normal(0, NOISE_M, tips.shape)

    fast = run_solver(model, goals, roots, "fast", args.frames)
    n = min(args.paper_frames, args.frames)
    paper = run_solver(model, goals, roots, "paper", n)
    same = slice(0, n)
    ratio = fast["cost"][same] / paper["cost"]
    gap = (paper["cost"] - fast["cost"][same]) / fast["cost"][same]
    # The same start for both: the paper's solver from the fast solver's previous-frame solution.
    same_start = []
    for f in range(1, min(50, args.frames)):
        problem = IKProblem(model, dict(zip(model.tips, goals[f], strict=True)), world_from_model=roots[f])
        same_start.append(
            (solve(problem, solver="paper", start=fast["dofs"][f - 1]).cost - fast["cost"][f]) / fast["cost"][f]
        )
    residual_fast = np.linalg.norm(Kinematics(model).tips(fast["dofs"], roots) - goals, axis=-1) * 1e3
    result: dict[str, Any] = {
        "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
        "load_1min_at_end": os.getloadavg()[0],  # the machine may be shared: timings are wall clock
        "model": model.name, "dofs": len(model.dofs), "tips": len(model.tips), "noise_m": NOISE_M, "fps": FPS,
        "fast": summary(fast), "paper": summary(paper),
        "fast_residual_mm": {"median": float(np.median(residual_fast)), "p99": float(np.percentile(residual_fast, 99))},
        "comparison": {
            "frames": n,
            "cost_ratio_fast_over_paper_median": float(np.median(ratio)),
            "cost_ratio_fast_over_paper_max": float(np.max(ratio)),
            "share_fast_no_higher": float(np.mean(fast["cost"][same] <= paper["cost"] * (1 + 1e-9))),
            "paper_gap_over_fast_median": float(np.median(gap)),
            "paper_gap_over_fast_p99": float(np.percentile(gap, 99)),
            "time_ratio_paper_over_fast_median": float(np.median(paper["seconds"]) / np.median(fast["seconds"][same])),
        },
        "dof_scaling": dof_scaling(model, q_true, roots, min(args.dof_frames, args.frames), args.seed, args.dof_paper_frames),
    }  # fmt: skip
    if same_start:
        result["comparison"]["paper_same_start_gap_median"] = float(np.median(same_start))
        result["comparison"]["paper_same_start_frames"] = len(same_start)
    result["targets"] = {
        "fast_median_le_2ms": result["fast"]["median_ms"] <= 2.0,
        "fast_cost_le_paper": result["comparison"]["share_fast_no_higher"] == 1.0,
        "paper_converged_share": result["paper"]["converged_share"],
    }
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(
        f"IK benchmark: {model.name}, {len(model.dofs)} DOFs, {len(model.tips)} tip goals, "
        f"{NOISE_M * 1e3:.0f} mm noise, warm-started"
    )
    print(f"{'solver':<8}{'frames':>7}{'median ms':>11}{'p99 ms':>9}{'median cost':>13}{'iters':>7}{'converged':>10}")
    for name in ("fast", "paper"):
        s = result[name]
        print(
            f"{name:<8}{s['frames']:>7}{s['median_ms']:>11.2f}{s['p99_ms']:>9.2f}{s['median_cost']:>13.5f}"
            f"{s['median_iterations']:>7.0f}{s['converged_share']:>10.1%}"
        )
    c = result["comparison"]
    print(
        f"fast/paper cost on the same {c['frames']} frames: median {c['cost_ratio_fast_over_paper_median']:.4f}, "
        f"max {c['cost_ratio_fast_over_paper_max']:.4f}; fast no higher on {c['share_fast_no_higher']:.1%} of frames"
    )
    print(
        f"paper's solver stops {c['paper_gap_over_fast_median']:.2%} (median, p99 {c['paper_gap_over_fast_p99']:.2%}) "
        f"above the fast cost (from the fast solver's own start: {c.get('paper_same_start_gap_median', float('nan')):.2%})"
    )
    print(
        f"time paper/fast: {c['time_ratio_paper_over_fast_median']:.0f}x; "
        f"fast residual median {result['fast_residual_mm']['median']:.2f} mm"
    )
    print(f"{'chains':<10}{'dofs':>5}{'fast ms':>9}{'paper ms':>10}{'cost fast/paper':>17}")
    for row in result["dof_scaling"]:
        print(
            f"{row['chains']:<10}{row['dofs']:>5}{row['fast_median_ms']:>9.2f}{row.get('paper_median_ms', float('nan')):>10.1f}"
            f"{row.get('cost_ratio_fast_over_paper', float('nan')):>17.4f}"
        )
    print("targets: " + ", ".join(f"{k}={v}" for k, v in result["targets"].items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
