"""glTF 2.0 skins: writing a graph's skinned meshes into the document trimesh writes, and reading them.

trimesh reads and writes no skins, so this module does, on the JSON document and its buffer:

- writing: the skinned mesh's primitive gets `JOINTS_0` (unsigned short) and `WEIGHTS_0` (float), and
  a `skins` entry holds the joints (node indices, found by name) and the inverse bind matrices
  (column-major MAT4); the mesh's node refers to it (`"skin"`).
- reading: every node with a `skin` gets its mesh read here (all triangle primitives merged: POSITION,
  indices, TEXCOORD_0, JOINTS_0/WEIGHTS_0 and, where a tool wrote more than four influences,
  JOINTS_1/WEIGHTS_1, of which the four heaviest are kept), its joints named by their nodes' names, so
  a DOF table maps onto them as onto rigid nodes. Missing inverse bind matrices are identities (glTF's
  default).

Errors name the file, the node and the key.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from authoring.errors import ModelError
from authoring.model.gltf_buffers import UNSIGNED_SHORT, GltfBuffer, read_accessor
from authoring.model.graph import DEFAULT_MESH_RGBA, MeshData, NodeGraph
from authoring.model.skin import INFLUENCES, Skin
from authoring.model.srgb import linear_to_srgb

__all__ = ["add_skins", "read_skinned_meshes"]

Array = NDArray[np.float64]


def add_skins(doc: dict[str, Any], buffer: GltfBuffer, graph: NodeGraph) -> None:
    """Add the skins of `graph`'s skinned meshes to `doc` (as trimesh wrote it), data into `buffer`."""
    index = {n.get("name"): i for i, n in enumerate(doc.get("nodes", []))}
    for node in graph.nodes:
        skin = None if node.mesh is None else node.mesh.skin
        if skin is None:
            continue
        gnode = doc["nodes"][index[node.name]]
        primitives = doc["meshes"][gnode["mesh"]]["primitives"]
        if len(primitives) != 1:
            raise ModelError(
                f"saving glTF: node {node.name!r}: expected one primitive for its skinned mesh, got {len(primitives)}"
            )
        attributes = primitives[0]["attributes"]
        count = doc["accessors"][attributes["POSITION"]]["count"]
        if count != len(skin):
            raise ModelError(f"saving glTF: node {node.name!r}: {count} vertices written for {len(skin)} skinned ones")
        attributes["JOINTS_0"] = buffer.add(skin.vertex_joints, "VEC4", UNSIGNED_SHORT, bounds=False)
        attributes["WEIGHTS_0"] = buffer.add(skin.vertex_weights, "VEC4", bounds=False)
        binds = buffer.add(np.swapaxes(skin.inverse_binds, 1, 2).reshape(-1, 16), "MAT4", bounds=False)
        entry = {"name": f"{node.name}-skin", "inverseBindMatrices": binds, "joints": [index[j] for j in skin.joints]}
        doc.setdefault("skins", []).append(entry)
        gnode["skin"] = len(doc["skins"]) - 1


def _influences(
    doc: dict[str, Any], binary: bytes, attributes: dict[str, Any], count: int, where: str
) -> tuple[Array, Array]:
    sets = []
    k = 0
    while f"JOINTS_{k}" in attributes:
        if f"WEIGHTS_{k}" not in attributes:
            raise ModelError(f"{where}: JOINTS_{k} without WEIGHTS_{k}")
        joints = read_accessor(doc, binary, attributes[f"JOINTS_{k}"], f"{where} JOINTS_{k}")
        weights = read_accessor(doc, binary, attributes[f"WEIGHTS_{k}"], f"{where} WEIGHTS_{k}")
        if joints.shape != (count, 4) or weights.shape != (count, 4):
            raise ModelError(f"{where}: JOINTS_{k} / WEIGHTS_{k}: expected VEC4 accessors of {count} vertices")
        sets.append((joints, weights))
        k += 1
    if not sets:
        raise ModelError(f"{where}: a skinned mesh needs JOINTS_0 and WEIGHTS_0 attributes")
    if len(sets) == 1:
        return sets[0]
    joints = np.concatenate([j for j, _ in sets], axis=1)
    weights = np.concatenate([w for _, w in sets], axis=1)
    heaviest = np.argsort(-weights, axis=1, kind="stable")[:, :INFLUENCES]
    return np.take_along_axis(joints, heaviest, axis=1), np.take_along_axis(weights, heaviest, axis=1)


def _color(doc: dict[str, Any], primitive: dict[str, Any]) -> tuple[float, float, float, float]:
    """The primitive's baseColorFactor (linear in glTF) as the sRGB-encoded colour `MeshData` holds: the
    default grey without a material, white for a material without a factor (glTF's default)."""
    material = primitive.get("material")
    if not isinstance(material, int) or not 0 <= material < len(doc.get("materials", [])):
        return DEFAULT_MESH_RGBA
    factor = doc["materials"][material].get("pbrMetallicRoughness", {}).get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])
    rgba = [float(min(max(c, 0.0), 1.0)) for c in factor]
    rgb = linear_to_srgb(rgba[:3])
    return (float(rgb[0]), float(rgb[1]), float(rgb[2]), rgba[3])


def _skin_mesh(doc: dict[str, Any], binary: bytes, node: dict[str, Any], where: str) -> MeshData:
    nodes, skins = doc.get("nodes", []), doc.get("skins", [])
    if not isinstance(node["skin"], int) or not 0 <= node["skin"] < len(skins):
        raise ModelError(f"{where}: skin {node['skin']!r}: expected an index below {len(skins)}")
    skin_doc = skins[node["skin"]]
    names = []
    for j in skin_doc.get("joints", []):
        if not isinstance(j, int) or not 0 <= j < len(nodes) or not nodes[j].get("name"):
            raise ModelError(f"{where}: skin joint {j!r}: expected a named node (DOF tables map joints by node name)")
        names.append(str(nodes[j]["name"]))
    if "inverseBindMatrices" in skin_doc:
        ibm = read_accessor(doc, binary, skin_doc["inverseBindMatrices"], f"{where} inverseBindMatrices")
        if ibm.shape != (len(names), 16):
            raise ModelError(
                f"{where}: inverseBindMatrices: expected {len(names)} MAT4, got {ibm.shape[0]}x{ibm.shape[1]}"
            )
        binds = np.swapaxes(ibm.reshape(-1, 4, 4), 1, 2)
    else:
        binds = np.broadcast_to(np.eye(4), (len(names), 4, 4)).copy()
    meshes = doc.get("meshes", [])
    if not isinstance(node.get("mesh"), int) or not 0 <= node["mesh"] < len(meshes):
        raise ModelError(f"{where}: a skinned node needs a mesh (mesh {node.get('mesh')!r})")
    positions, faces, uvs, joints, weights = [], [], [], [], []
    offset = 0
    primitives = meshes[node["mesh"]].get("primitives", [])
    for k, primitive in enumerate(primitives):
        at = f"{where} mesh {node['mesh']} primitive {k}"
        if primitive.get("mode", 4) != 4:
            raise ModelError(f"{at}: mode {primitive.get('mode')!r}: only triangles (4) can be skinned here")
        attributes = primitive.get("attributes", {})
        if "POSITION" not in attributes:
            raise ModelError(f"{at}: no POSITION attribute")
        p = read_accessor(doc, binary, attributes["POSITION"], f"{at} POSITION")
        if "indices" in primitive:
            f = read_accessor(doc, binary, primitive["indices"], f"{at} indices").astype(np.int64).reshape(-1, 3)
        else:
            f = np.arange(len(p), dtype=np.int64).reshape(-1, 3)
        uv = (
            read_accessor(doc, binary, attributes["TEXCOORD_0"], f"{at} TEXCOORD_0")
            if "TEXCOORD_0" in attributes
            else None
        )
        j, w = _influences(doc, binary, attributes, len(p), at)
        if j.size and j.max() >= len(names):
            raise ModelError(f"{at}: JOINTS refer to joint {int(j.max())}; the skin has {len(names)} joints")
        positions.append(p)
        faces.append(f + offset)
        uvs.append(None if uv is None else np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]))  # glTF stores 1 - v
        joints.append(j)
        weights.append(w)
        offset += len(p)
    if not positions:
        raise ModelError(f"{where}: the skinned mesh has no primitives")
    uv_all: Array | None = None if any(u is None for u in uvs) else np.concatenate([u for u in uvs if u is not None])
    skin = Skin(joints=tuple(names), inverse_binds=binds, vertex_joints=np.concatenate(joints).astype(np.int64),
                vertex_weights=np.concatenate(weights))  # fmt: skip
    return MeshData(vertices_m=np.concatenate(positions), faces=np.concatenate(faces), color_rgba=_color(doc, primitives[0]),
                    uv=uv_all, skin=skin)  # fmt: skip


def read_skinned_meshes(doc: dict[str, Any], binary: bytes, where: str) -> dict[str, MeshData]:
    """Node name -> skinned mesh for every node of `doc` that has a `skin`."""
    out: dict[str, MeshData] = {}
    for i, node in enumerate(doc.get("nodes", [])):
        if "skin" in node:
            name = str(node.get("name", ""))
            try:
                out[name] = _skin_mesh(doc, binary, node, f"{where} node {name or i!r}")
            except (KeyError, TypeError, ValueError) as exc:
                raise ModelError(f"{where} node {name or i!r}: malformed skin ({exc})") from exc
    return out
