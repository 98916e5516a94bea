"""Node graphs to and from glTF 2.0 (.glb binary or .gltf with embedded buffers), through trimesh.

Each graph node becomes a glTF node of the same name (trimesh's scene root `world` is not written);
meshes keep their vertices in the node's frame, their colour as a PBR base colour factor, their vertex
colours (COLOR_0) and texture (baseColorTexture); the factor and COLOR_0 are written in linear light, as
glTF says (the mesh's colours are sRGB-encoded), the texture as the sRGB image it is. Reading takes any glTF 2.0 file trimesh reads: no
material, vertex colours, factors, textures, several meshes and primitives per node, node transforms
(`authoring.model.gltf_visuals` says what each look becomes); a file of points or lines only is refused. Skinned
meshes (JOINTS_0 / WEIGHTS_0 and a glTF skin) go through `authoring.model.gltf_skin`, since trimesh
reads and writes no skins. The GLB container helpers (`unpack_glb`, `pack_glb`) let
`authoring.animation.gltf_anim` append animations to what is written, since trimesh writes no
animations either.
"""

from __future__ import annotations

import base64
import io
import json
import logging
import struct
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray
from PIL import Image
from trimesh.visual.material import PBRMaterial

from authoring.errors import ModelError
from authoring.model.files import write_atomic
from authoring.model.gltf_buffers import GltfBuffer
from authoring.model.gltf_skin import add_skins, read_skinned_meshes
from authoring.model.gltf_visuals import exact_factors, mesh_data
from authoring.model.graph import MeshData, Node, NodeGraph
from authoring.model.srgb import srgb_to_linear
from protocol.schema import parse_json

__all__ = [
    "gltf_document",
    "load_graph",
    "pack_glb",
    "read_gltf_document",
    "save_graph",
    "unpack_glb",
    "write_gltf_document",
]

log = logging.getLogger(__name__)

_WORLD = "world"
_GLB_MAGIC, _JSON_CHUNK, _BIN_CHUNK = 0x46546C67, 0x4E4F534A, 0x004E4942


def _scene(graph: NodeGraph) -> trimesh.Scene:
    if _WORLD in graph:
        raise ModelError(f"saving glTF: node name {_WORLD!r} is reserved for the scene root; rename that node")
    scene = trimesh.Scene(base_frame=_WORLD)
    for node in graph.nodes:
        parent = node.parent or _WORLD
        if node.mesh is None:
            scene.graph.update(frame_from=parent, frame_to=node.name, matrix=node.parent_from_node)
            continue
        # glTF's factor and COLOR_0 are linear light; the mesh's colours are sRGB-encoded. trimesh keeps
        # both to 8 bits; `_exact_factors` puts the factor's every digit back into the document.
        rgba = np.round(_linear_rgba(node.mesh.color_rgba) * 255).astype(np.uint8)
        image = None if node.mesh.texture_rgb is None else Image.fromarray(node.mesh.texture_rgb)
        material = PBRMaterial(name=node.name, baseColorFactor=rgba, baseColorTexture=image)  # type: ignore[no-untyped-call]
        visual = trimesh.visual.TextureVisuals(uv=node.mesh.uv, material=material)  # type: ignore[no-untyped-call]
        if node.mesh.vertex_rgba is not None:
            visual.vertex_attributes["color"] = np.round(_linear_rgba(node.mesh.vertex_rgba) * 255).astype(np.uint8)
        mesh = trimesh.Trimesh(vertices=node.mesh.vertices_m, faces=node.mesh.faces, visual=visual, process=False)
        scene.add_geometry(
            mesh,
            node_name=node.name,
            geom_name=f"{node.name}-mesh",
            parent_node_name=parent,
            transform=node.parent_from_node,
        )
    return scene


def _linear_rgba(srgb_rgba: Any) -> NDArray[np.float64]:
    """sRGB-encoded RGBA (..., 4) -> glTF's linear RGBA (alpha kept)."""
    rgba = np.array(srgb_rgba, dtype=np.float64)
    rgba[..., :3] = srgb_to_linear(rgba[..., :3])
    return rgba


def _exact_factors(doc: dict[str, Any], graph: NodeGraph) -> None:
    """Each mesh node's material (named for the node) gets its baseColorFactor in full, not trimesh's 8 bits."""
    factors = {node.name: _linear_rgba(node.mesh.color_rgba) for node in graph.nodes if node.mesh is not None}
    for material in doc.get("materials", []):
        factor = factors.get(material.get("name"))
        if factor is not None:
            material.setdefault("pbrMetallicRoughness", {})["baseColorFactor"] = [float(c) for c in factor]


def unpack_glb(data: bytes, where: str = "reading GLB") -> tuple[dict[str, Any], bytes]:
    """The JSON document and the binary buffer of a GLB file (`where` starts each error's message)."""
    if len(data) < 20:
        raise ModelError(f"{where}: {len(data)} bytes is too short for a GLB header")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != _GLB_MAGIC or version != 2 or length > len(data):
        raise ModelError(f"{where}: bad header (magic {magic:#x}, version {version}); expected glTF 2.0 binary")
    doc: dict[str, Any] | None = None
    binary = b""
    offset = 12
    while offset + 8 <= length:
        chunk_len, chunk_type = struct.unpack_from("<II", data, offset)
        chunk = data[offset + 8 : offset + 8 + chunk_len]
        if chunk_type == _JSON_CHUNK:
            try:
                text = chunk.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise ModelError(f"{where}: the JSON chunk is not UTF-8 ({exc.reason})") from None
            doc = _document(parse_json(text, f"{where}: the JSON chunk", error=ModelError), where)
        elif chunk_type == _BIN_CHUNK:
            binary = bytes(chunk)
        offset += 8 + chunk_len
    if doc is None:
        raise ModelError(f"{where}: no JSON chunk")
    return doc, binary


_ARRAYS = ("nodes", "meshes", "accessors", "bufferViews", "buffers", "skins", "materials", "scenes", "animations")


def _gltf_json(data: bytes, path: Path) -> dict[str, Any]:
    where = f"reading glTF {str(path)!r}"
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{where}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    return _document(parse_json(text, where, error=ModelError), where)


def _document(doc: Any, where: str) -> dict[str, Any]:
    """A glTF JSON document, checked as far as reading it needs: an object, `asset.version` 2.x, and
    each top-level array an array of objects."""
    if not isinstance(doc, dict):
        raise ModelError(f"{where}: the document is a JSON {type(doc).__name__}: expected a glTF object")
    asset = doc.get("asset")
    version = asset.get("version") if isinstance(asset, dict) else None
    if not (isinstance(version, str) and version.startswith("2")):
        raise ModelError(f'{where}: asset.version = {version!r}: expected a glTF 2.0 file ("2.0")')
    for key in _ARRAYS:
        items = doc.get(key, [])
        if not (isinstance(items, list) and all(isinstance(item, dict) for item in items)):
            raise ModelError(f"{where}: {key}: expected an array of objects")
    return doc


def pack_glb(doc: dict[str, Any], binary: bytes) -> bytes:
    """A GLB file from a JSON document and its single binary buffer (both padded to 4 bytes)."""
    js = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    js += b" " * (-len(js) % 4)
    binary = binary + b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(js) + (8 + len(binary) if binary else 0)
    out = struct.pack("<III", _GLB_MAGIC, 2, total) + struct.pack("<II", len(js), _JSON_CHUNK) + js
    if binary:
        out += struct.pack("<II", len(binary), _BIN_CHUNK) + binary
    return out


def gltf_document(graph: NodeGraph) -> tuple[dict[str, Any], bytes]:
    """The glTF JSON document and binary buffer of `graph`: what trimesh writes, plus the skins."""
    doc, binary = unpack_glb(_scene(graph).export(file_type="glb"))  # type: ignore[no-untyped-call]
    _exact_factors(doc, graph)
    if not any(n.mesh is not None and n.mesh.skin is not None for n in graph.nodes):
        return doc, binary
    buffer = GltfBuffer(doc, binary)
    add_skins(doc, buffer, graph)
    return doc, bytes(buffer.data)


def write_gltf_document(doc: dict[str, Any], binary: bytes, path: str | Path) -> None:
    """Write `.glb`, or `.gltf` with the buffer embedded as a base64 data URI (atomic rename)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".glb":
        payload = pack_glb(doc, binary)
    elif suffix == ".gltf":
        doc = json.loads(json.dumps(doc))
        if binary:
            uri = "data:application/octet-stream;base64," + base64.b64encode(binary).decode("ascii")
            doc["buffers"] = [{"byteLength": len(binary), "uri": uri}]
        payload = json.dumps(doc, indent=1).encode("utf-8")
    else:
        raise ModelError(f"writing glTF {str(p)!r}: suffix {p.suffix!r}: expected .glb or .gltf")
    write_atomic(p, payload, "glTF")


def read_gltf_document(path: str | Path) -> tuple[dict[str, Any], bytes]:
    """The JSON document and binary buffer of a `.glb`, or of a `.gltf` whose buffer is an embedded data URI
    (what `write_gltf_document` writes). A file that cannot be read or parsed is a `ModelError` naming it."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ModelError(f"reading glTF {str(p)!r}: {exc.strerror}") from exc
    if p.suffix.lower() == ".glb":
        return unpack_glb(data, f"reading glTF {str(p)!r}")
    doc = _gltf_json(data, p)
    buffers = doc.get("buffers") or [{}]
    uri = str(buffers[0].get("uri", ""))
    if not uri:
        return doc, b""
    if not uri.startswith("data:") or "," not in uri:
        raise ModelError(f"reading glTF {str(p)!r}: buffer uri {uri[:40]!r}: expected an embedded data: URI")
    return doc, base64.b64decode(uri.split(",", 1)[1])


def save_graph(graph: NodeGraph, path: str | Path) -> None:
    """Write the node graph as `.glb` or `.gltf`."""
    doc, binary = gltf_document(graph)
    write_gltf_document(doc, binary, path)


def load_graph(path: str | Path) -> NodeGraph:
    """Read a `.glb` / `.gltf` file's node graph (names, parents, rest transforms, meshes)."""
    p = Path(path)
    if p.suffix.lower() not in (".glb", ".gltf"):
        raise ModelError(f"reading glTF {str(p)!r}: suffix {p.suffix!r}: expected .glb or .gltf")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ModelError(f"reading glTF {str(p)!r}: {exc.strerror}") from exc
    # The document is read and checked first (bounded JSON, glTF 2.0, the top-level arrays of objects),
    # so that trimesh only sees a plausible file.
    doc = unpack_glb(data, f"reading glTF {str(p)!r}")[0] if p.suffix.lower() == ".glb" else _gltf_json(data, p)
    try:
        scene = trimesh.load_scene(io.BytesIO(data), file_type=p.suffix.lower()[1:], process=False)
    except Exception as exc:  # a third-party parser of an outside file: any failure is the file's
        raise ModelError(
            f"reading glTF {str(p)!r}: not a readable glTF 2.0 file ({type(exc).__name__}: {exc})"
        ) from exc
    skinned: dict[str, MeshData] = {}
    if any("skin" in n for n in doc.get("nodes", [])):
        skinned = read_skinned_meshes(*read_gltf_document(p), f"reading glTF {str(p)!r}")
    factors = exact_factors(doc)
    order = {str(n.get("name")): i for i, n in enumerate(doc.get("nodes", []))}  # keep the file's sibling order
    base = scene.graph.base_frame
    parents = scene.graph.transforms.parents
    nodes = []
    undrawable: list[str] = []  # points and lines: the renderer draws triangles
    for name in sorted(scene.graph.nodes, key=lambda n: order.get(str(n), len(order))):
        if name == base:
            continue
        parent = parents.get(name)
        try:
            matrix, geom_name = scene.graph.get(frame_to=name, frame_from=parent)
        except ValueError as exc:  # trimesh's graph of a broken file: a node it cannot reach
            raise ModelError(f"reading glTF {str(p)!r}: node {str(name)!r}: {exc}; expected every node "
                             "reachable from a scene's nodes") from None  # fmt: skip
        mesh = skinned.get(str(name))
        geom = None if geom_name is None else scene.geometry.get(geom_name)
        if mesh is None and isinstance(geom, trimesh.Trimesh):
            mesh = mesh_data(geom, f"reading glTF {str(p)!r}: mesh {str(geom_name)!r} of node {str(name)!r}", factors)
        elif geom is not None and mesh is None:
            undrawable.append(f"{type(geom).__name__} {str(geom_name)!r}")
        parent_name = None if parent in (None, base) else str(parent)
        nodes.append(Node(name=str(name), parent=parent_name, parent_from_node=matrix, mesh=mesh))
    if undrawable and not any(node.mesh is not None for node in nodes):
        raise ModelError(f"reading glTF {str(p)!r}: no triangle mesh to draw, only {', '.join(undrawable)} "
                         "(points or lines); expected triangles (glTF primitive mode 4)")  # fmt: skip
    if undrawable:
        log.warning("reading glTF %r: left out %s (points or lines): the renderer draws triangles",
                    str(p), ", ".join(undrawable))  # fmt: skip
    try:
        return NodeGraph.from_unordered(nodes)
    except ModelError as exc:  # the graph's own checks: say whose graph
        raise ModelError(f"reading glTF {str(p)!r}: {exc}") from None
