"""Export an animation as a glTF 2.0 animation of the model's node graph.

The model's graph is written by trimesh (`authoring.model.gltf_io`); this module appends one glTF
animation: a sampler per animated node and channel, baked at the export frame rate (one key per
frame, `LINEAR` or `STEP`). Nodes carrying DOFs get `rotation` channels (their rest rotation times
the joint rotations); the graph's roots get `rotation` and `translation` channels (the root pose times
their rest transform). Animated nodes are written as translation / rotation / scale instead of a
matrix, as glTF requires. glTF quaternions are `[x, y, z, w]`. Calibrated cameras can go with it
(`cameras=`, see `authoring.animation.gltf_cameras`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from authoring.animation.gltf_cameras import CameraExport, add_cameras
from authoring.animation.interpolate import continuous_hemisphere
from authoring.animation.tracks import Animation
from authoring.errors import AnimationError, ModelError
from authoring.model.gltf_buffers import GltfBuffer
from authoring.model.gltf_io import gltf_document, write_gltf_document
from authoring.model.model import Model
from authoring.model.rotations import axis_angle_matrix, matrix_from_quaternion, quaternion_from_matrix, rigid_transform

__all__ = ["export_gltf_animation"]

Array = NDArray[np.float64]


def _trs(matrix: Array, name: str) -> tuple[Array, Array, float]:
    """Translation, rotation `[w, x, y, z]` and uniform scale of a rest transform."""
    m = matrix[:3, :3]
    s = float(np.cbrt(np.linalg.det(m)))
    r = m / s
    if s <= 0 or not np.allclose(r.T @ r, np.eye(3), atol=1e-6):
        raise ModelError(
            f"glTF animation: node {name!r} rest transform shears or scales non-uniformly; it cannot be animated"
        )
    return matrix[:3, 3].copy(), quaternion_from_matrix(r), s


def _local_rotations(model: Model, dofs_rad: Array) -> dict[str, Array]:
    """`(F, 3, 3)` joint rotation product of every node that carries DOFs."""
    out: dict[str, Array] = {}
    for j, d in enumerate(model.dofs.dofs):
        r = axis_angle_matrix(np.asarray(d.axis), dofs_rad[:, j])
        out[d.node] = out[d.node] @ r if d.node in out else r
    return out


def export_gltf_animation(
    model: Model,
    animation: Animation,
    path: str | Path,
    *,
    fps: float | None = None,
    interpolation: Literal["LINEAR", "STEP"] = "LINEAR",
    name: str = "animation",
    cameras: CameraExport | None = None,
) -> int:
    """Write `path` (.glb or .gltf): the model's graph with `animation` baked at `fps`; returns frames.

    `cameras`: also write these calibrated cameras as glTF cameras (see `authoring.animation.gltf_cameras`).
    """
    if interpolation not in ("LINEAR", "STEP"):
        raise AnimationError(f"glTF sampler interpolation {interpolation!r}: expected LINEAR or STEP")
    poses = animation.frames(model, fps)
    if poses.times_s.size < 1:
        raise AnimationError("glTF export: the animation has no frames")
    doc, binary = gltf_document(model.graph)
    index = {n.get("name"): i for i, n in enumerate(doc.get("nodes", []))}
    rotations = _local_rotations(model, poses.dofs_rad)
    root_pose = rigid_transform(poses.positions_m, poses.quaternions_wxyz)
    buf = GltfBuffer(doc, binary)
    times = buf.add(poses.times_s, "SCALAR")
    samplers: list[dict[str, Any]] = []
    channels: list[dict[str, Any]] = []

    def channel(node: int, path_name: str, values: Array, kind: str) -> None:
        samplers.append({"input": times, "output": buf.add(values, kind), "interpolation": interpolation})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path_name}})

    for node in model.graph.nodes:
        is_root = node.parent is None
        if node.name not in rotations and not is_root:
            continue
        gi = index.get(node.name)
        if gi is None:
            raise ModelError(f"glTF export: node {node.name!r} is missing from the written document")
        t, q, s = _trs(node.parent_from_node, node.name)
        rot = np.broadcast_to(matrix_from_quaternion(q), (poses.times_s.size, 3, 3))
        if node.name in rotations:
            rot = rot @ rotations[node.name]
        trans = np.broadcast_to(t, (poses.times_s.size, 3))
        if is_root:
            trans = (root_pose[:, :3, :3] @ t) + root_pose[:, :3, 3]
            rot = root_pose[:, :3, :3] @ rot
            channel(gi, "translation", trans, "VEC3")
        quat = continuous_hemisphere(quaternion_from_matrix(rot))
        channel(gi, "rotation", quat[:, [1, 2, 3, 0]], "VEC4")
        gnode = doc["nodes"][gi]
        gnode.pop("matrix", None)
        gnode.update(translation=t.tolist(), rotation=q[[1, 2, 3, 0]].tolist(), scale=[s, s, s])
    doc.setdefault("animations", []).append({"name": name, "samplers": samplers, "channels": channels})
    if cameras is not None:
        add_cameras(doc, cameras)
    write_gltf_document(doc, bytes(buf.data), path)
    return int(poses.times_s.size)
