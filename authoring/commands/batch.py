"""`authoring batch SPEC.toml --catalog DIR`: render a grid of variants of one scene into a catalog.

The spec names a base scene and axes of variation: time warps (a scale or a warp curve), motion
warps (displacements of DOFs at keys), models with the same DOF names (retargeted by name) and
materials. Every combination is one stimulus with a readable id built from the entries' names, its
parameters in the manifest's provenance (`variant.*`, with the retargeting report) and the hash of
its inputs (`batch.inputs_sha256`). A variant already in the catalog with the same inputs hash is
skipped, so running a batch again renders only what changed or failed; a stimulus of the same id
that no batch made is never replaced (the batch is refused).

Variants render in parallel, each in its own worker process with its own EGL context: a local
process pool (`--workers N`, default one per CPU), or the workers of a dask.distributed cluster
(`--scheduler tcp://HOST:PORT`; needs `pip install 'mirrorstim[cluster]'`, and every worker must see
the spec's files and the catalog folder at the same absolute paths). A failing variant is reported
(id and error, one line on stderr) and the others go on; the exit status is 1 when any failed.
Prints a summary (rendered, skipped, failed); progress goes to stderr. The workers of the
local pool end with the batch (killed or not), and no worker puts a variant into the catalog once
the batch has gone: run it again and it renders what is missing.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import importlib
import multiprocessing
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from authoring.batch.lifeline import bind_to_parent
from authoring.batch.run import BatchPlan, plan_batch, run_batch
from authoring.batch.spec import __doc__ as SPEC_FORMAT
from authoring.batch.spec import load_batch_spec
from authoring.errors import BatchError
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.progress import Progress

__all__ = ["executor_for", "register", "run", "share_cpus", "start_worker"]

MAX_WORKERS = 256
CONNECT_TIMEOUT_S = 30


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "batch",
        help="render a grid of variants of a scene (time, motion, model, material) into a catalog",
        description=__doc__.split("\n\n", 1)[1] + "\nThe spec file:\n\n" + (SPEC_FORMAT or "").split("\n\n", 1)[1],
        examples=[
            "authoring batch variants.toml --catalog stimuli --dry-run",
            "authoring batch variants.toml --catalog stimuli --workers 2",
            "authoring batch variants.toml --catalog /shared/stimuli --scheduler tcp://10.0.0.5:8786",
        ],
    )
    parser.add_argument("spec", metavar="SPEC.toml", type=Path, help="the batch spec")
    parser.add_argument("--catalog", type=Path, required=True, metavar="DIR", help="catalog folder (created)")
    parser.add_argument("--workers", type=int, metavar="N", help="worker processes of the local pool (default: CPUs)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="a dask.distributed scheduler, e.g. tcp://host:8786")
    parser.add_argument("--dry-run", action="store_true", help="list the variants, their ids and state; render nothing")
    add_json_option(parser)
    parser.set_defaults(func=run)


@contextlib.contextmanager
def executor_for(workers: int | None, scheduler: str | None) -> Iterator[cf.Executor]:
    """A process pool of `workers` (spawned: each worker starts clean, EGL included), or a dask cluster's."""
    if scheduler is not None:
        if workers is not None:
            raise BatchError(
                f"--workers {workers} with --scheduler {scheduler}: the cluster's workers render; give one of them"
            )
        try:
            distributed = importlib.import_module("distributed")
        except ImportError as exc:
            raise BatchError(f"--scheduler {scheduler}: dask.distributed is not installed "
                             f"(pip install 'mirrorstim[cluster]')") from exc  # fmt: skip
        try:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise BatchError(f"--scheduler {scheduler}: cannot connect ({exc})") from exc
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    cpus = os.cpu_count() or 1
    count = cpus if workers is None else workers
    if not 1 <= count <= MAX_WORKERS:
        raise BatchError(f"--workers {workers}: expected 1 to {MAX_WORKERS} worker processes")
    threads = max(1, cpus // count)
    with cf.ProcessPoolExecutor(
        max_workers=count,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=start_worker,
        initargs=(threads, os.getpid()),
    ) as pool:
        yield pool


def start_worker(threads: int, parent_pid: int) -> None:
    """A pool worker's first act: its share of the CPUs, and its life bound to the batch's."""
    share_cpus(threads)
    bind_to_parent(parent_pid)


def share_cpus(threads: int) -> None:
    """In a pool worker, before any GL: llvmpipe (Mesa's CPU renderer) rasterises with one thread per
    CPU in every process; N workers on N CPUs would run N x N threads. Each worker gets its share
    (a value the user set in LP_NUM_THREADS is kept; other drivers ignore it)."""
    os.environ.setdefault("LP_NUM_THREADS", str(threads))


def _dry_run(args: argparse.Namespace, plan: BatchPlan) -> int:
    rows = [(p.id, p.state, p.task.variant.names()) for p in plan.variants]
    lines = [
        f"{id_}  {state}  {' '.join(f'{axis}={name}' for axis, name in names.items())}" for id_, state, names in rows
    ]
    print_result(args, {"variants": [{"id": i, "state": s, "variant": dict(n)} for i, s, n in rows]}, lines)
    up = sum(1 for p in plan.variants if p.state == "up to date")
    print(f"{len(plan.variants)} variants: {up} up to date, {len(plan.variants) - up} to render", file=sys.stderr)
    return 0


def run(args: argparse.Namespace) -> int:
    spec = load_batch_spec(args.spec)
    plan = plan_batch(spec, args.catalog)
    if args.dry_run:
        return _dry_run(args, plan)
    todo = plan.to_render
    with executor_for(args.workers, args.scheduler) as executor:
        with Progress(len(todo), "batch", unit="variants") as progress:
            report = run_batch(
                plan, executor,
                on_progress=lambda done, _total, current: progress.update(
                    done - progress.done, note=f"rendering {current}" if current else ""
                ),
            )  # fmt: skip
    for outcome in report.failed:
        print(f"authoring batch: variant {outcome.id!r} failed: {outcome.error}", file=sys.stderr)
    print_result(args, report.summary() | {"catalog": str(args.catalog)})
    return 1 if report.failed else 0
