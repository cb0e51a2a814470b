"""Geometry of skeleton branches: arc length, points, tangents, projections.

A :class:`BranchPath` is one path of :meth:`Skeleton.branches` (node indices
from a leaf / branch node to the next, or a closed cycle) with its polyline
measured by arc length ``s``.  Shared by :mod:`o3dcage.sections.cut` (where to put
cutting planes) and :mod:`o3dcage.coarse.build` (which sections follow which along a
branch).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.records import Skeleton


@dataclass(frozen=True, slots=True)
class BranchPath:
    """One skeleton branch as a polyline.

    nodes: (k,) int64 skeleton node indices in path order;
    points: (k, 3) float64 node positions; radii: (k,) float64 node radii;
    arc: (k,) float64 cumulative arc length (arc[0] = 0);
    closed: the path starts and ends at the same node.
    """

    index: int
    nodes: np.ndarray
    points: np.ndarray
    radii: np.ndarray
    arc: np.ndarray
    closed: bool

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    @property
    def start(self) -> int:
        return int(self.nodes[0])

    @property
    def end(self) -> int:
        return int(self.nodes[-1])

    def _clip(self, s: np.ndarray) -> np.ndarray:
        if self.closed and self.length > 0:
            return np.mod(s, self.length)
        return np.clip(s, 0.0, self.length)

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        """(..., 3) points at arc positions ``s`` (...,) (clipped, or wrapped when closed)."""
        s = self._clip(np.asarray(s, dtype=np.float64))
        return np.stack([np.interp(s, self.arc, self.points[:, d]) for d in range(3)], axis=-1)

    def radius_at(self, s: np.ndarray | float) -> np.ndarray:
        """(...,) radii interpolated at arc positions ``s``."""
        return np.interp(self._clip(np.asarray(s, dtype=np.float64)), self.arc, self.radii)

    def tangent_at(self, s: float, window: float) -> np.ndarray:
        """(3,) unit direction of increasing arc at ``s``, averaged over ``±window``."""
        window = max(float(window), 1e-9)
        if self.closed:
            lo, hi = s - window, s + window
        else:
            lo, hi = max(s - window, 0.0), min(s + window, self.length)
        t = self.point_at(hi) - self.point_at(lo)
        n = float(np.linalg.norm(t))
        if n > 1e-12:
            return t / n
        # degenerate window: use the chord of the whole path, then any axis
        chord = self.points[-1] - self.points[0]
        if np.linalg.norm(chord) > 1e-12:
            return chord / np.linalg.norm(chord)
        seg = np.diff(self.points, axis=0)
        lens = np.linalg.norm(seg, axis=1)
        if len(lens) and lens.max() > 0:
            return seg[int(np.argmax(lens))] / lens.max()
        return np.array([1.0, 0.0, 0.0])

    def project(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest polyline point of each query.

        x: (q, 3) float64. Returns ((q,) float64 arc position, (q,) float64 distance).
        """
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if len(self.points) < 2:
            return np.zeros(len(x)), np.linalg.norm(x - self.points[0], axis=1)
        a, b = self.points[:-1], self.points[1:]
        t, dist = segment_projection(x, a, b)  # (q, e)
        best = np.argmin(dist, axis=1)
        rows = np.arange(len(x))
        seglen = np.diff(self.arc)
        s = self.arc[:-1][best] + t[rows, best] * seglen[best]
        return s, dist[rows, best]

    def nearest_node(self, s: float, degree: np.ndarray | None = None) -> int:
        """Skeleton node of this path closest in arc length to ``s`` (first on ties).

        With ``degree`` (q,) (node degrees of the skeleton), nodes of degree
        >= 3 (branch nodes, shared with other branches) are avoided when the
        path has any other node, so the node names this branch alone.
        """
        dist = np.abs(self.arc - s)
        if degree is not None:
            shared = np.asarray(degree)[self.nodes] >= 3
            if not shared.all():
                dist = np.where(shared, np.inf, dist)
        return int(self.nodes[int(np.argmin(dist))])


def segment_projection(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project points on segments.

    x: (q, 3); a, b: (e, 3) segment ends.  Returns ((q, e) parameter t in [0, 1],
    (q, e) distance from x to the nearest point of each segment).
    """
    ab = b - a  # (e, 3)
    denom = np.einsum("ed,ed->e", ab, ab)
    ax = x[:, None, :] - a[None, :, :]  # (q, e, 3)
    t = np.einsum("qed,ed->qe", ax, ab) / np.where(denom > 0, denom, 1.0)
    t = np.clip(np.where(denom > 0, t, 0.0), 0.0, 1.0)
    near = a[None] + t[..., None] * ab[None]
    return t, np.linalg.norm(x[:, None, :] - near, axis=2)


def branch_paths(skeleton: Skeleton) -> list[BranchPath]:
    """All branches of ``skeleton`` as :class:`BranchPath`, in :meth:`Skeleton.branches` order."""
    out = []
    for i, path in enumerate(skeleton.branches()):
        nodes = np.asarray(path, dtype=np.int64)
        pts = skeleton.nodes[nodes]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        out.append(
            BranchPath(
                index=i,
                nodes=nodes,
                points=np.array(pts),
                radii=np.array(skeleton.radii[nodes]),
                arc=arc,
                closed=bool(len(nodes) > 2 and nodes[0] == nodes[-1]),
            )
        )
    return out


def locate(
    paths: list[BranchPath], node_branches: list[list[int]], node: int, point: np.ndarray
) -> tuple[int, float, float]:
    """Which branch a point near skeleton node ``node`` lies on.

    Among the branches through ``node`` (``node_branches[node]``), the one whose
    polyline is nearest to ``point`` (3,); ties go to the smaller branch index.
    Returns (branch index, arc position, distance); (-1, 0, inf) when ``node``
    is on no branch (an isolated node).
    """
    best = (-1, 0.0, float("inf"))
    for b in node_branches[node]:
        s, d = paths[b].project(point[None])
        if d[0] < best[2] - 1e-12:
            best = (b, float(s[0]), float(d[0]))
    return best


def node_branch_index(paths: list[BranchPath], n_nodes: int) -> list[list[int]]:
    """For each skeleton node, the sorted indices of the branches passing through it."""
    out: list[list[int]] = [[] for _ in range(n_nodes)]
    for p in paths:
        for n in np.unique(p.nodes).tolist():
            out[n].append(p.index)
    return out
