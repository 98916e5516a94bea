"""One variant of a batch: its parameters, the hash of its inputs, and rendering it (in a worker).

`variant_parameters` is what goes into the manifest's provenance (`variant.*`, after the scene's own
`[variant]` table) and into the inputs hash. `inputs_sha256` hashes those parameters with the
content of every file the variant reads (the base scene and what it names, the variant's model and
texture files), the tool version and the renderer's and models' code: a stimulus whose manifest
records the same hash is up to date.

`render_variant(task)` runs in a worker process (a process pool's or a dask worker's): it reads the
base scene, builds the varied animation and scene in memory (nothing is written next to the user's
files), renders through `render_stimulus` with its own EGL context, and writes the stimulus into the
catalog folder without touching `catalog.toml`, which only the batch's own process writes, and only
while that process lives (`authoring.batch.lifeline`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.metadata
import json
import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from authoring.animation.io import load_animation
from authoring.animation.retarget import RetargetReport, prefix_rename, retarget
from authoring.animation.tracks import Animation
from authoring.animation.warp import motion_warp, scale_time, warp_time
from authoring.batch.lifeline import check_parent
from authoring.batch.spec import Variant
from authoring.errors import AuthoringError, BatchError, RenderError
from authoring.model.library import BUILTIN_MODELS, load_model, sidecar_table
from authoring.render.job import prepare
from authoring.render.pipeline import file_sha256, render_stimulus
from authoring.render.scene import ActorSpec, SceneFile, load_scene
from protocol.errors import ProtocolError
from protocol.stimulus import ProvenanceValue

__all__ = ["VariantOutcome", "VariantTask", "inputs_sha256", "render_variant", "tool_version", "variant_parameters"]

HASH_KEY = "batch.inputs_sha256"


def tool_version() -> str:
    try:
        return importlib.metadata.version("mirrorstim")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _pairs_text(points: Iterable[tuple[float, float]]) -> str:
    return ",".join(f"{a:g}:{b:g}" for a, b in points)


def variant_parameters(variant: Variant) -> dict[str, ProvenanceValue]:
    """The variant's parameters as flat provenance values (`variant.` is prefixed by the renderer)."""
    values: dict[str, ProvenanceValue] = dict(variant.names())
    if variant.time is not None:
        if variant.time.scale is not None:
            values["time_scale"] = variant.time.scale
        else:
            values["time_curve"] = _pairs_text(variant.time.curve)
            values["time_curve_kind"] = variant.time.curve_kind
    if variant.motion is not None and variant.motion.dofs:
        values["motion_dofs"] = ",".join(variant.motion.dofs)
        values["motion_offsets_deg"] = _pairs_text(variant.motion.offsets_deg)
    if variant.model is not None:
        values["model_ref"] = Path(variant.model.model).name
        if variant.model.rename_prefix is not None:
            values["model_rename_prefix"] = "->".join(variant.model.rename_prefix)
    material = None if variant.material is None else variant.material.material
    if material is not None:
        for field in dataclasses.fields(material):
            value = getattr(material, field.name)
            if value is not None:
                values[f"material_{field.name}"] = value.name if isinstance(value, Path) else (
                    ",".join(f"{c:g}" for c in value) if isinstance(value, tuple) else value
                )  # fmt: skip
    return values


def _file_digest(path: Path) -> str:
    """The file's sha256, or "missing" (the variant then fails in its worker, naming the file)."""
    try:
        return file_sha256(path) if path.is_file() else "missing"
    except RenderError as exc:
        raise BatchError(f"inputs hash: {exc}") from exc


def variant_files(variant: Variant) -> list[tuple[str, Path]]:
    """The files a variant adds to its base scene's: its model (and the DOF table beside it), its texture."""
    files: list[tuple[str, Path]] = []
    if variant.model is not None and variant.model.model not in BUILTIN_MODELS:
        path = Path(variant.model.model)
        files.append(("variant.model", path))
        if path.suffix.lower() in (".glb", ".gltf", ".wrl"):
            files.append(("variant.model.dofs", sidecar_table(path)))
    material = None if variant.material is None else variant.material.material
    if material is not None and material.texture is not None:
        files.append(("variant.texture", material.texture))
    return files


@functools.cache
def code_sha256() -> str:
    """One hash of the code whose change changes the pictures: the renderer, its shaders and the models
    (the built-in hands are made by code, so a new mesh must render the variants again)."""
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parents[1]
    for folder in ("render", "model"):
        for path in sorted((package / folder).rglob("*")):
            if path.suffix in (".py", ".glsl", ".toml") and path.is_file():
                digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def inputs_sha256(variant: Variant, base_files: Iterable[tuple[str, Path]], scene_variant: Mapping[str, object]) -> str:
    """The hash a rendered variant records: parameters, every input file's content, the tool and its code."""
    files = {role: _file_digest(path) for role, path in [*base_files, *variant_files(variant)]}
    document = {
        "tool_version": tool_version(), "code": code_sha256(), "variant": variant_parameters(variant),
        "scene_variant": dict(scene_variant), "files": files,
    }  # fmt: skip
    return hashlib.sha256(json.dumps(document, sort_keys=True, default=str).encode("utf-8")).hexdigest()


@dataclass(frozen=True, slots=True, kw_only=True)
class VariantTask:
    """What a worker needs to render one variant (picklable: plain data and paths)."""

    variant: Variant
    scene: Path
    actor: str | None
    catalog: Path
    inputs_sha256: str
    spec_name: str
    parent_pid: int  # the batch's process: a worker commits nothing once it has gone


@dataclass(frozen=True, slots=True, kw_only=True)
class VariantOutcome:
    """What became of one variant: rendered (with its figures) or failed (with the error)."""

    id: str
    ok: bool
    error: str = ""
    frames: int = 0
    seconds: float = 0.0
    retarget: str = ""


def animated_actor(scene: SceneFile, name: str | None) -> tuple[int, ActorSpec, Path]:
    animated = [(i, actor, actor.animation) for i, actor in enumerate(scene.actors) if actor.animation is not None]
    for index, actor, path in animated:
        if name is None or actor.name == name:
            return index, actor, path
    names = ", ".join(actor.name for _, actor, _ in animated) or "none"
    wanted = f"actor {name!r}" if name is not None else "an animated actor"
    raise BatchError(f"scene '{scene.path}': no {wanted} to vary (animated actors: {names})")


def _retarget_text(report: RetargetReport) -> str:
    parts = [f"{len(report.mapped)} mapped", f"{len(report.missing)} at rest", f"{len(report.extra)} dropped"]
    clamped = ", ".join(f"{c.dof} ({c.keys} keys, {math.degrees(c.max_excess_rad):.2f} deg)" for c in report.clamped)
    return "; ".join(parts) + (f"; clamped: {clamped}" if clamped else "; none clamped")


def build_variant(scene: SceneFile, variant: Variant, actor_name: str | None) -> tuple[SceneFile, Animation, str, str]:
    """The variant's scene and animation (in memory), the varied actor's name and the retarget report."""
    index, actor, animation_path = animated_actor(scene, actor_name)
    where = f"variant {variant.id!r}"
    try:
        animation = load_animation(animation_path)
        base_model = load_model(actor.model)
        if variant.motion is not None and variant.motion.dofs:
            points = [(t, math.radians(deg)) for t, deg in variant.motion.offsets_deg]
            animation, _ = motion_warp(animation, variant.motion.dofs, points, model=base_model)
        if variant.time is not None:
            if variant.time.scale is not None:
                animation, _ = scale_time(animation, variant.time.scale)
            else:
                animation, _ = warp_time(animation, variant.time.curve, curve=variant.time.curve_kind)
        model_ref, report = actor.model, ""
        if variant.model is not None:
            target = load_model(variant.model.model)
            rename = None
            if variant.model.rename_prefix is not None:
                rename = prefix_rename(tuple(animation.dofs), *variant.model.rename_prefix)
            animation, retargeted = retarget(animation, target, rename=rename)
            model_ref, report = variant.model.model, _retarget_text(retargeted)
    except AuthoringError as exc:
        raise BatchError(f"{where}: {exc}") from exc
    spec = dataclasses.replace(actor, model=model_ref)
    if variant.material is not None and variant.material.material is not None:
        spec = dataclasses.replace(spec, material=variant.material.material, node_materials=())
    actors = list(scene.actors)
    actors[index] = spec
    output = dataclasses.replace(scene.output, frames=None) if variant.time is not None else scene.output
    parameters = variant_parameters(variant) | ({"retarget": report} if report else {})
    varied = dataclasses.replace(scene, actors=tuple(actors), output=output, variant=dict(scene.variant) | parameters)
    return varied, animation, actor.name, report


def render_variant(task: VariantTask) -> VariantOutcome:
    """Render one variant into the catalog folder (see the module docstring); errors become the outcome."""
    started = time.perf_counter()
    try:
        scene, animation, actor, report = build_variant(load_scene(task.scene), task.variant, task.actor)
        job = prepare(scene, animations={actor: animation})
        result = render_stimulus(
            job, catalog=task.catalog, stimulus_id=task.variant.id, overwrite=True, register=False,
            extra_provenance={HASH_KEY: task.inputs_sha256, "batch.spec": task.spec_name},
            before_commit=lambda: check_parent(task.parent_pid),
        )  # fmt: skip
    except (AuthoringError, ProtocolError) as exc:
        return VariantOutcome(id=task.variant.id, ok=False, error=str(exc), seconds=time.perf_counter() - started)
    return VariantOutcome(
        id=task.variant.id, ok=True, frames=result.frames, seconds=time.perf_counter() - started, retarget=report
    )
