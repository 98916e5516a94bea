"""Reading back what `authoring animate export` wrote: its animation channels and camera nodes (the tests' check)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from authoring.errors import AnimationError
from authoring.model.gltf_buffers import read_accessor
from authoring.model.gltf_io import read_gltf_document
from authoring.model.rotations import matrix_from_quaternion

Array = NDArray[np.float64]


def read_gltf_animation(path: str | Path) -> tuple[dict[str, Any], dict[str, dict[str, Array]]]:
    """A written file's JSON document and, per node name, its channels' `times` and values.

    Rotations come back as `[w, x, y, z]`.
    """
    doc, binary = read_gltf_document(path)

    def accessor(k: int) -> Array:
        return read_accessor(doc, binary, k, f"glTF animation {str(path)!r}")

    out: dict[str, dict[str, Array]] = {}
    for anim in doc.get("animations", []):
        for ch in anim["channels"]:
            sampler = anim["samplers"][ch["sampler"]]
            node = doc["nodes"][ch["target"]["node"]].get("name", str(ch["target"]["node"]))
            entry = out.setdefault(node, {})
            entry["times"] = accessor(sampler["input"])[:, 0]
            values = accessor(sampler["output"])
            entry[ch["target"]["path"]] = values[:, [3, 0, 1, 2]] if ch["target"]["path"] == "rotation" else values
    return doc, out


@dataclass(frozen=True, slots=True, kw_only=True)
class GltfCamera:
    """A camera node read back: its world pose (glTF camera frame), perspective and extras (radians, metres)."""

    node: str
    name: str
    world_from_camera: Array
    yfov_rad: float
    aspect_ratio: float | None
    znear_m: float
    zfar_m: float | None
    extras: Mapping[str, Any]


def _local_matrix(node: Mapping[str, Any]) -> Array:
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=float).reshape(4, 4).T
    x, y, z, w = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
    local = np.eye(4)
    local[:3, :3] = matrix_from_quaternion([w, x, y, z]) * np.asarray(node.get("scale", [1.0, 1.0, 1.0]), dtype=float)
    local[:3, 3] = node.get("translation", [0.0, 0.0, 0.0])
    return local


def read_gltf_cameras(path: str | Path) -> dict[str, GltfCamera]:
    """Node name -> camera of every node of `path` (.glb / .gltf) that carries a perspective camera."""
    doc, _ = read_gltf_document(path)
    nodes: list[dict[str, Any]] = doc.get("nodes", [])
    cameras: list[dict[str, Any]] = doc.get("cameras", [])
    parent = {child: i for i, node in enumerate(nodes) for child in node.get("children", [])}

    def world(i: int) -> Array:
        local = _local_matrix(nodes[i])
        return local if i not in parent else world(parent[i]) @ local

    out: dict[str, GltfCamera] = {}
    for i, node in enumerate(nodes):
        if "camera" not in node:
            continue
        name = str(node.get("name", i))
        index = node["camera"]
        if not isinstance(index, int) or not 0 <= index < len(cameras):
            raise AnimationError(
                f"glTF {str(path)!r} node {name!r}: camera = {index!r}: expected 0..{len(cameras) - 1}"
            )
        camera = cameras[index]
        if camera.get("type") != "perspective":
            raise AnimationError(
                f"glTF {str(path)!r} camera {index}: type {camera.get('type')!r}: expected 'perspective'"
            )
        perspective = camera["perspective"]
        out[name] = GltfCamera(
            node=name,
            name=str(camera.get("name", index)),
            world_from_camera=world(i),
            yfov_rad=float(perspective["yfov"]),
            aspect_ratio=None if "aspectRatio" not in perspective else float(perspective["aspectRatio"]),
            znear_m=float(perspective["znear"]),
            zfar_m=None if "zfar" not in perspective else float(perspective["zfar"]),
            extras=camera.get("extras", {}),
        )
    return out
