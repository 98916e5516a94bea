"""CPU-side draw data of an actor: its meshes as one vertex buffer, grouped by material, and its poses.

Every mesh-carrying node of the model contributes its vertices in the node's frame with the node's
index; the vertex shader places them with that node's world matrix (`node_matrices`), so a whole
actor is one buffer and one draw per material, whatever the number of nodes. Normals are smooth
within 30 degrees (capsules look round, boxes keep their edges). Materials are resolved here: the
actor's material, then the per-node ones by name or glob pattern (later entries win). A material
without a base colour keeps the mesh's own: its colour, times its vertex colours (a vertex attribute,
white where there are none), times its own texture unless the material names one; a material's
base colour replaces all three.

Skinned meshes (`authoring.model.skin`) add one matrix row per skin joint after the node rows: the
joint's skin matrix (world_from_joint @ inverse_bind) and its dual quaternion. Their vertices (in bind
space, smooth normals) carry up to four of those rows and weights, which the vertex shader blends
(linear or dual-quaternion). A rigid vertex carries its node's row with weight 1.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import trimesh
from numpy.typing import NDArray

from authoring.errors import RenderError
from authoring.model.fk import Kinematics
from authoring.model.graph import MeshData
from authoring.model.model import Model
from authoring.model.skin import dual_quaternions
from authoring.model.srgb import srgb_to_linear
from authoring.render.scene import MaterialSpec

__all__ = [
    "VERTEX_ATTRIBUTES",
    "VERTEX_FORMAT",
    "ActorGeometry",
    "MaterialGroup",
    "actor_geometry",
    "node_matrices",
    "screen_box",
    "srgb_to_linear",
]

Array = NDArray[np.float64]
SMOOTH_ANGLE_RAD = np.radians(30.0)
# position and normal (node frame, or bind space when skinned), uv, four matrix rows and their weights,
# and the vertex's colour in linear light (white where the mesh has none)
VERTEX_FORMAT = "3f 3f 2f 4f 4f 4f"
VERTEX_ATTRIBUTES = ("in_position", "in_normal", "in_uv", "in_joints", "in_weights", "in_color")
SKIN_BOUND_MARGIN = 1.1  # dual-quaternion blending strays a little outside the joints' spheres


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MaterialGroup:
    """The faces of one material: a range of the index buffer and the resolved material."""

    first_index: int
    index_count: int
    base_linear: tuple[float, float, float]
    material: MaterialSpec
    has_uv: bool
    closed: bool  # every mesh watertight and wound outwards: back faces can be culled
    skinned: bool = False
    image: NDArray[np.uint8] | None = None  # the meshes' own texture (sRGB, top row first), when the material has none

    @property
    def textured(self) -> bool:
        return self.material.texture is not None or self.image is not None


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ActorGeometry:
    """One actor's vertex buffer `(V, 16)` float32, index buffer `(I,)` uint32 and material groups."""

    name: str
    vertices: NDArray[np.float32]
    indices: NDArray[np.uint32]
    groups: tuple[MaterialGroup, ...]
    node_count: int
    bound_nodes: NDArray[np.int64]  # (K,) matrix rows (nodes with a mesh, skin joints) and bounding spheres
    bound_centres_m: NDArray[np.float64]  # (K, 3) in the row's frame (the node's, or bind space)
    bound_radii_m: NDArray[np.float64]  # (K,)
    skin_nodes: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64)
    )  # (R,) node of each skin row
    skin_inverse_binds: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4, 4)))  # (R, 4, 4)

    @property
    def row_count(self) -> int:
        """Rows of the matrix texture: one per node, then one per skin joint."""
        return self.node_count + len(self.skin_nodes)


def _materials(model: Model, actor_material: MaterialSpec, node_materials: Sequence[tuple[str, MaterialSpec]],
               where: str) -> dict[str, MaterialSpec]:  # fmt: skip
    names = model.graph.names
    chosen = dict.fromkeys(names, actor_material)
    for pattern, material in node_materials:
        matched = [name for name in names if fnmatch.fnmatchcase(name, pattern)]
        if not matched:
            raise RenderError(
                f"{where} node_materials {pattern!r}: no node of model {model.name!r} matches; nodes are {', '.join(names)}"
            )
        for name in matched:
            chosen[name] = material
    return chosen


def _smooth_shaded(tm: trimesh.Trimesh) -> tuple[trimesh.Trimesh, NDArray[np.int64]]:
    """The mesh with its vertices split at sharp edges (so that smooth normals keep them sharp), and the
    original vertex of each new one."""
    smooth = trimesh.graph.smooth_shade(tm, angle=SMOOTH_ANGLE_RAD)
    components = smooth.metadata.get("original_components")
    # trimesh appends the faces component by component, each face's corners in their order
    order = np.arange(len(tm.faces)) if components is None else np.concatenate([np.asarray(c) for c in components])
    source = np.zeros(len(smooth.vertices), dtype=np.int64)
    if len(order) != len(smooth.faces):
        return tm, np.arange(len(tm.vertices))
    source[np.asarray(smooth.faces)] = np.asarray(tm.faces)[order]
    return smooth, source


def _vertices(node_index: int, mesh: MeshData, first_row: int,
              own_colours: bool) -> tuple[NDArray[np.float32], NDArray[np.uint32], bool]:  # fmt: skip
    """One mesh's vertex rows (see VERTEX_FORMAT), its indices and whether it is closed; `own_colours`:
    its vertex colours count (the material keeps the mesh's colour)."""
    tm = trimesh.Trimesh(vertices=mesh.vertices_m, faces=mesh.faces, process=False)
    closed = bool(tm.is_watertight and tm.is_winding_consistent and tm.volume > 0)
    source = np.arange(len(tm.vertices))
    if mesh.uv is None and mesh.skin is None:
        tm, source = _smooth_shaded(tm)
    count = len(tm.vertices)
    colours = np.ones((count, 4))
    if own_colours and mesh.vertex_rgba is not None:
        colours[:, :3] = srgb_to_linear(mesh.vertex_rgba[source, :3])
    uv = np.zeros((count, 2)) if mesh.uv is None else mesh.uv
    rows: NDArray[np.float64] | NDArray[np.int64]
    if mesh.skin is None:
        rows = np.zeros((count, 4))
        rows[:, 0] = node_index
        weights = np.zeros((count, 4))
        weights[:, 0] = 1.0
    else:
        rows, weights = mesh.skin.vertex_joints + first_row, mesh.skin.vertex_weights
    vertex = np.column_stack([tm.vertices, tm.vertex_normals, uv, rows, weights, colours])
    return vertex.astype(np.float32), np.asarray(tm.faces, dtype=np.uint32).reshape(-1), closed


def _bounds(model: Model, skin_rows: list[int]) -> tuple[list[int], list[Array], list[float]]:
    """Bounding spheres of every rigid mesh (in its node's frame) and of every skin joint's vertices."""
    rows, centres, radii = [], [], []

    def sphere(row: int, points: Array, margin: float = 1.0) -> None:
        low, high = points.min(axis=0), points.max(axis=0)
        centre = (low + high) / 2.0
        rows.append(row)
        centres.append(centre)
        radii.append(margin * float(np.linalg.norm(points - centre, axis=1).max()))

    for node_index, node in enumerate(model.graph.nodes):
        mesh = node.mesh
        if mesh is None or not len(mesh.faces):
            continue
        if mesh.skin is None:
            sphere(node_index, mesh.vertices_m)
            continue
        first = skin_rows[node_index]
        for j in range(len(mesh.skin.joints)):  # a blended vertex lies between its joints' placements
            used = np.any((mesh.skin.vertex_joints == j) & (mesh.skin.vertex_weights > 0), axis=1)
            if used.any():
                sphere(first + j, mesh.vertices_m[used], SKIN_BOUND_MARGIN)
    return rows, centres, radii


def actor_geometry(name: str, model: Model, material: MaterialSpec, node_materials: Sequence[tuple[str, MaterialSpec]],
                   where: str) -> ActorGeometry:  # fmt: skip
    """The draw data of `model` (every node with a mesh), materials resolved (see the module docstring)."""
    chosen = _materials(model, material, node_materials, where)
    GroupKey = tuple[MaterialSpec, tuple[float, ...], bool, bool, int]
    groups: dict[GroupKey, list[tuple[NDArray[np.float32], NDArray[np.uint32]]]] = {}
    images: dict[int, NDArray[np.uint8]] = {}  # the meshes' own textures, by id
    closed: dict[GroupKey, bool] = {}
    node_count = len(model.graph.nodes)
    skin_nodes: list[int] = []
    skin_binds: list[Array] = []
    skin_rows: list[int] = [0] * node_count  # the first skin row of each skinned node
    for node_index, node in enumerate(model.graph.nodes):
        mesh = node.mesh
        if mesh is None or len(mesh.faces) == 0:
            continue
        if mesh.skin is not None:
            skin_rows[node_index] = node_count + len(skin_nodes)
            skin_nodes += [model.graph.index(j) for j in mesh.skin.joints]
            skin_binds += list(mesh.skin.inverse_binds)
        spec = chosen[node.name]
        own = spec.base_rgb is None  # a material's base colour replaces the mesh's colours and texture
        base = tuple(float(c) for c in (mesh.color_rgba[:3] if spec.base_rgb is None else spec.base_rgb))
        image = mesh.texture_rgb if own and spec.texture is None else None
        if image is not None:
            images[id(image)] = image
        key = (spec, base, mesh.uv is not None, mesh.skin is not None, 0 if image is None else id(image))
        vertex, faces, is_closed = _vertices(node_index, mesh, skin_rows[node_index], own)
        closed[key] = closed.get(key, True) and is_closed
        groups.setdefault(key, []).append((vertex, faces))
    vertices: list[NDArray[np.float32]] = []
    indices: list[NDArray[np.uint32]] = []
    out: list[MaterialGroup] = []
    offset = first = 0
    for key, parts in groups.items():
        spec, base, has_uv, skinned, image_id = key
        count = 0
        for vertex, index in parts:
            vertices.append(vertex)
            indices.append(index + offset)
            offset += len(vertex)
            count += len(index)
        linear = srgb_to_linear(base)
        out.append(MaterialGroup(first_index=first, index_count=count, material=spec, has_uv=has_uv, closed=closed[key],
                                 base_linear=(float(linear[0]), float(linear[1]), float(linear[2])), skinned=skinned,
                                 image=images.get(image_id)))  # fmt: skip
        first += count
    if not out:
        raise RenderError(f"{where}: model {model.name!r} has no triangle mesh to draw (nodes "
                          f"{', '.join(model.graph.names[:8])}{', ...' if len(model.graph.names) > 8 else ''})")  # fmt: skip
    rows, centres, radii = _bounds(model, skin_rows)
    return ActorGeometry(
        name=name,
        vertices=np.concatenate(vertices),
        indices=np.concatenate(indices),
        groups=tuple(out),
        node_count=node_count,
        bound_nodes=np.array(rows, dtype=np.int64),
        bound_centres_m=np.array(centres, dtype=np.float64).reshape(-1, 3),
        bound_radii_m=np.array(radii, dtype=np.float64),
        skin_nodes=np.array(skin_nodes, dtype=np.int64),
        skin_inverse_binds=np.array(skin_binds, dtype=np.float64).reshape(-1, 4, 4),
    )


def screen_box(
    geometries: Sequence[ActorGeometry],
    matrices: Sequence[NDArray[np.float32]],
    camera_R: Array,
    camera_C: Array,
    intrinsics: tuple[float, float, float, float],
    size: tuple[int, int],
    near_m: float,
    margin_px: int = 2,
) -> tuple[int, int, int, int] | None:
    """A pixel box (u0, v0, u1, v1), v down, that holds every actor's drawing in an image of `size`.

    Conservative: each mesh node's bounding sphere is bounded by the corners of the box around it in
    the camera frame. None when nothing can be in the image; the whole image when a sphere reaches the
    near plane. `matrices` are the frame's node matrices (`node_matrices` layout), `intrinsics` the
    drawing's (fx, fy, cx, cy).
    """
    fx, fy, cx, cy = intrinsics
    width, height = size
    low, high = np.full(2, np.inf), np.full(2, -np.inf)
    for geometry, array in zip(geometries, matrices, strict=True):
        if not len(geometry.bound_nodes):
            continue
        columns = array[geometry.bound_nodes, :4, :3].astype(np.float64)  # (K, 4, 3): x, y, z axes and origin
        centres = np.einsum("kj,kji->ki", geometry.bound_centres_m, columns[:, :3]) + columns[:, 3]
        scale = np.linalg.norm(columns[:, :3], axis=2).max(axis=1)
        radii = geometry.bound_radii_m * scale
        cam = (centres - camera_C) @ camera_R.T
        z = cam[:, 2]
        if np.any(z - radii <= near_m):
            return (0, 0, width, height)
        for axis, (f, c) in enumerate(((fx, cx), (fy, cy))):
            lo_num, hi_num = cam[:, axis] - radii, cam[:, axis] + radii
            lo = np.where(lo_num < 0, lo_num / (z - radii), lo_num / (z + radii)) * f + c
            hi = np.where(hi_num > 0, hi_num / (z - radii), hi_num / (z + radii)) * f + c
            low[axis] = min(low[axis], float(lo.min()))
            high[axis] = max(high[axis], float(hi.max()))
    if not np.all(np.isfinite(low)):
        return None
    u0, v0 = max(0, int(np.floor(low[0])) - margin_px), max(0, int(np.floor(low[1])) - margin_px)
    u1, v1 = min(width, int(np.ceil(high[0])) + margin_px + 1), min(height, int(np.ceil(high[1])) + margin_px + 1)
    if u0 >= u1 or v0 >= v1:
        return None
    return (u0, v0, u1, v1)


def node_matrices(
    kinematics: Kinematics, dofs_rad: Array, world_from_model: Array, geometry: ActorGeometry | None = None
) -> NDArray[np.float32]:
    """`(P, R, 7, 4)` float32 per pose and matrix row (R = N nodes, then `geometry`'s skin joints).

    A node row holds world_from_node's columns 0-3, then its normal matrix's (the inverse transpose of
    the 3x3 part: right also for scaled or sheared mesh nodes). A skin row holds the skin matrix's
    columns 0-3, then its dual quaternion: real part, dual part (`[x, y, z, w]`) and `[scale, 0, 0, 0]`.
    Rows are laid out as the shader's texel fetches read them (one texel per column).
    """
    world = kinematics.world(dofs_rad, world_from_model)  # (P, N, 4, 4)
    skins = 0 if geometry is None else len(geometry.skin_nodes)
    out = np.zeros((world.shape[0], world.shape[1] + skins, 7, 4), dtype=np.float32)
    normal = np.swapaxes(np.linalg.inv(world[..., :3, :3]), -1, -2)
    n = world.shape[1]
    out[:, :n, :4, :] = np.swapaxes(world, -1, -2)  # column j of the matrix as texel j
    out[:, :n, 4:, :3] = np.swapaxes(normal, -1, -2)
    if geometry is not None and skins:
        skin = world[:, geometry.skin_nodes] @ geometry.skin_inverse_binds
        real, dual, scale = dual_quaternions(skin)
        out[:, n:, :4, :] = np.swapaxes(skin, -1, -2)
        out[:, n:, 4] = real
        out[:, n:, 5] = dual
        out[:, n:, 6, 0] = scale
    return out
