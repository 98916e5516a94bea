"""The draw data keeps each vertex's own colour (through the split at sharp edges), and a material's
base colour replaces the mesh's colours and texture. CPU only: no GL context."""

from __future__ import annotations

import numpy as np
import trimesh

from authoring.model.dofs import DofTable
from authoring.model.graph import MeshData, Node, NodeGraph
from authoring.model.model import Model
from authoring.render.meshes import actor_geometry
from authoring.render.scene import MaterialSpec

POSITION, COLOUR = slice(0, 3), slice(16, 19)  # columns of a vertex row (VERTEX_FORMAT)


def _model(mesh: MeshData) -> Model:
    graph = NodeGraph(nodes=(Node(name="box", parent=None, mesh=mesh),))
    return Model(name="box", graph=graph, dofs=DofTable(name="box", dofs=()))


def _linear(srgb: np.ndarray) -> np.ndarray:
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def test_each_drawn_vertex_has_the_colour_of_the_file_vertex_it_copies() -> None:
    box = trimesh.creation.box(extents=(0.02, 0.03, 0.04))  # 8 corners, split into 24 vertices at its edges
    colours = np.random.default_rng(3).random((8, 4))
    mesh = MeshData(vertices_m=box.vertices, faces=box.faces, vertex_rgba=colours)
    geometry = actor_geometry("box", _model(mesh), MaterialSpec(), (), "test")
    rows = geometry.vertices.astype(np.float64)
    assert len(rows) == 24
    for row in rows:
        corner = int(np.argmin(np.linalg.norm(box.vertices - row[POSITION], axis=1)))
        np.testing.assert_allclose(row[COLOUR], _linear(colours[corner, :3]), atol=1e-6)


def test_a_material_base_colour_replaces_vertex_colours_and_the_mesh_texture() -> None:
    box = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    rng = np.random.default_rng(5)
    mesh = MeshData(vertices_m=box.vertices, faces=box.faces, vertex_rgba=rng.random((8, 4)), uv=rng.random((8, 2)),
                    texture_rgb=rng.integers(0, 256, (2, 2, 3)).astype(np.uint8))  # fmt: skip
    own = actor_geometry("box", _model(mesh), MaterialSpec(), (), "test")
    assert own.groups[0].image is mesh.texture_rgb and own.groups[0].textured
    replaced = actor_geometry("box", _model(mesh), MaterialSpec(base_rgb=(0.5, 0.5, 0.5)), (), "test")
    assert replaced.groups[0].image is None and not replaced.groups[0].textured
    np.testing.assert_array_equal(replaced.vertices[:, COLOUR], 1.0)
