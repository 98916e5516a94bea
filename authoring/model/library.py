"""Finding models: built-in names and model files, and saving a model as glTF + DOF table.

A MODEL argument is one of
- a built-in name: `hand-right`, `hand-left`, `gripper`, `ball` (a rigid prop without DOFs);
- a DOF table `NAME.dofs.toml` whose `graph` key names the node graph file (relative to the table);
- a node graph file (`.glb`, `.gltf`, `.wrl`) with its DOF table beside it as `<stem>.dofs.toml`.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

from authoring.errors import ModelError
from authoring.model.dofs import load_dof_table, save_dof_table
from authoring.model.gltf_io import load_graph, save_graph
from authoring.model.graph import NodeGraph
from authoring.model.gripper import gripper
from authoring.model.hand import left_hand, right_hand
from authoring.model.model import Model
from authoring.model.props import ball
from authoring.model.vrml import load_vrml

__all__ = ["BUILTIN_MODELS", "load_model", "save_model"]

_BUILDERS: dict[str, Callable[[], Model]] = {
    "hand-right": right_hand, "hand-left": left_hand, "gripper": gripper, "ball": ball,
}  # fmt: skip
BUILTIN_MODELS: tuple[str, ...] = tuple(_BUILDERS)
GRAPH_SUFFIXES = (".glb", ".gltf", ".wrl")


@lru_cache(maxsize=8)
def _builtin(name: str) -> Model:
    return _BUILDERS[name]()


def _load_graph_file(path: Path) -> NodeGraph:
    if path.suffix.lower() == ".wrl":
        return load_vrml(path)
    return load_graph(path)


def sidecar_table(graph_path: Path) -> Path:
    """`<stem>.dofs.toml` beside a graph file."""
    return graph_path.with_name(graph_path.stem + ".dofs.toml")


def load_model(spec: str | Path) -> Model:
    """A built-in model by name, or a model from files (see the module docstring)."""
    if isinstance(spec, str) and spec in _BUILDERS:
        return _builtin(spec)
    path = Path(spec)
    if not path.exists():
        raise ModelError(f"model {str(spec)!r}: no such file, and not a built-in model ({', '.join(BUILTIN_MODELS)})")
    suffix = path.suffix.lower()
    if suffix == ".toml":
        table = load_dof_table(path)
        if not table.graph:
            raise ModelError(f"model {str(path)!r}: the dof table has no 'graph' key naming its node graph file")
        graph_path = path.parent / table.graph
        if graph_path.suffix.lower() not in GRAPH_SUFFIXES:
            raise ModelError(f"model {str(path)!r}: graph {table.graph!r}: expected one of {', '.join(GRAPH_SUFFIXES)}")
        if not graph_path.exists():
            raise ModelError(f"model {str(path)!r}: graph file {str(graph_path)!r} does not exist")
    elif suffix in GRAPH_SUFFIXES:
        graph_path = path
        table_path = sidecar_table(path)
        if not table_path.exists():
            raise ModelError(f"model {str(path)!r}: no dof table {table_path.name!r} beside it")
        table = load_dof_table(table_path)
    else:
        raise ModelError(f"model {str(path)!r}: suffix {path.suffix!r}: expected .toml, {', '.join(GRAPH_SUFFIXES)}")
    name = table.name or graph_path.stem
    return Model(name=name, graph=_load_graph_file(graph_path), dofs=table)


def save_model(model: Model, path: str | Path) -> tuple[Path, Path]:
    """Write `path` (`.glb` / `.gltf`) and `<stem>.dofs.toml` beside it; returns both paths."""
    p = Path(path)
    if p.suffix.lower() not in (".glb", ".gltf"):
        raise ModelError(f"saving model to {str(p)!r}: suffix {p.suffix!r}: expected .glb or .gltf")
    save_graph(model.graph, p)
    table_path = sidecar_table(p)
    save_dof_table(model.dofs, table_path, graph=p.name)
    return p, table_path
