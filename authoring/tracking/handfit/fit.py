"""One frame's fit: the hand's root and DOFs that best explain both eyes (scipy's least_squares, trf).

The residuals, each divided by its standard deviation (`FitWeights`), stacked for both eyes:

- silhouette, model to image: every sampled skin point projected, the observed mask's outside distance
  there (0 inside the hand's mask);
- silhouette, image to model: every sampled contour point of the mask, its distance along the
  contour's outward normal to the model's outline there: the skin vertex that reaches furthest out
  along that normal near it (re-assigned at each evaluation, held while the Jacobian is taken), so
  the model's outline meets the mask's edge, neither inside nor outside it;
- features: image features tracked from the frame before, each attached there to a skin vertex: that
  vertex's projection minus where the feature's track says it should be;
- anchors: the animator's marks (a model tip in one eye): the tip's projection minus the mark (marks
  propagated from a click by Lucas-Kanade count, less, as well);
- the prior: the pose vector minus the prediction from the frame before; the root minus the animator's
  root (at a keyframe; between keyframes, `between_keys` times looser, minus the animator's root keys
  interpolated); the DOFs minus their rest values (weak); and each finger's last flexion minus
  `DIP_PER_PIP` of its middle one (the joints' coupling);

under a soft-L1 loss (an occluded point, a background speck, a lost feature weigh little), inside the
joint limits (bounds). The Jacobian is forward differences of all pose parameters at once: one batched
posing of `1 + 6 + D` poses per evaluation.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial import cKDTree

from authoring.errors import TrackingError
from authoring.geometry.camera import Camera
from authoring.geometry.projection import project_camera_points
from authoring.tracking.handfit.observe import EyeView, sample
from authoring.tracking.handfit.surface import HandSurface, RootPose

__all__ = ["Anchor", "FitWeights", "FrameFit", "FrameInput", "fit_frame"]

Array = NDArray[np.float64]
STEPS = (1e-3, 1e-3, 1e-3, 5e-4, 5e-4, 5e-4)  # rotation (rad), translation (m); DOFs use DOF_STEP_RAD
DOF_STEP_RAD = 2e-3
DIVERGED_M = 0.05
DIP_PER_PIP = 2.0 / 3.0  # a finger's last joint bends about two thirds as far as its middle one
REACH_PX, BAND_PX = 12.0, 1.5  # where the outline vertex of a contour point is looked for


@dataclass(frozen=True, slots=True, kw_only=True)
class FitWeights:
    """Standard deviations of the residuals (see the module docstring)."""

    silhouette_px: float = 2.0
    feature_px: float = 8.0
    anchor_px: float = 0.7
    propagated_px: float = 1.0
    prior_rotation_rad: float = np.radians(1.0)
    prior_position_m: float = 0.0015
    prior_dof_rad: float = np.radians(1.5)
    root_anchor_rad: float = np.radians(1.5)
    root_anchor_m: float = 0.002
    between_keys: float = 3.0  # the animator's root interpolated between keyframes: this many times looser
    rest_dof_rad: float = np.radians(90.0)
    coupling_rad: float = np.radians(5.0)  # a finger's last flexion against DIP_PER_PIP of its middle one
    loss_scale: float = 3.0
    unsure_px: float = 2.5


@dataclass(frozen=True, slots=True, kw_only=True)
class Anchor:
    """A mark the fit must meet: model tip `tip` (an index into the model's tips) at `uv` in `eye` (0, 1);
    `propagated`: a mark tracked from a click (Lucas-Kanade), not clicked: `propagated_px` applies."""

    tip: int
    eye: int
    uv: tuple[float, float]
    propagated: bool = False


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FrameInput:
    """Everything one frame's fit uses besides the model and cameras."""

    frame: int
    views: tuple[EyeView, EyeView]
    reference: RootPose  # the root the pose vector is relative to (the prediction's)
    held_rad: Array  # (D_model,) the model's DOFs; the fitted ones are the prediction
    prediction: Array  # (6 + D,) pose vector the temporal prior pulls towards (0 root part)
    rest: Array  # (D,) rest values of the fitted DOFs
    anchors: tuple[Anchor, ...] = ()
    root_anchor: RootPose | None = None
    root_anchor_keyed: bool = True  # the animator's root at this frame (else interpolated from the keyframes)
    features: tuple[tuple[NDArray[np.int64], Array], ...] = field(default_factory=tuple)  # per eye: vertices, targets


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FrameFit:
    """A frame's result: DOFs `(D_model,)`, world_from_model `(4, 4)`, image residual RMS (px), unsure."""

    frame: int
    dofs_rad: Array
    world_from_model: Array
    residual_px: float
    unsure: bool
    evaluations: int


class _Eye:
    """One camera's projection with its parameters taken once per fit (`Camera.project` derives its
    rotation from Euler angles at every call)."""

    def __init__(self, camera: Camera) -> None:
        self.rotation_t, self.position = camera.R.T, np.asarray(camera.position, dtype=np.float64)
        self.focal_px, self.principal = camera.focal_px, np.asarray(camera.principal_point, dtype=np.float64)
        self.distortion, self.aspect = camera.distortion, camera.pixel_aspect

    def project(self, xyz: Array) -> Array:
        """`(..., 3)` world points -> `(..., 2)` pixels, as `Camera.project`."""
        flat = (xyz.reshape(-1, 3) - self.position) @ self.rotation_t
        uv = project_camera_points(flat, self.focal_px, self.principal, self.distortion, self.aspect)
        return uv.reshape(*xyz.shape[:-1], 2)


class _Residuals:
    def __init__(self, surface: HandSurface, cameras: tuple[Camera, Camera], data: FrameInput, w: FitWeights) -> None:
        self.s, self.cams, self.d, self.w = surface, cameras, data, w
        self.eyes = (_Eye(cameras[0]), _Eye(cameras[1]))
        self.outline: list[NDArray[np.int64]] = []  # per eye: the skin vertex nearest each contour point
        self.image_count = self.silhouette_count = 0
        self.features = [d if d is not None and len(d[0]) else None for d in (data.features or (None, None))]
        self.vertex_index = np.zeros(0, dtype=np.int64)  # the skin vertices `batch` poses: samples, outlines, features
        self.rows: list[NDArray[np.int64]] = []  # per eye: the rows of `vertex_index` it projects

    def _assign(self, x: Array) -> None:
        """Per eye and contour point, the skin vertex that reaches furthest out along the contour's
        normal among those projecting within `BAND_PX` of the normal's line (the nearest vertex when
        none is within `REACH_PX`)."""
        points = self.s.dense_points(x, self.d.reference, self.d.held_rad)
        self.outline = []
        for eye, view in zip(self.eyes, self.d.views, strict=True):
            uv = eye.project(points)
            # a tree built at every evaluation: unbalanced, it builds in half the time and finds the same
            tree = cKDTree(uv, balanced_tree=False, compact_nodes=False)
            # every (contour point, vertex within REACH_PX) pair at once
            near = tree.query_ball_point(view.contour, REACH_PX, return_sorted=False)
            counts = np.fromiter((len(n) for n in near), dtype=np.int64, count=len(near))
            chosen = np.full(len(near), -1, dtype=np.int64)
            if counts.sum():
                vertex = np.fromiter(itertools.chain.from_iterable(near), dtype=np.int64, count=int(counts.sum()))
                point = np.repeat(np.arange(len(near)), counts)
                offset = uv[vertex] - view.contour[point]
                normal = view.contour_normals[point]
                across = np.abs(offset[:, 0] * normal[:, 1] - offset[:, 1] * normal[:, 0])
                reach = np.where(across < BAND_PX, np.sum(offset * normal, axis=1), -np.inf)
                # per contour point (its pairs are contiguous) the vertex reaching furthest, of equals the lowest
                has = np.flatnonzero(counts)
                starts = np.cumsum(counts)[has] - counts[has]
                furthest = np.maximum.reduceat(reach, starts)
                best = np.where(reach == np.repeat(furthest, counts[has]), vertex, len(uv))
                found = np.isfinite(furthest)
                chosen[has[found]] = np.minimum.reduceat(best, starts)[found]
            rest = np.flatnonzero(chosen < 0)
            if len(rest):
                chosen[rest] = tree.query(view.contour[rest])[1]
            self.outline.append(chosen)
        self._gather()

    def _gather(self) -> None:
        """One index of every skin vertex `batch` poses, so that they are skinned once per batch and
        projected once per eye: the samples, then per eye its outline and its features' vertices."""
        parts, self.rows, start = [self.s.sample_index], [], len(self.s.sample_index)
        for outline, found in zip(self.outline, self.features, strict=True):
            own = [outline] + ([] if found is None else [found[0]])
            count = sum(len(p) for p in own)
            self.rows.append(np.concatenate([np.arange(len(self.s.sample_index)), np.arange(start, start + count)]))
            parts += own
            start += count
        self.vertex_index = np.concatenate(parts)

    def batch(self, xs: Array) -> Array:
        d, w = self.d, self.w
        posed = self.s.pose(xs, d.reference, d.held_rad)
        xyz = posed.vertices(self.vertex_index)  # (P, K, 3)
        samples = len(self.s.sample_index)
        silhouettes: list[Array] = []
        features: list[Array] = []
        for e, (eye, view) in enumerate(zip(self.eyes, d.views, strict=True)):
            uv = eye.project(xyz[:, self.rows[e]])
            outline = samples + len(self.outline[e])
            silhouettes.append(sample(view.outside_px, uv[:, :samples]) / w.silhouette_px)
            gap = uv[:, samples:outline] - view.contour[None]  # (P, M, 2)
            silhouettes.append(np.sum(gap * view.contour_normals[None], axis=2) / w.silhouette_px)
            found = self.features[e]
            if found is not None:
                features.append(((uv[:, outline:] - found[1][None]) / w.feature_px).reshape(len(xs), -1))
        parts = silhouettes + features
        self.silhouette_count = sum(p.shape[1] for p in silhouettes)
        if d.anchors:
            tips = posed.tips()
            for a in d.anchors:
                sd = w.propagated_px if a.propagated else w.anchor_px
                parts.append((self.eyes[a.eye].project(tips[:, a.tip]) - np.asarray(a.uv)[None]) / sd)
        self.image_count = sum(p.shape[1] for p in parts)
        step = xs - d.prediction[None]
        parts += [step[:, :3] / w.prior_rotation_rad, step[:, 3:6] / w.prior_position_m, step[:, 6:] / w.prior_dof_rad,
                  (xs[:, 6:] - d.rest[None]) / w.rest_dof_rad]  # fmt: skip
        dofs, coupled = xs[:, 6:], self.s.coupled
        parts.append((dofs[:, coupled[:, 1]] - DIP_PER_PIP * dofs[:, coupled[:, 0]]) / w.coupling_rad)
        if d.root_anchor is not None:
            _, roots = self.s.unpack(xs, d.reference, d.held_rad)
            rot = np.einsum("ij,pkj->pik", d.root_anchor.rotation, roots[:, :3, :3])  # anchor @ root^T
            angle = 0.5 * np.stack(
                [rot[:, 2, 1] - rot[:, 1, 2], rot[:, 0, 2] - rot[:, 2, 0], rot[:, 1, 0] - rot[:, 0, 1]], 1
            )
            loose = 1.0 if d.root_anchor_keyed else w.between_keys
            parts += [
                angle / (loose * w.root_anchor_rad),
                (roots[:, :3, 3] - d.root_anchor.position_m) / (loose * w.root_anchor_m),
            ]
        return np.concatenate(parts, axis=1)

    def fun(self, x: Array) -> Array:
        self._assign(x)
        return np.asarray(self.batch(x[None])[0], dtype=np.float64)

    def jac(self, x: Array) -> Array:
        """Forward differences of every parameter, the outline held as `fun` last assigned it."""
        steps = np.concatenate([STEPS, np.full(len(x) - 6, DOF_STEP_RAD)])
        h = np.where(x + steps > self.s.upper, -steps, steps)
        xs = np.repeat(x[None], len(x) + 1, axis=0)
        xs[1:] += np.diag(h)
        r = self.batch(xs)
        return np.asarray(((r[1:] - r[0]) / h[:, None]).T, dtype=np.float64)


def fit_frame(surface: HandSurface, cameras: tuple[Camera, Camera], data: FrameInput,
              weights: FitWeights | None = None, *, max_evaluations: int = 12) -> FrameFit:  # fmt: skip
    """Fit one frame from its prediction (see the module docstring); TrackingError if it diverges."""
    w = weights or FitWeights()
    res = _Residuals(surface, cameras, data, w)
    start = np.clip(data.prediction, surface.lower + 1e-9, surface.upper - 1e-9)
    out = least_squares(res.fun, start, jac=res.jac, bounds=(surface.lower, surface.upper), method="trf",
                        loss="soft_l1", f_scale=w.loss_scale, max_nfev=max_evaluations, x_scale="jac", tr_solver="lsmr")  # fmt: skip
    dofs, roots = surface.unpack(out.x[None], data.reference, data.held_rad)
    tips = surface.pose(np.stack([out.x, data.prediction]), data.reference, data.held_rad).tips()
    moved = tips[0] - tips[1]
    if not np.all(np.isfinite(out.fun)) or float(np.abs(moved).max()) > DIVERGED_M:
        raise TrackingError(
            f"frame {data.frame}: the fit diverged (a tip moved {1e3 * float(np.abs(moved).max()):.0f} mm from the "
            f"frame before; at most {1e3 * DIVERGED_M:.0f} mm): mark the tips at this frame and track again"
        )
    r = out.fun[: res.silhouette_count]  # the residuals at out.x (the outline assigned there)
    image_rms = float(np.sqrt(np.mean(np.square(r)))) * w.silhouette_px
    return FrameFit(frame=data.frame, dofs_rad=dofs[0], world_from_model=roots[0], residual_px=image_rms,
                    unsure=image_rms > w.unsure_px, evaluations=int(out.nfev))  # fmt: skip
