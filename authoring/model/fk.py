"""Forward kinematics of a Model, vectorised over poses, with the analytic tip Jacobian.

Shapes: `dofs_rad` is `(D,)` or `(P, D)` radians in the model's DOF order; `world_from_model` is
`(4, 4)` or `(P, 4, 4)` (None: identity). Results always carry the pose axis `P`:
`world(...) -> (P, N, 4, 4)` world_from_node, `tips(...) -> (P, T, 3)` metres,
`tips_and_jacobian(...) -> ((P, T, 3), (P, T, 3, D))` with `J[p, t, :, j] = d tip_t / d dof_j`.

The work is one batched matrix product per DOF slot (first, second, third DOF of a node) and one per
tree depth, so a 25-DOF hand costs about a dozen numpy calls whatever the number of poses.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import ModelError
from authoring.model.model import Model

__all__ = ["Kinematics"]

Array = NDArray[np.float64]
NodeSet = Literal["all", "tips"]


class Kinematics:
    """Compiled forward kinematics; `nodes="tips"` keeps only the nodes that move the tips (for IK).

    Internally every DOF becomes its own link of an expanded tree (a node with two DOFs is two links:
    the rest transform then the first rotation, then the second rotation), so one batched product per
    depth computes every frame, and a DOF's world axis is simply its link's world rotation times its axis.
    """

    def __init__(self, model: Model, *, nodes: NodeSet = "all") -> None:
        if nodes not in ("all", "tips"):
            raise ModelError(f"kinematics nodes={nodes!r}: expected 'all' or 'tips'")
        graph, table = model.graph, model.dofs
        self.model = model
        if nodes == "all":
            keep = list(range(len(graph.nodes)))
        else:
            wanted = {a for tip in model.tips for a in graph.ancestors(tip)}
            keep = [i for i, n in enumerate(graph.nodes) if n.name in wanted]
        self.node_names: tuple[str, ...] = tuple(graph.nodes[i].name for i in keep)
        self.n_dofs = len(table)
        dofs_of: dict[str, list[int]] = {}
        for j, d in enumerate(table.dofs):
            dofs_of.setdefault(d.node, []).append(j)
        rest_all = graph.rest_transforms()
        link_parent: list[int] = []
        link_rest: list[NDArray[np.float64]] = []
        link_dof: list[int] = []
        last_link: dict[str, int] = {}  # graph node -> its final link (the node's frame)
        for i in keep:
            node = graph.nodes[i]
            parent = -1 if node.parent is None else last_link[node.parent]
            chain = dofs_of.get(node.name, []) or [-1]
            for k, j in enumerate(chain):
                link_parent.append(parent)
                link_rest.append(rest_all[i] if k == 0 else np.eye(4))
                link_dof.append(j)
                parent = len(link_parent) - 1
            last_link[node.name] = parent
        # Renumber the links by depth so that each depth is a contiguous slice (views, no scatter).
        depth0 = np.zeros(len(link_parent), dtype=np.int64)
        for k, p in enumerate(link_parent):
            depth0[k] = 0 if p < 0 else depth0[p] + 1
        order = np.argsort(depth0, kind="stable")
        new_of = np.empty_like(order)
        new_of[order] = np.arange(len(order))
        parents = np.array([-1 if link_parent[k] < 0 else new_of[link_parent[k]] for k in order], dtype=np.int64)
        link_dof = [link_dof[k] for k in order]
        self._rest = np.stack([link_rest[k] for k in order])
        last_link = {name: int(new_of[k]) for name, k in last_link.items()}
        self._node_links = np.array([last_link[n] for n in self.node_names], dtype=np.int64)
        depth = depth0[order]
        self._levels: list[slice] = []
        self._level_parents: list[slice | NDArray[np.int64]] = []
        for level in range(int(depth.max()) + 1):
            idx = np.flatnonzero(depth == level)
            self._levels.append(slice(int(idx[0]), int(idx[-1]) + 1))
            par = parents[idx]
            contiguous = level > 0 and np.array_equal(par, np.arange(par[0], par[0] + len(par)))
            self._level_parents.append(slice(int(par[0]), int(par[0]) + len(par)) if contiguous else par)
        dof_links = np.array([k for k, j in enumerate(link_dof) if j >= 0], dtype=np.int64)
        self._dof_links = dof_links
        self._link_dofs = np.array([link_dof[k] for k in dof_links], dtype=np.int64)  # DOF index of each DOF link
        axes = np.array([table.dofs[j].axis for j in self._link_dofs], dtype=np.float64).reshape(-1, 3)
        self._axes = axes
        # Rodrigues R = I + sin(q) K + (1 - cos(q)) K^2 with K the axis' cross-product matrix.
        k_mat = np.zeros((len(axes), 3, 3))
        k_mat[:, 0, 1], k_mat[:, 0, 2], k_mat[:, 1, 2] = -axes[:, 2], axes[:, 1], -axes[:, 0]
        k_mat -= np.swapaxes(k_mat, 1, 2)
        # The rest rotation folded in: local = rest R(q) = rest + sin(q) rest K + (1 - cos(q)) rest K^2.
        self._rest_rot = self._rest[dof_links, :3, :3]
        self._rk1 = self._rest_rot @ k_mat
        self._rk2 = self._rest_rot @ (k_mat @ k_mat)

        self.tip_names: tuple[str, ...] = model.tips
        self._tip_links = np.array([last_link[t] for t in model.tips], dtype=np.int64)
        # mask[t, l]: DOF link l lies on the path from the root to tip t.
        link_anc = []
        for t in self._tip_links:
            path, k = set(), int(t)
            while k >= 0:
                path.add(k)
                k = int(parents[k])
            link_anc.append(path)
        mask = np.array([[int(link) in path for link in dof_links] for path in link_anc], dtype=np.float64)
        self._mask = mask.reshape(len(model.tips), len(dof_links))
        # upstream[i, j]: DOF i's link is DOF j's link or one of its ancestors (so q_i moves q_j's axis).
        upstream = np.zeros((self.n_dofs, self.n_dofs))
        for lj, j in zip(dof_links, self._link_dofs, strict=True):
            k = int(lj)
            while k >= 0:
                if link_dof[k] >= 0:
                    upstream[link_dof[k], j] = 1.0
                k = int(parents[k])
        self._upstream = upstream
        self._eye = np.eye(self.n_dofs)
        # When every DOF has a link (the usual case), one gather puts the link columns in DOF order.
        self._column_of_dof: NDArray[np.int64] | None = None
        if np.array_equal(np.sort(self._link_dofs), np.arange(self.n_dofs)):
            self._column_of_dof = np.argsort(self._link_dofs)

    def _prepare(self, dofs_rad: ArrayLike, world_from_model: ArrayLike | None) -> tuple[Array, Array]:
        q = np.asarray(dofs_rad, dtype=np.float64)
        q = q[None, :] if q.ndim == 1 else q
        if q.ndim != 2 or q.shape[1] != self.n_dofs:
            raise ModelError(
                f"forward kinematics: dofs shape {np.shape(dofs_rad)}: expected ({self.n_dofs},) or (P, {self.n_dofs})"
            )
        if world_from_model is None:
            return q, np.broadcast_to(np.eye(4), (q.shape[0], 4, 4))
        r = np.asarray(world_from_model, dtype=np.float64)
        shape = r.shape
        r = r[None] if r.ndim == 2 else r
        if r.ndim != 3 or r.shape[1:] != (4, 4) or r.shape[0] not in (1, q.shape[0]):
            raise ModelError(
                f"forward kinematics: world_from_model shape {shape}: expected (4, 4) or ({q.shape[0]}, 4, 4)"
            )
        return q, np.broadcast_to(r, (q.shape[0], 4, 4))

    def _links(self, q: Array, root: Array) -> Array:
        """`(P, L, 4, 4)` world frames of every link."""
        angles = q[:, self._link_dofs][..., None, None]
        local = np.repeat(self._rest[None], q.shape[0], axis=0)
        local[:, self._dof_links, :3, :3] = (
            self._rest_rot + np.sin(angles) * self._rk1 + (1.0 - np.cos(angles)) * self._rk2
        )
        world = np.empty_like(local)
        np.matmul(root[:, None], local[:, self._levels[0]], out=world[:, self._levels[0]])
        for lv, parents in zip(self._levels[1:], self._level_parents[1:], strict=True):
            np.matmul(world[:, parents], local[:, lv], out=world[:, lv])
        return world

    def world(self, dofs_rad: ArrayLike, world_from_model: ArrayLike | None = None) -> Array:
        """`(P, N, 4, 4)` world_from_node for the kept nodes (in `node_names` order)."""
        q, root = self._prepare(dofs_rad, world_from_model)
        return self._links(q, root)[:, self._node_links]

    def tips(self, dofs_rad: ArrayLike, world_from_model: ArrayLike | None = None) -> Array:
        """`(P, T, 3)` world positions of the tips (in `tip_names` order), metres."""
        q, root = self._prepare(dofs_rad, world_from_model)
        return self._links(q, root)[:, self._tip_links][..., :3, 3]

    def tips_and_jacobian(self, dofs_rad: ArrayLike, world_from_model: ArrayLike | None = None) -> tuple[Array, Array]:
        """Tip positions `(P, T, 3)` and their Jacobian `(P, T, 3, D)` in metres per radian."""
        tips, jac, _ = self.derivatives(dofs_rad, world_from_model)
        return tips, jac

    def weighted_hessian(self, jac: Array, axes_w: Array, weights: Array) -> Array:
        """`(P, D, D)`: sum over tips of `weights[p, t] . d^2 tip_t / dq_i dq_j`.

        For revolute joints with DOF i upstream of DOF j, `d^2 p / dq_i dq_j = a_i x (a_j x (p - o_j))
        = a_i x J_j`, so the weighted sum is `sum_t (w_t x a_i) . J_tj`; the rest follows by symmetry.
        `jac` and `axes_w` come from `derivatives`; `weights` is `(P, T, 3)`.
        """
        n_poses, n_tips = weights.shape[:2]
        w = weights[:, :, None, :]  # (P, T, 1, 3)
        a = axes_w[:, None, :, :]  # (P, 1, D, 3)
        wa = np.empty((n_poses, n_tips, 3, self.n_dofs))  # (w_t x a_i), component-major like the Jacobian
        wa[:, :, 0] = w[..., 1] * a[..., 2] - w[..., 2] * a[..., 1]
        wa[:, :, 1] = w[..., 2] * a[..., 0] - w[..., 0] * a[..., 2]
        wa[:, :, 2] = w[..., 0] * a[..., 1] - w[..., 1] * a[..., 0]
        flat = n_tips * 3
        m = (np.swapaxes(wa.reshape(n_poses, flat, -1), 1, 2) @ jac.reshape(n_poses, flat, -1)) * self._upstream
        return m + np.swapaxes(m, 1, 2) - m * self._eye

    def derivatives(self, dofs_rad: ArrayLike, world_from_model: ArrayLike | None = None) -> tuple[Array, Array, Array]:
        """Tips `(P, T, 3)`, Jacobian `(P, T, 3, D)` and world axes `(P, D, 3)` of every DOF."""
        q, root = self._prepare(dofs_rad, world_from_model)
        world = self._links(q, root)
        tips = world[:, self._tip_links][..., :3, 3]
        frames = world[:, self._dof_links]
        # R(q) leaves its own axis fixed, so the axis in the world is the link's rotation times it.
        axes_w = (frames[..., :3, :3] @ self._axes[None, :, :, None])[..., 0]  # (P, L, 3)
        axes_w /= np.sqrt(np.sum(axes_w * axes_w, axis=-1, keepdims=True))
        lever = (tips[:, :, None, :] - frames[:, None, :, :3, 3]) * self._mask[None, :, :, None]  # (P, T, L, 3)
        a = axes_w[:, None]
        cols = np.empty((q.shape[0], len(self.tip_names), 3, lever.shape[2]))
        cols[:, :, 0] = a[..., 1] * lever[..., 2] - a[..., 2] * lever[..., 1]
        cols[:, :, 1] = a[..., 2] * lever[..., 0] - a[..., 0] * lever[..., 2]
        cols[:, :, 2] = a[..., 0] * lever[..., 1] - a[..., 1] * lever[..., 0]
        if self._column_of_dof is not None:
            return tips, cols[..., self._column_of_dof], axes_w[:, self._column_of_dof]
        jac = np.zeros((q.shape[0], len(self.tip_names), 3, self.n_dofs))
        jac[..., self._link_dofs] = cols
        axes_all = np.zeros((q.shape[0], self.n_dofs, 3))
        axes_all[:, self._link_dofs] = axes_w
        return tips, jac, axes_all
