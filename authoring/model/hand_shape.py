"""The built-in hand's shape as an implicit surface: rounded cones and ellipsoids around its bones.

Every `Primitive` is a signed distance (metres, negative inside) in the model frame at the bind pose
(all DOFs 0), tied to the joint node that will carry the skin around it. `hand_primitives` lays them
over the skeleton: per finger a tapering, slightly flattened rounded cone per phalanx and one along the
metacarpal, a pulp pad under the fingertip, a knuckle over each metacarpal head; the thumb likewise;
the palm's pads (thenar and hypothenar eminences, the pad under the finger bases, the first web), the
carpus and a short stump of forearm. `field` joins them with a polynomial smooth minimum (blend
`BLEND_M` between a digit's parts, `PALM_BLEND_M` for the palm's), which fills the webs between
fingers and rounds every junction, and cuts the forearm off across `CUT_Y_M`.

Widths (breadths across the knuckles, depth / breadth 0.85 for fingers) are between the men's and
women's medians of British adults tabulated by Pheasant & Haslegrave (Bodyspace, 3rd ed., 2006: hand
breadth across the metacarpals 85 / 75 mm), scaled to the 187 mm hand of `authoring.model.hand`
(whose metacarpal heads sit 54 mm apart: the skin measures 76 mm across them); the pads are shaped by
eye on that frame.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["BLEND_M", "CHAINS", "FINGERS", "PALM", "Primitive", "field", "hand_primitives"]

Array = NDArray[np.float64]
BLEND_M = 0.0025
PALM_BLEND_M = 0.007
PALM = ""  # the joint of primitives whose skin the metacarpals share (by nearness)
CUT_Y_M = -0.024  # the forearm's end: a plane across it, this far proximal of the wrist joint
FINGERS = ("index", "middle", "ring", "pinky")
# Radii (half breadths) in metres at the fingers' metacarpal base, MCP, PIP and DIP joints and tip sphere.
RADII_M = {
    "thumb": (0.0130, 0.0115, 0.0103, 0.0090),  # CMC, MCP, IP, tip
    "index": (0.0085, 0.0100, 0.0090, 0.0080, 0.0070),
    "middle": (0.0085, 0.0103, 0.0093, 0.0083, 0.0072),
    "ring": (0.0080, 0.0097, 0.0088, 0.0078, 0.0068),
    "pinky": (0.0075, 0.0087, 0.0079, 0.0070, 0.0061),
}
FINGER_FLAT = 0.85  # finger depth / breadth
PALM_FLAT = 0.78
# Chains: the nodes along a digit (metacarpal, proximal, [middle,] distal) whose skin blends along its axis.
CHAINS = {"thumb": ("thumb1", "thumb2", "thumb3"), **{f: (f"{f}0", f"{f}1", f"{f}2", f"{f}3") for f in FINGERS}}


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Primitive:
    """A rounded cone along the local +Y of `frame` (length, end radii; local Z squashed by `flat`), or
    an ellipsoid at the origin of `frame` (semi-axes along its x, y, z). `frame` is model_from_local."""

    joint: str  # PALM: shared by the metacarpals
    kind: Literal["cone", "ellipsoid"]
    frame: Array
    length_m: float = 0.0
    radii_m: tuple[float, float] = (0.0, 0.0)
    semi_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    flat: float = 1.0
    power: float = 2.0  # ellipsoid: the norm's exponent (above 2, boxier: the palm's slab)
    blend_m: float = BLEND_M  # how far the smooth union with what comes before it reaches
    chain: str = ""  # the digit whose axis blends this primitive's skin ("" for the palm's pads)

    def bounds(self) -> tuple[Array, Array]:
        """A box (model frame) outside which the distance exceeds 0."""
        if self.kind == "cone":
            reach = max(self.radii_m)
            ends = self.frame[:3, :3] @ np.array([[0.0, 0.0], [0.0, self.length_m], [0.0, 0.0]]) + self.frame[:3, 3:4]
            return ends.min(axis=1) - reach, ends.max(axis=1) + reach
        reach = max(self.semi_m) * 3.0**0.5
        return self.frame[:3, 3] - reach, self.frame[:3, 3] + reach

    def distance(self, points_m: Array) -> Array:
        """`(N,)` approximate signed distances of `(N, 3)` model-frame points."""
        q = (points_m - self.frame[:3, 3]) @ self.frame[:3, :3]
        if self.kind == "ellipsoid":
            semi = np.array(self.semi_m)
            r = q / semi
            if self.power == 2.0:
                norm = np.sqrt(np.einsum("ij,ij->i", r, r))
            else:
                norm = np.sum(np.abs(r) ** self.power, axis=1) ** (1.0 / self.power)
            return np.asarray((norm - 1.0) * float(semi.min()), dtype=np.float64)
        q[:, 2] /= self.flat
        return _round_cone(q, self.length_m, *self.radii_m)


def _round_cone(q: Array, length: float, r1: float, r2: float) -> Array:
    """Signed distance to the rounded cone from (0, 0, 0) radius r1 to (0, length, 0) radius r2."""
    l2 = length * length
    rr = r1 - r2
    a2 = l2 - rr * rr
    y = q[:, 1] * length
    z = y - l2
    x2 = l2 * l2 * (q[:, 0] ** 2 + q[:, 2] ** 2)
    y2, z2 = y * y * l2, z * z * l2
    k = np.sign(rr) * rr * rr * x2
    far = np.sqrt(x2 + z2) / l2 - r2
    near = np.sqrt(x2 + y2) / l2 - r1
    side = (np.sqrt(x2 * a2 / l2) + y * rr) / l2 - r1
    return np.where(np.sign(z) * a2 * z2 > k, far, np.where(np.sign(y) * a2 * y2 < k, near, side))


def _frame(origin: ArrayLike, y_axis: ArrayLike, z_hint: ArrayLike) -> Array:
    y = np.asarray(y_axis, dtype=np.float64)
    y = y / np.linalg.norm(y)
    z = np.asarray(z_hint, dtype=np.float64)
    z = z - (z @ y) * y
    z /= np.linalg.norm(z)
    m = np.eye(4)
    m[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    m[:3, 3] = origin
    return m


def _pad(joint: str, centre_mm: Sequence[float], semi_mm: Sequence[float], y_axis: ArrayLike = (0, 1, 0),
         z_hint: ArrayLike = (0, 0, 1), power: float = 2.0) -> Primitive:  # fmt: skip
    """An ellipsoid of the palm (millimetres in, metres out), joined with the palm's wide blend."""
    return Primitive(joint=joint, kind="ellipsoid", frame=_frame(np.asarray(centre_mm) / 1000.0, y_axis, z_hint),
                     semi_m=(semi_mm[0] / 1000.0, semi_mm[1] / 1000.0, semi_mm[2] / 1000.0), power=power,
                     blend_m=PALM_BLEND_M)  # fmt: skip


def _digit(prefix: str, digit: str, world: Mapping[str, Array], distal_length_m: float) -> list[Primitive]:
    """Rounded cones along a digit's segments, its pulp pad and (fingers) the knuckle over the MCP."""
    nodes = [prefix + n for n in CHAINS[digit]]
    radii = RADII_M[digit]
    out = []
    for k, node in enumerate(nodes):
        frame = world[node]
        r0, r1 = radii[k], radii[k + 1]
        last = k == len(nodes) - 1
        length = distal_length_m - r1 if last else float(np.linalg.norm(world[nodes[k + 1]][:3, 3] - frame[:3, 3]))
        flat = FINGER_FLAT if k or digit == "thumb" else PALM_FLAT
        out.append(
            Primitive(joint=node, kind="cone", frame=frame, length_m=length, radii_m=(r0, r1), flat=flat, chain=digit)
        )
    distal = world[nodes[-1]]
    r_tip = radii[-1]
    pulp = distal.copy()  # the fingertip's pad: fuller on the palmar side, towards the tip
    pulp[:3, 3] = distal[:3, :3] @ [0.0, distal_length_m - 1.9 * r_tip, 0.32 * r_tip] + distal[:3, 3]
    out.append(Primitive(joint=nodes[-1], kind="ellipsoid", frame=pulp, semi_m=(0.82 * r_tip, 1.5 * r_tip, 0.72 * r_tip),
                         chain=digit))  # fmt: skip
    if digit != "thumb":
        mcp = world[nodes[1]]
        knuckle = mcp.copy()
        knuckle[:3, 3] = mcp[:3, :3] @ [0.0, -0.002, -0.55 * radii[1]] + mcp[:3, 3]
        out.append(Primitive(joint=nodes[0], kind="ellipsoid", frame=knuckle, semi_m=(0.72 * radii[1], 0.75 * radii[1],
                                                                                        0.55 * radii[1]), chain=digit))  # fmt: skip
    return out


def hand_primitives(
    world: Mapping[str, Array], distal_lengths_m: Mapping[str, float], prefix: str = "r_"
) -> list[Primitive]:
    """The right hand's primitives from its bind-pose `world` (node name -> model_from_node) and the
    distal segments' lengths to the fingertip (digit -> metres)."""
    p = prefix
    out: list[Primitive] = []
    for digit in ("thumb", *FINGERS):
        out += _digit(p, digit, world, distal_lengths_m[digit])
    thumb_axis = world[p + "thumb1"][:3, 1]
    out += [
        _pad(p + "wrist", (0.0, 7.0, 3.0), (25.0, 15.0, 14.0)),  # the carpus
        Primitive(
            joint=p + "wrist",
            kind="cone",
            frame=_frame((0.0, 0.004, 0.003), (0, -1, 0), (0, 0, 1)),
            length_m=0.040,
            radii_m=(0.0245, 0.0255),
            flat=0.68,
            blend_m=PALM_BLEND_M,
        ),  # forearm, cut at CUT_Y_M  # fmt: skip
        _pad(PALM, (-1.5, 50.0, 5.0), (38.0, 35.0, 11.5), power=3.0),  # the palm's slab
        _pad(p + "thumb1", (23.0, 33.0, 13.0), (12.0, 21.0, 10.0), thumb_axis, (-0.6, 0.0, 0.8)),  # thenar eminence
        _pad(p + "pinky0", (-27.0, 42.0, 8.0), (9.0, 28.0, 9.0), (-0.12, 1.0, 0.0), (0.3, 0.0, 1.0)),  # hypothenar
    ]
    return out


def field(primitives: Sequence[Primitive], origin_m: Array, shape: tuple[int, int, int], spacing_m: float) -> Array:
    """The joined signed distance sampled on a grid: `(X, Y, Z)` values at origin + index * spacing."""
    out = np.full(shape, 1.0)
    axes = [origin_m[i] + spacing_m * np.arange(shape[i]) for i in range(3)]
    for prim in primitives:
        low, high = prim.bounds()
        lo = [max(0, int(np.floor((low[i] - prim.blend_m - origin_m[i]) / spacing_m))) for i in range(3)]
        hi = [min(shape[i], int(np.ceil((high[i] + prim.blend_m - origin_m[i]) / spacing_m)) + 1) for i in range(3)]
        if any(h <= low_i for low_i, h in zip(lo, hi, strict=True)):
            continue
        gx, gy, gz = np.meshgrid(axes[0][lo[0] : hi[0]], axes[1][lo[1] : hi[1]], axes[2][lo[2] : hi[2]], indexing="ij")
        d = prim.distance(np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])).reshape(gx.shape)
        block = out[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        k = prim.blend_m
        h = np.maximum(k - np.abs(block - d), 0.0) / k
        out[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = np.minimum(block, d) - 0.25 * k * h * h
    return np.asarray(np.maximum(out, CUT_Y_M - axes[1][None, :, None]), dtype=np.float64)
