"""The batch spec (`SPEC.toml`): a grid of variants over one base scene, and the variants' ids.

    schema_version = 1
    scene = "scene/SCENE.toml"     # the base scene (paths are relative to this file)
    actor = "hand"                 # the animated actor the variants change (default: the first one)
    id = "grasp"                   # the ids' first part (default: this file's name up to its first '.')

    [[time]]                       # time warps (authoring warp time): one entry per variant
    scale = 1.5                    # play 1.5x longer; its name defaults to "x1.5"
    [[time]]
    name = "late-close"            # or a warp curve, new seconds -> old seconds, from [0, 0]
    curve = [[0.0, 0.0], [1.2, 0.4], [2.0, 1.98]]
    curve_kind = "monotone-cubic"  # or "linear"

    [[motion]]                     # motion warps (authoring warp motion): displacements at keys
    name = "none"                  # an entry without dofs leaves the motion as it is
    [[motion]]
    name = "wide-index"
    dofs = ["r_index_flexion1", "r_index_flexion2"]
    offsets_deg = [[0.4, 0.0], [1.0, -12.0], [1.6, 0.0]]   # [time_s, degrees]: a smooth bump

    [[model]]                      # models with the same DOF names (retargeted by name, reported)
    model = "hand-right"           # built-in name or model file; its name defaults to the model's
    [[model]]
    name = "left"
    model = "hand-left"
    rename_prefix = ["r_", "l_"]   # source prefix -> target prefix of the DOF names

    [[material]]                   # materials of the actor (keys as in the scene's material tables)
    name = "scene"                 # no keys: the scene's own material
    [[material]]
    name = "blue"
    base_rgb = [0.25, 0.4, 0.85]
    roughness = 0.4

Every combination of one entry per axis is one variant (a missing axis leaves that part of the scene
as it is). A variant's id is `<id>-<time>-<motion>-<model>-<material>`, with the names of the axes
the spec declares, always in that order: it depends only on the names, so reordering entries, or
adding entries to an axis, never renames an existing variant. Names are letters, digits, '.', '_'
and '-' and unique within their axis. Motion warps are applied on the base animation's timeline and
DOF names (clamped to the scene model's limits), then the time warp, then retargeting; a variant
with a time warp renders its whole new length. A material replaces the actor's material and its
per-node materials.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, ClassVar

from authoring.animation.warp import WarpCurve
from authoring.errors import BatchError, RenderError
from authoring.model.library import BUILTIN_MODELS
from authoring.render.scene import MaterialSpec, read_material
from protocol.errors import ErrorCode, ValidationError
from protocol.schema import (
    Check,
    Choice,
    FilePath,
    Float,
    Maybe,
    Record,
    Spec,
    Text,
    TupleOf,
    Version,
    load_toml,
    read_record,
    refusal,
    refuse,
)

__all__ = ["AXES", "BatchSpec", "MaterialEntry", "ModelEntry", "MotionEntry", "TimeEntry", "Variant", "load_batch_spec"]

SCHEMA_VERSION = 1
KIND = "batch spec"
AXES = ("time", "motion", "model", "material")
MAX_ENTRIES = 100
MAX_VARIANTS = 10_000
_NAME_RULE = "a name of 1 to 32 letters, digits, '.', '_' or '-' starting with a letter or digit"
NAME = Text(1, 32, pattern=r"[A-Za-z0-9][A-Za-z0-9._-]{0,31}", rule=_NAME_RULE)
_CURVE_KINDS: tuple[WarpCurve, ...] = ("monotone-cubic", "linear")


def _pairs(what: str) -> TupleOf:
    pair = TupleOf(Float(-1e9, 1e9), 2, min_items=2)
    return TupleOf(pair, 1000, rule=f"a list of at most 1000 [{what}] pairs of numbers")


SCALE = Maybe(Float(0.01, 100.0, rule="a duration factor from 0.01 to 100 (2: half speed)"), says_null=False)
DOFS = Check(TupleOf(Text(1, 128), 1000), lambda dofs: len(set(dofs)) == len(dofs),
             "a list of distinct DOF names of the scene's model")  # fmt: skip
MODEL = Text(1, 4096, rule=f"a built-in model ({', '.join(BUILTIN_MODELS)}) or a model file")
RENAME = Maybe(TupleOf(Text(0, 64), 2, min_items=2, rule='["source prefix", "target prefix"], e.g. ["r_", "l_"]'),
               says_null=False)  # fmt: skip


class _Entry(Record):
    __slots__ = ()
    ALLOWED: ClassVar[str] = "a table"


@dataclass(frozen=True, slots=True, kw_only=True)
class TimeEntry(_Entry):
    name: Annotated[str, NAME]  # a file leaving it out with a scale gets "x<scale>"
    scale: Annotated[float | None, SCALE] = None
    curve: Annotated[tuple[tuple[float, float], ...], _pairs("new_s, old_s")] = ()
    curve_kind: Annotated[WarpCurve, Choice(_CURVE_KINDS, quoted=False)] = "monotone-cubic"

    def check(self) -> None:
        if (self.scale is None) == (not self.curve):
            raise _rule("", "exactly one of scale (a duration factor) or curve ([new_s, old_s] points)")


@dataclass(frozen=True, slots=True, kw_only=True)
class MotionEntry(_Entry):
    name: Annotated[str, NAME]
    dofs: Annotated[tuple[str, ...], DOFS] = ()
    offsets_deg: Annotated[tuple[tuple[float, float], ...], _pairs("time_s, degrees")] = ()

    def check(self) -> None:
        if bool(self.dofs) != bool(self.offsets_deg):
            raise _rule("", "both dofs and offsets_deg (or neither: no displacement)")


@dataclass(frozen=True, slots=True, kw_only=True)
class ModelEntry(_Entry):
    name: Annotated[str, NAME]  # a file leaving it out gets the model's name
    model: Annotated[str, MODEL]  # a built-in name or a resolved path
    rename_prefix: Annotated[tuple[str, str] | None, RENAME] = None


@dataclass(frozen=True, slots=True, kw_only=True)
class MaterialEntry:
    name: str
    material: MaterialSpec | None = None  # None: the scene's own


@dataclass(frozen=True, slots=True)
class _Table(Spec):
    """An axis entry as written: read on its own afterwards, with the axis' defaults."""

    def coerce(self, value: object, path: str) -> object:
        if not isinstance(value, Mapping):
            raise refusal(path, value, ErrorCode.BAD_TYPE, self.describe())
        return value

    def describe(self) -> str:
        return "a table"


def _axis_spec(axis: str) -> Maybe:
    return Maybe(TupleOf(_Table(), MAX_ENTRIES, min_items=1, rule=f"one or more [[{axis}]] tables (at most {MAX_ENTRIES})"),
                 says_null=False)  # fmt: skip


@dataclass(frozen=True, slots=True, kw_only=True)
class _SpecKeys(Record):
    """The spec file's top level, key by key (the axes' entries are read one by one)."""

    schema_version: Annotated[
        int, Version(SCHEMA_VERSION, f"{SCHEMA_VERSION} (the version this reader understands)")
    ] = SCHEMA_VERSION
    scene: Annotated[Path, FilePath("the base scene file (SCENE.toml), relative to the spec")]
    actor: Annotated[
        str | None, Maybe(Text(1, 128, rule="the name of an animated actor of the scene"), says_null=False)
    ] = None
    id: Annotated[str, Text(1, 32, pattern=NAME.pattern, rule=_NAME_RULE + " (or name the spec file so)")]
    time: Annotated[tuple[Mapping[str, Any], ...] | None, _axis_spec("time")] = None
    motion: Annotated[tuple[Mapping[str, Any], ...] | None, _axis_spec("motion")] = None
    model: Annotated[tuple[Mapping[str, Any], ...] | None, _axis_spec("model")] = None
    material: Annotated[tuple[Mapping[str, Any], ...] | None, _axis_spec("material")] = None


def _rule(field_path: str, allowed: str) -> ValidationError:
    return ValidationError(
        f"field '{field_path}': expected {allowed}", code=ErrorCode.OUT_OF_RANGE, field=field_path, allowed=allowed
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class Variant:
    """One combination: an entry (or None, the axis not declared) per axis, and its id."""

    id: str
    time: TimeEntry | None = None
    motion: MotionEntry | None = None
    model: ModelEntry | None = None
    material: MaterialEntry | None = None

    def names(self) -> dict[str, str]:
        """The entry name per declared axis, in axis order."""
        return {axis: entry.name for axis in AXES if (entry := getattr(self, axis)) is not None}


@dataclass(frozen=True, slots=True, kw_only=True)
class BatchSpec:
    path: Path
    scene: Path
    actor: str | None
    id_prefix: str
    variants: tuple[Variant, ...]


def _entry(axis: str, raw: Mapping[str, Any], base: Path, path: Path, at: str) -> Any:
    """One entry of an axis, with the axis' defaults: a time warp's name from its scale, a model's from
    its file; a material's keys are the scene's material keys beside its name."""

    def read(record: type[Record], data: Mapping[str, Any]) -> Any:
        return read_record(record, data, kind=KIND, path=path, error=BatchError, at=at)

    if axis == "time":
        if "curve_kind" in raw and "curve" not in raw:
            raise refuse(raw, "curve_kind", ErrorCode.OUT_OF_RANGE, "no curve_kind without curve", kind=KIND, path=path,
                         error=BatchError, at=at)  # fmt: skip
        scale = raw.get("scale")
        if "name" not in raw and isinstance(scale, int | float) and not isinstance(scale, bool):
            raw = {**raw, "name": f"x{float(scale):g}"}
        return read(TimeEntry, raw)
    if axis == "motion":
        return read(MotionEntry, raw)
    if axis == "model":
        model = raw.get("model")
        if "name" not in raw and isinstance(model, str):
            raw = {**raw, "name": Path(model).name.split(".")[0]}
        entry: ModelEntry = read(ModelEntry, raw)
        if entry.model in BUILTIN_MODELS or not entry.model.strip():
            return entry
        return ModelEntry(name=entry.name, model=str(base / entry.model), rename_prefix=entry.rename_prefix)
    keys = {key: value for key, value in raw.items() if key != "name"}
    name = read(_MaterialName, {"name": raw["name"]} if "name" in raw else {}).name
    try:
        material = read_material(keys, base, kind=KIND, path=path, at=at) if keys else None
    except RenderError as exc:
        raise BatchError(str(exc)) from exc
    return MaterialEntry(name=name, material=material)


@dataclass(frozen=True, slots=True, kw_only=True)
class _MaterialName(_Entry):
    name: Annotated[str, NAME]


def _axis(keys: _SpecKeys, axis: str, data: Mapping[str, Any], base: Path, path: Path) -> list[Any] | None:
    raw = getattr(keys, axis)
    if raw is None:
        return None
    entries = [_entry(axis, item, base, path, f"{axis}[{index}]") for index, item in enumerate(raw)]
    names = [entry.name for entry in entries]
    for index, name in enumerate(names):
        if names.index(name) != index:
            allowed = f"a unique name per [[{axis}]] entry (it is part of the variant ids): #{names.index(name) + 1} and #{index + 1} are both named {name!r}"
            raise refuse(
                data, f"{axis}[{index}]", ErrorCode.OUT_OF_RANGE, allowed, kind=KIND, path=path, error=BatchError
            )
    return entries


def spec_from_toml(data: Mapping[str, Any], path: Path) -> BatchSpec:
    """A checked `BatchSpec` from parsed TOML read from `path`.

    The files it names are resolved to absolute paths: workers (a dask cluster's above all) need not
    share this process's working folder.
    """
    base = path.resolve().parent
    named = data if "id" in data else {**data, "id": path.name.split(".")[0]}
    keys = read_record(_SpecKeys, named, kind=KIND, path=path, error=BatchError)
    axes = {axis: _axis(keys, axis, named, base, path) for axis in AXES}
    declared = [axis for axis in AXES if axes[axis] is not None]
    if not declared:
        allowed = f"at least one of {', '.join(f'[[{a}]]' for a in AXES)}"
        raise BatchError(f"{KIND} '{path}': no variants: declare {allowed}")
    count = math.prod(len(axes[axis] or ()) for axis in declared)
    if count > MAX_VARIANTS:
        raise BatchError(f"{KIND} '{path}': {count} variants: expected at most {MAX_VARIANTS}")
    variants = []
    for combination in itertools.product(*(axes[axis] or () for axis in declared)):
        chosen = dict(zip(declared, combination, strict=True))
        identifier = "-".join([keys.id, *(entry.name for entry in combination)])
        variants.append(Variant(id=identifier, **chosen))
    return BatchSpec(path=path, scene=base / keys.scene, actor=keys.actor, id_prefix=keys.id, variants=tuple(variants))


def load_batch_spec(path: str | Path) -> BatchSpec:
    """Read and check a batch spec file."""
    path = Path(path)
    return spec_from_toml(load_toml(path, KIND, error=BatchError), path)
