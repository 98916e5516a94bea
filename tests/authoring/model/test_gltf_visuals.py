"""The looks of glTF files other tools write (trimesh here) read into meshes, and written back.

Each expectation is what trimesh itself wrote or reads from the same file: its vertex colours, its
texture image and texture coordinates, its base colour factor, its node transforms. glTF's factor and
vertex colours are linear light, a mesh's colours sRGB-encoded: the expectation is IEC 61966-2-1's
encoding of the file's values, written out here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from authoring.errors import ModelError
from authoring.model.gltf_io import load_graph, pack_glb, save_graph, unpack_glb
from authoring.model.gltf_visuals import MAX_TEXTURE_PX
from authoring.model.graph import DEFAULT_MESH_RGBA, MeshData, Node, NodeGraph


def _srgb(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1's encoding of linear light in [0, 1]."""
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1 / 2.4) - 0.055)


def _linear(srgb: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1's decoding of sRGB-encoded values in [0, 1] to linear light."""
    return np.where(srgb <= 0.04045, srgb / 12.92, np.power((srgb + 0.055) / 1.055, 2.4))


def _export(path: Path, *meshes: trimesh.Trimesh) -> Path:
    scene = trimesh.Scene()
    for k, mesh in enumerate(meshes):
        scene.add_geometry(mesh, node_name=f"n{k}", geom_name=f"m{k}",
                           transform=trimesh.transformations.translation_matrix([0.1 * k, 0.02, -0.03]))  # fmt: skip
    path.write_bytes(scene.export(file_type="glb"))
    return path


def test_every_look_trimesh_writes_is_read_as_written(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    plain = trimesh.creation.icosphere(subdivisions=1, radius=0.01)
    coloured = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    vertex_colours = rng.integers(0, 256, (len(coloured.vertices), 4)).astype(np.uint8)
    coloured.visual = trimesh.visual.ColorVisuals(coloured, vertex_colors=vertex_colours)
    factor = trimesh.creation.cylinder(radius=0.01, height=0.02, sections=8)
    factor.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(baseColorFactor=[200, 100, 50, 255])
    )
    textured = trimesh.creation.box(extents=(0.03, 0.01, 0.02))
    image = rng.integers(0, 256, (5, 7, 3)).astype(np.uint8)
    uv = rng.random((len(textured.vertices), 2))
    textured.visual = trimesh.visual.TextureVisuals(
        uv=uv, material=trimesh.visual.material.PBRMaterial(baseColorTexture=Image.fromarray(image))
    )
    path = _export(tmp_path / "looks.glb", plain, coloured, factor, textured)
    graph = load_graph(path)
    meshes = {node.name: node.mesh for node in graph.nodes}
    assert set(meshes) == {"n0", "n1", "n2", "n3"}
    assert meshes["n0"] is not None and meshes["n0"].color_rgba == DEFAULT_MESH_RGBA
    assert meshes["n1"] is not None and meshes["n1"].vertex_rgba is not None
    linear = vertex_colours / 255.0
    np.testing.assert_allclose(meshes["n1"].vertex_rgba[:, :3], _srgb(linear[:, :3]))
    np.testing.assert_allclose(meshes["n1"].vertex_rgba[:, 3], linear[:, 3])  # alpha is not light
    assert meshes["n1"].color_rgba == (1.0, 1.0, 1.0, 1.0)  # the vertex colours alone
    assert meshes["n2"] is not None
    np.testing.assert_allclose(meshes["n2"].color_rgba, [*_srgb(np.array([200, 100, 50]) / 255.0), 1.0])
    assert meshes["n3"] is not None and meshes["n3"].texture_rgb is not None and meshes["n3"].uv is not None
    np.testing.assert_array_equal(meshes["n3"].texture_rgb, image)
    np.testing.assert_allclose(meshes["n3"].uv, uv, atol=1e-6)
    reread = trimesh.load_scene(path, process=False)  # trimesh's own reading of the node transforms
    for node in graph.nodes:
        np.testing.assert_allclose(node.parent_from_node, reread.graph.get(node.name)[0])


def test_a_mesh_of_several_primitives_becomes_a_node_per_primitive(tmp_path: Path) -> None:
    """trimesh reads a two-primitive glTF mesh as two geometries under the node: both are drawn."""
    one, two = trimesh.creation.box(extents=(0.01, 0.01, 0.01)), trimesh.creation.icosphere(radius=0.01)
    path = _export(tmp_path / "two.glb", one, two)
    doc, binary = unpack_glb(path.read_bytes())
    doc["meshes"][0]["primitives"] += doc["meshes"][1]["primitives"]
    del doc["nodes"][1]["mesh"]
    path.write_bytes(pack_glb(doc, binary))
    graph = load_graph(path)
    sizes = sorted(len(node.mesh.vertices_m) for node in graph.nodes if node.mesh is not None)
    assert sizes == sorted([len(one.vertices), len(two.vertices)])


def test_colours_and_textures_round_trip_through_the_project_writer(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    mesh = MeshData(vertices_m=box.vertices, faces=box.faces, color_rgba=(0.2, 0.4, 0.6, 1.0), uv=rng.random((8, 2)),
                    vertex_rgba=rng.random((8, 4)), texture_rgb=rng.integers(0, 256, (4, 6, 3)).astype(np.uint8))  # fmt: skip
    save_graph(NodeGraph(nodes=(Node(name="box", parent=None, mesh=mesh),)), tmp_path / "box.glb")
    back = load_graph(tmp_path / "box.glb").nodes[0].mesh
    assert back is not None and back.vertex_rgba is not None and back.texture_rgb is not None and back.uv is not None
    # In the file the factor and COLOR_0 are linear light, as glTF says (the factor in full, COLOR_0 to 8 bits).
    doc, _ = unpack_glb((tmp_path / "box.glb").read_bytes())
    written = doc["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"]
    np.testing.assert_allclose(written, [*_linear(np.array([0.2, 0.4, 0.6])), 1.0], rtol=1e-12)
    (geom,) = trimesh.load_scene(tmp_path / "box.glb", process=False).geometry.values()
    as_written = np.asarray(geom.visual.vertex_attributes["color"]) / 255.0
    np.testing.assert_allclose(as_written[:, :3], _linear(mesh.vertex_rgba[:, :3]), atol=0.5 / 255)
    # Read back, the factor is the colour again; the vertex colours are their 8-bit linear values encoded.
    np.testing.assert_allclose(back.color_rgba, mesh.color_rgba, rtol=1e-12)
    np.testing.assert_allclose(back.vertex_rgba[:, :3], _srgb(as_written[:, :3]), rtol=1e-12)
    np.testing.assert_allclose(back.vertex_rgba[:, 3], mesh.vertex_rgba[:, 3], atol=0.5 / 255)
    np.testing.assert_array_equal(back.texture_rgb, mesh.texture_rgb)
    np.testing.assert_allclose(back.uv, mesh.uv, atol=1e-6)


def test_a_texture_too_large_for_the_renderer_is_refused_naming_the_file(tmp_path: Path) -> None:
    box = trimesh.creation.box(extents=(0.01, 0.01, 0.01))
    big = Image.new("RGB", (MAX_TEXTURE_PX + 1, 2))
    box.visual = trimesh.visual.TextureVisuals(
        uv=np.zeros((8, 2)), material=trimesh.visual.material.PBRMaterial(baseColorTexture=big)
    )
    path = _export(tmp_path / "big.glb", box)
    with pytest.raises(ModelError, match=rf"'{path}'.*baseColor texture {MAX_TEXTURE_PX + 1}x2: expected at most"):
        load_graph(path)
