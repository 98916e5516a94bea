"""The node graph of an articulated model: named nodes, their rest transforms and optional meshes.

A node's `parent_from_node` is the 4x4 homogeneous transform that maps the node's coordinates into its
parent's (metres). Nodes are stored parents-first, so forward kinematics is one pass. A graph may have
several roots; the model's root pose (`world_from_model`) is applied above all of them. Joint rotations
(the DOFs, see `authoring.model.dofs`) act in the node's own frame after its rest transform:
`parent_from_node(q) = parent_from_node @ R(q)`, so a joint rotates about its node's origin.

The graph is plain data: it knows nothing of trimesh, glTF or VRML (see `gltf_io` and `vrml`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import ModelError
from authoring.model.skin import Skin

__all__ = ["DEFAULT_MESH_RGBA", "MeshData", "Node", "NodeGraph", "make_transform", "mirror_matrix", "mirrored_mesh"]

Array = NDArray[np.float64]
DEFAULT_MESH_RGBA = (0.8, 0.8, 0.8, 1.0)  # a mesh that says no colour is light grey


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MeshData:
    """A triangle mesh in its node's frame: `(V, 3)` vertices in metres, `(F, 3)` vertex indices, and
    optional `(V, 2)` texture coordinates (u right, v up from the image's bottom-left, as trimesh
    holds them; glTF files store 1 - v).

    Its colour is `color_rgba` (sRGB values from 0 to 1, the encoding a scene's base_rgb has), times
    optional `(V, 4)` per-vertex colours `vertex_rgba` (same encoding) and an optional texture
    `texture_rgb`: an `(H, W, 3)` uint8 sRGB image, its top row first, sampled at `uv` (so a
    texture needs texture coordinates).

    With a `skin` (`authoring.model.skin`) the vertices are in the skin's bind space and the joints,
    not the carrying node, place them."""

    vertices_m: Array
    faces: NDArray[np.int64]
    color_rgba: tuple[float, float, float, float] = DEFAULT_MESH_RGBA
    uv: Array | None = None
    skin: Skin | None = None
    vertex_rgba: Array | None = None
    texture_rgb: NDArray[np.uint8] | None = None

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices_m, dtype=np.float64)
        f = np.asarray(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or not np.all(np.isfinite(v)):
            raise ModelError(f"mesh vertices: expected finite (V, 3) metres, got shape {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or (f.size and (f.min() < 0 or f.max() >= len(v))):
            raise ModelError(f"mesh faces: expected (F, 3) indices into {len(v)} vertices, got shape {f.shape}")
        if len(self.color_rgba) != 4 or not all(0.0 <= c <= 1.0 for c in self.color_rgba):
            raise ModelError(f"mesh color_rgba {self.color_rgba}: expected 4 values in [0, 1]")
        if self.uv is not None:
            uv = np.asarray(self.uv, dtype=np.float64)
            if uv.shape != (len(v), 2) or not np.all(np.isfinite(uv)):
                raise ModelError(f"mesh uv: expected finite ({len(v)}, 2) texture coordinates, got shape {uv.shape}")
            object.__setattr__(self, "uv", uv)
        if self.vertex_rgba is not None:
            rgba = np.asarray(self.vertex_rgba, dtype=np.float64)
            if rgba.shape != (len(v), 4) or not np.all((rgba >= 0.0) & (rgba <= 1.0)):
                raise ModelError(f"mesh vertex_rgba: expected ({len(v)}, 4) values in [0, 1], got shape {rgba.shape}")
            object.__setattr__(self, "vertex_rgba", rgba)
        if self.texture_rgb is not None:
            image = np.asarray(self.texture_rgb)
            if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3 or min(image.shape[:2]) < 1:
                raise ModelError(
                    f"mesh texture: expected an (H, W, 3) uint8 sRGB image, got {image.dtype} {image.shape}"
                )
            if self.uv is None:
                raise ModelError("mesh texture: expected texture coordinates (uv) to sample it with")
            object.__setattr__(self, "texture_rgb", image)
        if self.skin is not None and len(self.skin) != len(v):
            raise ModelError(
                f"mesh skin: {len(self.skin)} vertex influences for {len(v)} vertices: expected one per vertex"
            )
        object.__setattr__(self, "vertices_m", v)
        object.__setattr__(self, "faces", f)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Node:
    """One node: its name, its parent's name (None for a root), its rest transform, its mesh."""

    name: str
    parent: str | None
    parent_from_node: Array = field(default_factory=lambda: np.eye(4))
    mesh: MeshData | None = None

    def __post_init__(self) -> None:
        if not self.name:
            raise ModelError("node name: expected a non-empty string")
        m = np.asarray(self.parent_from_node, dtype=np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)) or not np.allclose(m[3], [0, 0, 0, 1]):
            raise ModelError(f"node {self.name!r} transform: expected a finite affine 4x4 matrix, got {m.tolist()}")
        if abs(np.linalg.det(m[:3, :3])) < 1e-12:
            raise ModelError(f"node {self.name!r} transform: the 3x3 part is singular")
        object.__setattr__(self, "parent_from_node", m)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class NodeGraph:
    """Nodes in parents-first order with unique names."""

    nodes: tuple[Node, ...]
    _index: dict[str, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        index: dict[str, int] = {}
        for i, node in enumerate(self.nodes):
            if node.name in index:
                raise ModelError(f"node graph: duplicate node name {node.name!r}")
            if node.parent is not None and node.parent not in index:
                known = "an earlier node" if node.parent in {n.name for n in self.nodes} else "a node of the graph"
                raise ModelError(f"node {node.name!r}: parent {node.parent!r} must be {known} (parents come first)")
            index[node.name] = i
        if not index:
            raise ModelError("node graph: expected at least one node")
        for node in self.nodes:
            skin = None if node.mesh is None else node.mesh.skin
            missing = [] if skin is None else [j for j in skin.joints if j not in index]
            if missing:
                raise ModelError(f"node {node.name!r} skin: joint {missing[0]!r} is not a node of the graph")
        object.__setattr__(self, "_index", index)

    @classmethod
    def from_unordered(cls, nodes: Iterable[Node]) -> NodeGraph:
        """Build a graph from nodes in any order (sorted parents-first, siblings kept in input order)."""
        pending = list(nodes)
        names = {n.name for n in pending}
        for n in pending:
            if n.parent is not None and n.parent not in names:
                raise ModelError(f"node {n.name!r}: parent {n.parent!r} is not a node of the graph")
        children: dict[str | None, list[Node]] = {}
        for n in pending:
            children.setdefault(n.parent, []).append(n)
        ordered: list[Node] = []
        stack = list(reversed(children.get(None, [])))
        while stack:
            n = stack.pop()
            ordered.append(n)
            stack.extend(reversed(children.get(n.name, [])))
        if len(ordered) != len(pending):
            stuck = sorted(names - {n.name for n in ordered})
            raise ModelError(f"node graph: nodes {stuck} form a cycle (no path to a root)")
        return cls(nodes=tuple(ordered))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n.name for n in self.nodes)

    def index(self, name: str) -> int:
        """The position of node `name`; ModelError naming the known nodes if absent."""
        if name not in self._index:
            raise ModelError(f"node {name!r}: not in the graph; nodes are {', '.join(self.names)}")
        return self._index[name]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def node(self, name: str) -> Node:
        return self.nodes[self.index(name)]

    def parent_indices(self) -> NDArray[np.int64]:
        """`(N,)` parent index of each node, -1 for roots."""
        return np.array([-1 if n.parent is None else self._index[n.parent] for n in self.nodes], dtype=np.int64)

    def rest_transforms(self) -> Array:
        """`(N, 4, 4)` parent_from_node of every node."""
        return np.stack([n.parent_from_node for n in self.nodes])

    def ancestors(self, name: str) -> tuple[str, ...]:
        """`name` and its ancestors, from `name` up to its root."""
        out = [name]
        node = self.node(name)
        while node.parent is not None:
            out.append(node.parent)
            node = self.nodes[self._index[node.parent]]
        return tuple(out)

    def rest_world(self) -> Array:
        """`(N, 4, 4)` model_from_node of every node at the rest transforms (no joint rotation)."""
        rest = self.rest_transforms()
        out = np.empty_like(rest)
        for i, p in enumerate(self.parent_indices()):
            out[i] = rest[i] if p < 0 else out[p] @ rest[i]
        return out

    def replace(self, nodes: Sequence[Node]) -> NodeGraph:
        return NodeGraph(nodes=tuple(nodes))


def make_transform(rotation: ArrayLike | None = None, translation: ArrayLike = (0.0, 0.0, 0.0)) -> Array:
    """A 4x4 parent_from_node from a 3x3 rotation (default identity) and a translation in metres."""
    m = np.eye(4)
    if rotation is not None:
        m[:3, :3] = rotation
    m[:3, 3] = translation
    return m


def mirror_matrix(axis: int = 0) -> Array:
    """The 4x4 reflection through the plane normal to `axis` (0: x, the hand's radial-ulnar axis)."""
    m = np.eye(4)
    m[axis, axis] = -1.0
    return m


def mirrored_mesh(mesh: MeshData, axis: int = 0, rename: dict[str, str] | None = None) -> MeshData:
    """A mesh reflected through the plane normal to `axis`, with faces re-wound to stay outward; a skin's
    joints are renamed by `rename` and their bind matrices reflected with the mesh."""
    v = mesh.vertices_m.copy()
    v[:, axis] *= -1.0
    skin = None if mesh.skin is None else mesh.skin.conjugated(mirror_matrix(axis)).renamed(rename or {})
    return MeshData(vertices_m=v, faces=mesh.faces[:, ::-1].copy(), color_rgba=mesh.color_rgba, uv=mesh.uv, skin=skin,
                    vertex_rgba=mesh.vertex_rgba, texture_rgb=mesh.texture_rgb)  # fmt: skip


def as_matrix(value: ArrayLike, what: str) -> Array:
    """A `(4, 4)` float matrix from nested lists, or ModelError naming `what`."""
    m = np.asarray(value, dtype=np.float64)
    if m.shape != (4, 4):
        raise ModelError(f"{what}: expected a 4x4 matrix, got shape {m.shape}")
    return m
