"""An articulated model (node graph + DOF table) and a pose of it (root pose + DOF values).

The root pose `world_from_model` places the whole graph in the world: position in metres and
orientation as a unit quaternion `[w, x, y, z]`. The animator (or a root track) sets it; IK sets the
DOFs. Poses in JSON (the CLI's `POSE.json`):

    {"root": {"position": [x, y, z], "quaternion": [w, x, y, z]}, "dofs": {"name": radians, ...}}

`root` is optional (identity); DOFs left out take their rest value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from authoring.errors import ModelError
from authoring.model.dofs import DofTable
from authoring.model.graph import NodeGraph
from authoring.model.rotations import normalize_quaternion, rigid_transform

__all__ = ["MAX_POSITION_M", "Model", "Pose", "pose_from_json", "pose_to_json", "root_from_json"]

Array = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Model:
    """A node graph animated by a DOF table; every DOF's node and every tip must be in the graph."""

    name: str
    graph: NodeGraph
    dofs: DofTable

    def __post_init__(self) -> None:
        for d in self.dofs.dofs:
            if d.node not in self.graph:
                raise ModelError(
                    f"model {self.name!r}: dof {d.name!r} names node {d.node!r}, which is not in the graph"
                )
        for tip in self.dofs.tips:
            if tip not in self.graph:
                raise ModelError(f"model {self.name!r}: tip {tip!r} is not a node of the graph")
        self._check_rigid_chains()

    def _check_rigid_chains(self) -> None:
        # A joint rotating inside a non-uniformly scaled frame would shear its children: refuse it.
        for d in self.dofs.dofs:
            for name in self.graph.ancestors(d.node):
                m = self.graph.node(name).parent_from_node[:3, :3]
                gram = m.T @ m
                if not np.allclose(gram, np.eye(3) * gram[0, 0], rtol=1e-6, atol=1e-12):
                    raise ModelError(
                        f"model {self.name!r}: dof {d.name!r} rotates node {d.node!r} below node {name!r}, whose "
                        "transform scales non-uniformly or shears; joints need rigid or uniformly scaled frames"
                    )

    @property
    def tips(self) -> tuple[str, ...]:
        return self.dofs.tips


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Pose:
    """A root pose and `(D,)` DOF values in radians, in the model's DOF order."""

    position_m: Array = field(default_factory=lambda: np.zeros(3))
    quaternion_wxyz: Array = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    dofs_rad: Array = field(default_factory=lambda: np.zeros(0))

    def world_from_model(self) -> Array:
        return rigid_transform(self.position_m, self.quaternion_wxyz)


def _vector(value: Any, n: int, what: str) -> Array:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise ModelError(f"{what}: expected a list of {n} numbers, got {value!r}")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        raise ModelError(f"{what}: expected finite numbers, got {value!r}")
    return np.array(value, dtype=np.float64)


MAX_POSITION_M = 1000.0  # a root or an IK goal lies within a kilometre of the world's origin (a hand reaches a metre)


def root_from_json(data: Any, *, what: str = "root") -> tuple[Array, Array]:
    """`(position_m (3,), quaternion_wxyz (4,))` from `{"position": [...], "quaternion": [w, x, y, z]}`."""
    if data is None:
        return np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    if not isinstance(data, Mapping):
        raise ModelError(f"{what}: expected an object with position and quaternion, got {data!r}")
    unknown = sorted(set(data) - {"position", "quaternion"})
    if unknown:
        raise ModelError(f"{what}: unknown key {unknown[0]!r}; allowed keys are position, quaternion")
    position = _vector(data.get("position", [0.0, 0.0, 0.0]), 3, f"{what}.position (metres)")
    if np.any(np.abs(position) > MAX_POSITION_M):
        raise ModelError(f"{what}.position {position.tolist()}: expected metres, each within +-{MAX_POSITION_M:g}")
    quat = _vector(data.get("quaternion", [1.0, 0.0, 0.0, 0.0]), 4, f"{what}.quaternion [w, x, y, z]")
    if np.linalg.norm(quat) < 1e-9:
        raise ModelError(f"{what}.quaternion {quat.tolist()}: expected a non-zero quaternion")
    return position, normalize_quaternion(quat)


def dofs_from_json(model: Model, data: Any, *, what: str = "dofs") -> Array:
    if data is None:
        return model.dofs.rest()
    if not isinstance(data, Mapping):
        raise ModelError(f"{what}: expected an object of dof name -> radians, got {data!r}")
    for name, value in data.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ModelError(f"{what}: dof {name!r} = {value!r}: expected a number of radians")
    return model.dofs.vector(data, what=what)


def check_limits(model: Model, dofs_rad: Array, *, what: str = "pose") -> None:
    """ModelError naming the first DOF outside its limits."""
    lo, hi = model.dofs.limits()
    bad = np.flatnonzero((dofs_rad < lo - 1e-12) | (dofs_rad > hi + 1e-12))
    if bad.size:
        d = model.dofs.dofs[int(bad[0])]
        raise ModelError(
            f"{what}: dof {d.name!r} = {dofs_rad[bad[0]]:.6g} rad is outside its limits "
            f"[{d.min_rad:.6g}, {d.max_rad:.6g}] rad"
        )


def pose_from_json(model: Model, data: Any, *, what: str = "pose") -> Pose:
    """A Pose from `{"root": {...}, "dofs": {...}}`; unknown keys, DOFs and limit violations refused."""
    if not isinstance(data, Mapping):
        raise ModelError(f"{what}: expected a JSON object with root and dofs, got {type(data).__name__}")
    unknown = sorted(set(data) - {"root", "dofs"})
    if unknown:
        raise ModelError(f"{what}: unknown key {unknown[0]!r}; allowed keys are root, dofs")
    position, quat = root_from_json(data.get("root"), what=f"{what}.root")
    dofs = dofs_from_json(model, data.get("dofs"), what=f"{what}.dofs")
    check_limits(model, dofs, what=what)
    return Pose(position_m=position, quaternion_wxyz=quat, dofs_rad=dofs)


def pose_to_json(model: Model, pose: Pose) -> dict[str, Any]:
    return {
        "root": {
            "position": [float(x) for x in pose.position_m],
            "quaternion": [float(x) for x in pose.quaternion_wxyz],
        },
        "dofs": {name: float(v) for name, v in zip(model.dofs.names, pose.dofs_rad, strict=True)},
    }
