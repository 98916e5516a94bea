"""The DOF table of an articulated model, read from and written to TOML.

Every DOF is a revolute joint: a rotation of its `node` about `axis` (in the node's frame, after the
node's rest transform) by the DOF's value in radians. Several DOFs on one node apply in table order:
`parent_from_node(q) = rest @ R(axis_1, q_1) @ R(axis_2, q_2) ...`. `min`/`max` are the joint limits,
`rest` the value the IK prior pulls towards, `sigma` the prior's sensitivity (a deviation of one sigma
from rest costs as much as a tip miss of one reference length; see `authoring.ik.cost`).

File format (`*.dofs.toml`), angles in degrees (`*_deg`) or radians (`*_rad`), one of each per DOF:

    schema_version = 1
    name = "hand-right"
    graph = "hand-right.glb"        # optional: the node graph file, relative to this file
    sources = ["..."]               # citations for limits and proportions
    tips = ["r_index_distal_tip"]   # nodes whose origins IK goals may drive

    [[dof]]
    name = "r_index_flexion1"
    node = "r_index1"
    axis = [1.0, 0.0, 0.0]
    min_deg = -45.0
    max_deg = 90.0
    rest_deg = 20.0
    sigma_deg = 60.0
    source = "..."                  # optional
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, ClassVar

import numpy as np
import tomli_w
from numpy.typing import NDArray

from authoring.errors import ModelError
from authoring.model.files import read_text
from protocol.errors import ErrorCode, ValidationError
from protocol.schema import Float, Maybe, Nested, Record, Text, TupleOf, Version, read_record
from protocol.util.atomic_files import write_file

__all__ = [
    "SCHEMA_VERSION",
    "Dof",
    "DofTable",
    "builtin_dof_table",
    "dof_table_from_dict",
    "dof_table_to_dict",
    "load_dof_table",
    "save_dof_table",
]

SCHEMA_VERSION = 1
_ANGLE_KEYS = ("min", "max", "rest", "sigma")


@dataclass(frozen=True, slots=True, kw_only=True)
class Dof:
    """One revolute DOF; angles in radians, `axis` a unit vector in the node's frame."""

    name: str
    node: str
    axis: tuple[float, float, float]
    min_rad: float
    max_rad: float
    rest_rad: float
    sigma_rad: float
    source: str = ""

    def __post_init__(self) -> None:
        a = np.asarray(self.axis, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-9:
            raise ModelError(f"dof {self.name!r} axis {self.axis}: expected a non-zero finite 3-vector")
        object.__setattr__(self, "axis", tuple(float(x) for x in a / np.linalg.norm(a)))
        for key in ("min_rad", "max_rad", "rest_rad"):
            if not math.isfinite(getattr(self, key)):
                raise ModelError(f"dof {self.name!r} {key} = {getattr(self, key)}: expected a finite number")
        if not self.min_rad < self.max_rad:
            raise ModelError(f"dof {self.name!r} limits [{self.min_rad}, {self.max_rad}] rad: expected min < max")
        if not self.min_rad <= self.rest_rad <= self.max_rad:
            raise ModelError(
                f"dof {self.name!r} rest {self.rest_rad} rad: expected within [{self.min_rad}, {self.max_rad}]"
            )
        if not self.sigma_rad > 0:
            raise ModelError(f"dof {self.name!r} sigma {self.sigma_rad} rad: expected > 0 (inf disables the prior)")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DofTable:
    """The DOFs of a model in application order, its tip nodes, name and citations."""

    name: str
    dofs: tuple[Dof, ...]
    tips: tuple[str, ...] = ()
    sources: tuple[str, ...] = ()
    graph: str = ""
    _index: dict[str, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        index: dict[str, int] = {}
        for i, d in enumerate(self.dofs):
            if d.name in index:
                raise ModelError(f"dof table {self.name!r}: duplicate dof name {d.name!r}")
            index[d.name] = i
        if len(set(self.tips)) != len(self.tips):
            raise ModelError(f"dof table {self.name!r}: duplicate tip names in {list(self.tips)}")
        object.__setattr__(self, "_index", index)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dofs)

    def index(self, name: str) -> int:
        if name not in self._index:
            raise ModelError(f"dof {name!r}: not in model {self.name!r}; dofs are {', '.join(self.names)}")
        return self._index[name]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.dofs)

    def limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """`(D,)` lower and upper limits in radians."""
        return np.array([d.min_rad for d in self.dofs]), np.array([d.max_rad for d in self.dofs])

    def rest(self) -> NDArray[np.float64]:
        return np.array([d.rest_rad for d in self.dofs])

    def sigma(self) -> NDArray[np.float64]:
        return np.array([d.sigma_rad for d in self.dofs])

    def vector(self, values: Mapping[str, float], *, what: str = "pose") -> NDArray[np.float64]:
        """`(D,)` values from a name -> radians mapping; missing DOFs take their rest value."""
        out = self.rest()
        for name, value in values.items():
            if name not in self._index:
                raise ModelError(f"{what}: unknown dof {name!r}; model {self.name!r} has {', '.join(self.names)}")
            v = float(value)
            if not math.isfinite(v):
                raise ModelError(f"{what}: dof {name!r} = {value}: expected a finite number of radians")
            out[self._index[name]] = v
        return out


_ANGLE = Maybe(Float(-1e4, 1e4), says_null=False)
_SIGMA = Maybe(Float(0.0, math.inf, infinite=True), says_null=False)  # inf: no prior on this DOF
_NAME = Text(1, 128)


@dataclass(frozen=True, slots=True, kw_only=True)
class _DofKeys(Record):
    """One [[dof]] of a file: each angle in degrees or in radians, exactly one of the two."""

    ALLOWED: ClassVar[str] = "a table"
    name: Annotated[str, _NAME]
    node: Annotated[str, _NAME]
    axis: Annotated[
        tuple[float, float, float], TupleOf(Float(-1e6, 1e6), 3, min_items=3, rule="[x, y, z], three numbers")
    ]
    min_deg: Annotated[float | None, _ANGLE] = None
    min_rad: Annotated[float | None, _ANGLE] = None
    max_deg: Annotated[float | None, _ANGLE] = None
    max_rad: Annotated[float | None, _ANGLE] = None
    rest_deg: Annotated[float | None, _ANGLE] = None
    rest_rad: Annotated[float | None, _ANGLE] = None
    sigma_deg: Annotated[float | None, _SIGMA] = None
    sigma_rad: Annotated[float | None, _SIGMA] = None
    source: Annotated[str, Text(0, 4096, lines=True)] = ""

    def check(self) -> None:
        for key in _ANGLE_KEYS:
            if (getattr(self, f"{key}_deg") is None) == (getattr(self, f"{key}_rad") is None):
                allowed = f"exactly one of {key}_deg or {key}_rad"
                raise ValidationError(
                    f"dof: expected {allowed}", code=ErrorCode.MISSING_FIELD, field="", allowed=allowed
                )

    def radians(self, key: str) -> float:
        degrees = getattr(self, f"{key}_deg")
        return math.radians(degrees) if degrees is not None else float(getattr(self, f"{key}_rad"))


@dataclass(frozen=True, slots=True, kw_only=True)
class _TableKeys(Record):
    schema_version: Annotated[
        int, Version(SCHEMA_VERSION, f"{SCHEMA_VERSION} (the version this reader understands)")
    ] = SCHEMA_VERSION
    name: Annotated[str, Text(0, 128)] = ""
    graph: Annotated[str, Text(0, 4096)] = ""  # the node graph file, relative to this file
    sources: Annotated[tuple[str, ...], TupleOf(Text(1, 4096, lines=True), 256)] = ()
    tips: Annotated[tuple[str, ...], TupleOf(_NAME, 256)] = ()
    dof: Annotated[tuple[_DofKeys, ...], TupleOf(Nested(_DofKeys), 4096)] = ()


def dof_table_from_dict(data: Mapping[str, Any], *, kind: str = "dof table", path: str = "<data>") -> DofTable:
    """A DofTable from parsed TOML; errors name the file (`kind`, `path`), the [[dof]] and the key."""
    keys = read_record(_TableKeys, data, kind=kind, path=path, error=ModelError)
    try:
        dofs = tuple(
            Dof(name=d.name, node=d.node, axis=d.axis, min_rad=d.radians("min"), max_rad=d.radians("max"),
                rest_rad=d.radians("rest"), sigma_rad=d.radians("sigma"), source=d.source)
            for d in keys.dof
        )  # fmt: skip
        return DofTable(name=keys.name, dofs=dofs, tips=keys.tips, sources=keys.sources, graph=keys.graph)
    except ModelError as exc:
        raise ModelError(f"{kind} '{path}': {exc}") from exc


def load_dof_table(path: str | Path) -> DofTable:
    """Read a `*.dofs.toml` file."""
    p = Path(path)
    text = read_text(p, "dof table")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"reading dof table {str(p)!r}: invalid TOML: {exc}") from exc
    except RecursionError:
        raise ModelError(f"reading dof table {str(p)!r}: nested too deeply") from None
    return dof_table_from_dict(data, path=p.name)


def builtin_dof_table(filename: str) -> DofTable:
    """A DOF table shipped in `authoring/model/data/`."""
    text = resources.files("authoring.model").joinpath("data", filename).read_text(encoding="utf-8")
    return dof_table_from_dict(tomllib.loads(text), kind="built-in dof table", path=filename)


def _deg(x: float) -> float:
    return round(math.degrees(x), 9) if math.isfinite(x) else x


def dof_table_to_dict(table: DofTable) -> dict[str, Any]:
    out: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "name": table.name}
    if table.graph:
        out["graph"] = table.graph
    out["sources"] = list(table.sources)
    out["tips"] = list(table.tips)
    rows = []
    for d in table.dofs:
        row: dict[str, Any] = {"name": d.name, "node": d.node, "axis": [round(a, 12) for a in d.axis]}
        row.update(
            min_deg=_deg(d.min_rad), max_deg=_deg(d.max_rad), rest_deg=_deg(d.rest_rad), sigma_deg=_deg(d.sigma_rad)
        )
        if d.source:
            row["source"] = d.source
        rows.append(row)
    out["dof"] = rows
    return out


def save_dof_table(table: DofTable, path: str | Path, *, graph: str | None = None) -> None:
    """Write a `*.dofs.toml` file (atomically: a temporary file renamed into place)."""
    data = dof_table_to_dict(table)
    if graph is not None:
        data["graph"] = graph
    write_file(path, tomli_w.dumps(data), "dof table", error=ModelError)
