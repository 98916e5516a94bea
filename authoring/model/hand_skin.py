"""The built-in hand's skin: its implicit shape meshed, smoothed and weighted; tips on the pulp; nails.

`build_skin(skeleton)` takes the hand's node graph at its bind pose (all DOFs 0) and returns

- the skin: the joined primitives of `authoring.model.hand_shape` sampled every `GRID_M`, meshed by
  marching cubes (scikit-image), Taubin-smoothed (trimesh) into one closed surface in the model frame;
- its weights: each vertex's nearness to the primitives (`exp(-d / WEIGHT_FALLOFF_M)`) summed per
  joint; the palm's slab goes to the nearest metacarpals (blended over `PALM_SPREAD_M`), so the
  ulnar palm cups with the ring and little metacarpals; a digit's primitives share theirs along the digit's axis (a smoothstep across each
  joint, `JOINT_BLEND` of the joint's radius to either side), so that phalanges stay rigid between their
  joints; then averaged over the surface (`WEIGHT_SMOOTHING` rounds of neighbour means), the four
  heaviest kept and normalised;
- the tips: for each digit the point where a ray from the centre of the fingertip's end sphere, 30
  degrees distal of palmar, leaves the skin (the pulp), in the distal node's frame;
- the nails: an elliptic plate laid on the distal phalanx's back (a polar grid of points dropped onto
  the skin), from where the distal joint holds all the weight to near the tip, lifted `NAIL_LIFT_M`,
  closed, and carried rigidly by the distal node.

Everything is deterministic (no random numbers, fixed grid) and takes about 0.2 s; the grid is as coarse
as keeps the fingertips round (about 15,000 faces), since llvmpipe pays for every triangle.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse
import trimesh
from numpy.typing import NDArray
from skimage.measure import marching_cubes

from authoring.errors import ModelError
from authoring.model.graph import MeshData, NodeGraph
from authoring.model.hand_shape import CHAINS, FINGERS, PALM, RADII_M, Primitive, field, hand_primitives
from authoring.model.skin import INFLUENCES, Skin

__all__ = ["GRID_M", "HandSkin", "build_skin"]

Array = NDArray[np.float64]
GRID_M = 0.0028
SMOOTH_ITERATIONS = 10
WEIGHT_FALLOFF_M = 0.0008
# half-width of each joint's blend zone along the digit (MCP, PIP, DIP; the thumb's MCP, IP), in joint radii
JOINT_BLEND = {"thumb": (0.6, 0.6), **dict.fromkeys(FINGERS, (0.6, 0.6, 0.6))}
WEIGHT_SMOOTHING = 3
PALM_SPREAD_M = 0.006  # the palm's skin goes to the nearer metacarpal, blended over about this distance
MIN_WEIGHT = 0.01
PULP_ANGLE_DEG = 30.0
NAIL_LIFT_M, NAIL_DEPTH_M = 0.0004, 0.0003
NAIL_RINGS, NAIL_SIDES = 4, 24


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class HandSkin:
    """The skinned mesh (model frame = bind space), tip points and nail meshes in their distal nodes' frames."""

    mesh: MeshData
    tips: Mapping[str, Array]
    nails: Mapping[str, MeshData]


def _surface(primitives: list[Primitive]) -> trimesh.Trimesh:
    boxes = [p.bounds() for p in primitives]
    low = np.min([b[0] for b in boxes], axis=0) - 3 * GRID_M
    high = np.max([b[1] for b in boxes], axis=0) + 3 * GRID_M
    shape = tuple(int(n) for n in np.ceil((high - low) / GRID_M).astype(int) + 1)
    values = field(primitives, low, shape, GRID_M)  # type: ignore[arg-type]
    verts, faces, _, _ = marching_cubes(values, level=0.0, spacing=(GRID_M,) * 3)  # type: ignore[no-untyped-call]
    mesh = trimesh.Trimesh(vertices=verts + low, faces=faces, process=False)
    _, labels = scipy.sparse.csgraph.connected_components(mesh.edges_sparse, directed=False)
    if labels.max() > 0:  # keep the hand, drop any speck the sampling left
        keep = labels == np.bincount(labels).argmax()
        mesh = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces[keep[mesh.faces].all(axis=1)], process=False)
        mesh.remove_unreferenced_vertices()
    if mesh.volume < 0:
        mesh.invert()
    trimesh.smoothing.filter_taubin(mesh, lamb=0.5, nu=0.53, iterations=SMOOTH_ITERATIONS)  # type: ignore[no-untyped-call]
    if not mesh.is_watertight:
        raise ModelError("built-in hand: the generated skin is not closed (a bug in its shape parameters)")
    return mesh


def _chain_points(world: Mapping[str, Array], nodes: list[str], distal_length_m: float) -> Array:
    points = [world[n][:3, 3] for n in nodes]
    points.append(world[nodes[-1]][:3, :3] @ [0.0, distal_length_m, 0.0] + world[nodes[-1]][:3, 3])
    return np.array(points)


def _along(vertices: Array, points: Array) -> Array:
    """Arc length along the polyline `points` of each vertex's nearest point on it."""
    best = np.full(len(vertices), np.inf)
    arc = np.zeros(len(vertices))
    start = 0.0
    for a, b in zip(points[:-1], points[1:], strict=True):
        ab = b - a
        length = float(np.linalg.norm(ab))
        t = np.clip((vertices - a) @ ab / (length * length), 0.0, 1.0)
        d = np.linalg.norm(vertices - (a + t[:, None] * ab), axis=1)
        closer = d < best
        best[closer], arc[closer] = d[closer], start + t[closer] * length
        start += length
    return arc


def _distance_to_segment(points: Array, a: Array, b: Array) -> Array:
    ab = b - a
    t = np.clip((points - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.asarray(np.linalg.norm(points - (a + t[:, None] * ab), axis=1))


def _smoothstep(x: Array) -> Array:
    t = np.clip(x, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _weights(mesh: trimesh.Trimesh, primitives: list[Primitive], joints: list[str], world: Mapping[str, Array],
             distal_lengths: Mapping[str, float], prefix: str) -> Array:  # fmt: skip
    """`(V, J)` weights of the skin's vertices (see the module docstring)."""
    v = np.asarray(mesh.vertices)
    column = {j: k for k, j in enumerate(joints)}
    raw = np.zeros((len(v), len(joints)))
    near = np.stack([np.exp(-np.maximum(p.distance(v), 0.0) / WEIGHT_FALLOFF_M) for p in primitives], axis=1)
    for digit, names in CHAINS.items():
        nodes = [prefix + n for n in names]
        share = near[:, [k for k, p in enumerate(primitives) if p.chain == digit]].sum(axis=1)
        points = _chain_points(world, nodes, distal_lengths[digit])
        s = _along(v, points)
        bounds = np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))[:-1]
        radii = RADII_M[digit][1 : len(nodes)]
        widths = [k * r for k, r in zip(JOINT_BLEND[digit], radii, strict=True)]
        above = [np.ones(len(v))] + [_smoothstep((s - b + w) / (2 * w)) for b, w in zip(bounds, widths, strict=True)]
        above.append(np.zeros(len(v)))
        for k, node in enumerate(nodes):
            raw[:, column[node]] += share * (above[k] - above[k + 1])
    metacarpals = [prefix + CHAINS[f][0] for f in FINGERS]
    axis_d = np.stack(
        [_distance_to_segment(v, world[m][:3, 3], world[m.replace("0", "1")][:3, 3]) for m in metacarpals], 1
    )
    share = np.exp(-(axis_d - axis_d.min(axis=1, keepdims=True)) / PALM_SPREAD_M)
    share /= share.sum(axis=1, keepdims=True)
    for k, p in enumerate(primitives):
        if p.chain:
            continue
        if p.joint == PALM:
            raw[:, [column[m] for m in metacarpals]] += near[:, k : k + 1] * share
        else:
            raw[:, column[p.joint]] += near[:, k]
    raw /= raw.sum(axis=1, keepdims=True)
    adjacency = mesh.edges_sparse.astype(np.float64)
    mean = scipy.sparse.diags(1.0 / np.asarray(adjacency.sum(axis=1)).ravel()) @ adjacency
    for _ in range(WEIGHT_SMOOTHING):
        raw = 0.5 * raw + 0.5 * (mean @ raw)
    raw[raw < MIN_WEIGHT] = 0.0
    return np.asarray(raw / raw.sum(axis=1, keepdims=True), dtype=np.float64)


def _top_influences(weights: Array) -> tuple[NDArray[np.int64], Array]:
    order = np.argsort(-weights, axis=1, kind="stable")[:, :INFLUENCES]
    w = np.take_along_axis(weights, order, axis=1)
    return order.astype(np.int64), w / w.sum(axis=1, keepdims=True)


def _ray_exit(tri: Array, origins: Array, direction: Array) -> Array:
    """`(R, 3)` nearest points where rays from `origins` along one `direction` cross the `(F, 3, 3)`
    triangles (Moller-Trumbore): from inside a closed mesh, where they leave; from outside, where they enter."""
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = np.atleast_2d(origins)[:, None, :] - tri[None, :, 0]  # (R, F, 3)
    u = np.einsum("rfi,fi->rf", s, p) * inv
    q = np.cross(s, e1)
    w = (q @ direction) * inv
    t = np.einsum("rfi,fi->rf", q, e2) * inv
    hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0)
    if not hit.any(axis=1).all():
        raise ModelError("built-in hand: a ray from a fingertip does not meet the skin (a bug in its shape parameters)")
    return np.asarray(
        np.atleast_2d(origins) + np.where(hit, t, np.inf).min(axis=1)[:, None] * direction, dtype=np.float64
    )


def _nail(mesh: trimesh.Trimesh, frame: Array, length: float, r_tip: float, start_m: float) -> MeshData:
    """The nail plate of one digit in its distal node's frame: an ellipse from `start_m` (where the distal
    joint carries all the skin) to near the tip, laid on the skin's back (rays along the node's +Z)."""
    y0, y1 = start_m, length - 0.3 * r_tip
    centre, half_length, half_width = 0.5 * (y0 + y1), 0.5 * (y1 - y0), 0.74 * r_tip
    angles = np.linspace(0.0, 2 * np.pi, NAIL_SIDES, endpoint=False)
    grid = [np.array([[0.0, centre]])]
    for ring in range(1, NAIL_RINGS + 1):
        scale = ring / NAIL_RINGS
        grid.append(
            np.column_stack([half_width * scale * np.cos(angles), centre + half_length * scale * np.sin(angles)])
        )
    xy = np.concatenate(grid)
    tri = np.asarray(mesh.triangles)
    near = np.linalg.norm(tri.mean(axis=1) - (frame[:3, :3] @ [0.0, centre, 0.0] + frame[:3, 3]), axis=1) < length
    tri = tri[near]  # the fingertip's triangles
    above = np.column_stack([xy, np.full(len(xy), -3 * r_tip)]) @ frame[:3, :3].T + frame[:3, 3]
    surface = (_ray_exit(tri, above, frame[:3, 2]) - frame[:3, 3]) @ frame[:3, :3]
    n = len(xy)
    faces = [[0, 1 + k, 1 + (k + 1) % NAIL_SIDES] for k in range(NAIL_SIDES)]
    for ring in range(NAIL_RINGS - 1):
        inner, outer = 1 + ring * NAIL_SIDES, 1 + (ring + 1) * NAIL_SIDES
        for k in range(NAIL_SIDES):
            k1 = (k + 1) % NAIL_SIDES
            faces += [[inner + k, outer + k, outer + k1], [inner + k, outer + k1, inner + k1]]
    rim = 1 + (NAIL_RINGS - 1) * NAIL_SIDES
    top = np.array(faces)
    sides = [[rim + k, rim + n + k, rim + n + (k + 1) % NAIL_SIDES] for k in range(NAIL_SIDES)]
    sides += [[rim + k, rim + n + (k + 1) % NAIL_SIDES, rim + (k + 1) % NAIL_SIDES] for k in range(NAIL_SIDES)]
    lift = np.array([0.0, 0.0, NAIL_LIFT_M])
    plate = trimesh.Trimesh(vertices=np.concatenate([surface - lift, surface + [0.0, 0.0, NAIL_DEPTH_M]]),
                            faces=np.concatenate([top, top[:, ::-1] + n, np.array(sides)[:, ::-1]]), process=False)  # fmt: skip
    if not plate.is_winding_consistent:
        plate = trimesh.Trimesh(vertices=plate.vertices, faces=np.concatenate([top, top[:, ::-1] + n, np.array(sides)]),
                                process=False)  # fmt: skip
    if plate.volume < 0:
        plate.invert()
    return MeshData(vertices_m=np.asarray(plate.vertices), faces=np.asarray(plate.faces), color_rgba=NAIL_RGBA)


SKIN_RGBA = (0.80, 0.62, 0.53, 1.0)
NAIL_RGBA = (0.90, 0.75, 0.72, 1.0)


def build_skin(skeleton: NodeGraph, prefix: str = "r_") -> HandSkin:
    """The skin, tips and nails of the right hand whose bind pose is `skeleton` at rest (see the module docstring)."""
    world = dict(zip(skeleton.names, skeleton.rest_world(), strict=True))
    distal = {digit: prefix + names[-1] for digit, names in CHAINS.items()}
    lengths = {
        d: float(np.linalg.norm(skeleton.node(f"{prefix}{d}_distal_tip").parent_from_node[:3, 3])) for d in CHAINS
    }
    primitives = hand_primitives(world, lengths, prefix)
    mesh = _surface(primitives)
    metacarpals = {prefix + CHAINS[f][0] for f in FINGERS}  # the palm's shared skin reaches them all
    joints = [n for n in skeleton.names if n in metacarpals or any(p.joint == n for p in primitives)]
    weights = _weights(mesh, primitives, joints, world, lengths, prefix)
    vertex_joints, vertex_weights = _top_influences(weights)
    binds = np.stack([np.linalg.inv(world[j]) for j in joints])
    skin = Skin(joints=tuple(joints), inverse_binds=binds, vertex_joints=vertex_joints, vertex_weights=vertex_weights)
    tips: dict[str, Array] = {}
    nails: dict[str, MeshData] = {}
    angle = np.radians(PULP_ANGLE_DEG)
    for digit, node in distal.items():
        frame, r_tip = world[node], RADII_M[digit][-1]
        centre = frame[:3, :3] @ [0.0, lengths[digit] - r_tip, 0.0] + frame[:3, 3]
        point = _ray_exit(np.asarray(mesh.triangles), centre, frame[:3, :3] @ [0.0, np.sin(angle), np.cos(angle)])[0]
        tips[node] = (point - frame[:3, 3]) @ frame[:3, :3]
        rigid_from = JOINT_BLEND[digit][-1] * RADII_M[digit][-2] + 0.0005  # past the distal joint's blend
        nails[node] = _nail(mesh, frame, lengths[digit], r_tip, rigid_from)
    skinned = MeshData(
        vertices_m=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces), color_rgba=SKIN_RGBA, skin=skin
    )
    return HandSkin(mesh=skinned, tips=tips, nails=nails)
