"""Running a batch: plan (ids, inputs hashes, what is up to date), then render the rest on an Executor.

`plan_batch(spec, catalog)` prepares the base scene once (so a scene that cannot render is refused
before any worker starts), hashes every variant's inputs and marks a variant `up to date` when the
catalog folder holds its manifest, the manifest records that hash and its media files exist. A
stimulus of a variant's id that no batch made (rendered by hand, recorded) is never replaced: the
plan is refused.

`run_batch(plan, executor)` submits every other variant to any `concurrent.futures.Executor` (a
`ProcessPoolExecutor`, or a dask.distributed `Client.get_executor()`: the same code), and, in this
process only, adds each rendered stimulus to `catalog.toml` as it arrives (workers never write the
catalog file, so they cannot race on it). A variant that fails is reported with its id and error and
the others go on. `on_progress(done, total, current)` is called as variants finish, and about once a
second in between; `current` is the id of the oldest variant still rendering.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from authoring.batch.spec import BatchSpec
from authoring.batch.variant import HASH_KEY, VariantOutcome, VariantTask, animated_actor, inputs_sha256, render_variant
from authoring.errors import BatchError
from authoring.render.job import prepare
from authoring.render.scene import load_scene
from protocol.errors import StimulusFormatError
from protocol.stimulus import MANIFEST_SUFFIX, ManifestEntry, add_to_catalog, catalog_path, read_catalog, read_manifest

__all__ = ["BatchPlan", "BatchReport", "PlannedVariant", "plan_batch", "run_batch"]

log = logging.getLogger(__name__)

State = Literal["up to date", "new", "stale"]
OnProgress = Callable[[int, int, str], None]
POLL_S = 1.0


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannedVariant:
    task: VariantTask
    state: State
    registered: bool  # listed in catalog.toml already

    @property
    def id(self) -> str:
        return self.task.variant.id


@dataclass(frozen=True, slots=True, kw_only=True)
class BatchPlan:
    spec: BatchSpec
    catalog: Path
    variants: tuple[PlannedVariant, ...]

    @property
    def to_render(self) -> tuple[PlannedVariant, ...]:
        return tuple(p for p in self.variants if p.state != "up to date")


@dataclass(frozen=True, slots=True, kw_only=True)
class BatchReport:
    """The ids skipped (up to date), the outcomes of those rendered, in the spec's order."""

    skipped: tuple[str, ...]
    outcomes: tuple[VariantOutcome, ...]

    @property
    def failed(self) -> tuple[VariantOutcome, ...]:
        return tuple(o for o in self.outcomes if not o.ok)

    @property
    def rendered(self) -> tuple[VariantOutcome, ...]:
        return tuple(o for o in self.outcomes if o.ok)

    def summary(self) -> dict[str, object]:
        return {
            "variants": len(self.skipped) + len(self.outcomes),
            "rendered": [o.id for o in self.rendered],
            "skipped": list(self.skipped),
            "failed": [{"id": o.id, "error": o.error} for o in self.failed],
            "seconds": round(sum(o.seconds for o in self.outcomes), 3),
        }


def _state(catalog: Path, stimulus_id: str, digest: str) -> State:
    manifest_path = catalog / f"{stimulus_id}{MANIFEST_SUFFIX}"
    if not manifest_path.exists():
        return "new"
    try:
        manifest = read_manifest(manifest_path, check_media=True)
    except StimulusFormatError as exc:
        log.info("variant %s: its manifest cannot be used (%s): rendering it again", stimulus_id, exc)
        return "stale"
    if HASH_KEY not in manifest.provenance:
        raise BatchError(f"catalog '{catalog}' holds a stimulus {stimulus_id!r} that no batch made (its manifest has no "
                         f"{HASH_KEY}): a batch does not replace it; remove it or rename the spec's id or entries")  # fmt: skip
    return "up to date" if manifest.provenance[HASH_KEY] == digest else "stale"


def _check_motion_dofs(spec: BatchSpec, names: tuple[str, ...]) -> None:
    """A motion warp of a DOF the scene's model lacks would fail every variant it is in: refuse it now."""
    seen: set[str] = set()
    for variant in spec.variants:
        motion = variant.motion
        if motion is None or motion.name in seen:
            continue
        seen.add(motion.name)
        for dof in motion.dofs:
            if dof not in names:
                raise BatchError(f"batch spec '{spec.path}' [[motion]] {motion.name!r} dofs: {dof!r} is not a DOF of "
                                 f"the scene's model (its DOFs: {', '.join(names)})")  # fmt: skip


def plan_batch(spec: BatchSpec, catalog: Path) -> BatchPlan:
    """Every variant of `spec` with its inputs hash and whether `catalog` holds it up to date."""
    scene = load_scene(spec.scene)
    base = prepare(scene)  # refuses a base scene that cannot render, before any worker starts
    _check_motion_dofs(spec, base.actors[animated_actor(scene, spec.actor)[0]].model.dofs.names)
    files = [("scene", scene.path), *base.inputs]
    listed: tuple[str, ...] = ()
    if catalog_path(catalog).exists():
        try:
            listed = read_catalog(catalog, check_files=False).ids
        except StimulusFormatError as exc:
            raise BatchError(f"--catalog '{catalog}': {exc}") from exc
    planned = []
    for variant in spec.variants:
        digest = inputs_sha256(variant, files, scene.variant)
        task = VariantTask(variant=variant, scene=spec.scene.resolve(), actor=spec.actor, catalog=catalog.resolve(),
                           inputs_sha256=digest, spec_name=spec.path.name, parent_pid=os.getpid())  # fmt: skip
        planned.append(
            PlannedVariant(task=task, state=_state(catalog, variant.id, digest), registered=variant.id in listed)
        )
    return BatchPlan(spec=spec, catalog=catalog, variants=tuple(planned))


def _register(catalog: Path, ids: list[str]) -> None:
    if ids:
        add_to_catalog(catalog, [ManifestEntry(id=i, manifest=f"{i}{MANIFEST_SUFFIX}") for i in ids])


def run_batch(plan: BatchPlan, executor: cf.Executor, *, on_progress: OnProgress | None = None) -> BatchReport:
    """Render what `plan` marks to render on `executor`; see the module docstring."""
    plan.catalog.mkdir(parents=True, exist_ok=True)
    # up to date but not listed (a batch stopped between a render and its catalog entry): list it now
    _register(plan.catalog, [p.id for p in plan.variants if p.state == "up to date" and not p.registered])
    todo = plan.to_render
    futures = {executor.submit(render_variant, p.task): p.id for p in todo}
    order = list(futures.values())
    outcomes: dict[str, VariantOutcome] = {}
    pending = set(futures)

    def report() -> None:
        if on_progress is not None:
            current = next((i for i in order if i not in outcomes), "")
            on_progress(len(outcomes), len(todo), current)

    try:
        while pending:
            done, pending = cf.wait(pending, timeout=POLL_S, return_when=cf.FIRST_COMPLETED)
            for future in done:
                stimulus_id = futures[future]
                try:
                    outcome = future.result()
                except Exception as exc:  # noqa: BLE001 - whatever broke one variant (a crashed worker, a GL
                    # error) is that variant's failure, reported with its id; the others go on
                    outcome = VariantOutcome(id=stimulus_id, ok=False, error=f"{type(exc).__name__}: {exc}")
                outcomes[stimulus_id] = outcome
                if outcome.ok:
                    _register(plan.catalog, [stimulus_id])
                else:
                    log.warning("variant %s failed: %s", stimulus_id, outcome.error)
            report()
    finally:
        for future in pending:
            future.cancel()
    skipped = tuple(p.id for p in plan.variants if p.state == "up to date")
    return BatchReport(skipped=skipped, outcomes=tuple(outcomes[i] for i in order))
