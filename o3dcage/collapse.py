"""Removing the vertices a boolean union adds, keeping the protected ones.

The union of overlapping parts of the coarse cage creates vertices along the
intersection curves; the cage is meant to have the section-quad corners as
its vertices.  :func:`collapse_unprotected` removes unprotected vertices by
half-edge collapse (the vertex moves onto a neighbour), cheapest first, where
the cost is the distance from the removed vertex to the new surface around it.
A collapse is applied only if it keeps the mesh a closed 2-manifold of the
same genus (link condition), flips no triangle (normal turned by more than
about 78 degrees), creates no degenerate triangle, no fold onto a neighbour
and no triangle crossing another one.

Candidates sit in a priority queue; after a collapse only the vertices around
it are re-evaluated.  The cage has a few hundred triangles; every geometric
test is vectorised over them.
"""
from __future__ import annotations

import heapq

import numpy as np

from .intersect import triangle_pairs_intersect
from .tridist import point_triangle_distance


def collapse_unprotected(
    vertices: np.ndarray, faces: np.ndarray, protected: np.ndarray, max_cost: float = np.inf
) -> tuple[np.ndarray, np.ndarray]:
    """Half-edge-collapse every unprotected vertex that can go (module docstring).

    vertices: (n, 3) float64; faces: (m, 3) int, a closed oriented 2-manifold;
    protected: (n,) bool.  ``max_cost`` bounds how far (unit space) the surface
    may move at a collapse.  Returns (vertices, faces) with unused vertices
    dropped; deterministic (ties by vertex index).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).copy()
    prot = np.asarray(protected, dtype=bool)
    alive = np.ones(len(f), dtype=bool)
    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) if len(v) else 1.0
    eps = 1e-9 * scale
    version = np.zeros(len(v), dtype=np.int64)
    heap: list[tuple[float, int, int, tuple[tuple[float, int], ...]]] = []

    def push(i: int) -> None:
        """Queue vertex i with its collapse targets, cheapest first."""
        fan = f[alive & (f == i).any(axis=1)]
        ring = np.unique(fan)
        targets = ring[ring != i]
        tri, owner = [], []
        for k, t in enumerate(targets.tolist()):
            keep = ~(fan == t).any(axis=1)
            tri.append(np.where(fan[keep] == i, t, fan[keep]))
            owner.append(np.full(int(keep.sum()), k))
        if not tri:
            return
        d = point_triangle_distance(v[i][None], v[np.concatenate(tri)])[0]
        cost = np.full(len(targets), np.inf)
        np.minimum.at(cost, np.concatenate(owner), d)
        order = [(float(cost[k]), int(targets[k])) for k in np.argsort(cost, kind="stable") if cost[k] <= max_cost]
        if order:
            heapq.heappush(heap, (order[0][0], i, int(version[i]), tuple(order)))

    for i in np.unique(f).tolist():
        if not prot[i]:
            push(i)
    while heap:
        _, i, ver, order = heapq.heappop(heap)
        if ver != version[i]:
            continue  # stale: the neighbourhood changed since it was queued
        target = next((t for _, t in order if _valid_collapse(v, f, alive, i, t, eps)), None)
        if target is None:
            continue  # stays until a neighbour's collapse re-queues it
        around = np.flatnonzero(alive & (f == i).any(axis=1))
        ring = np.unique(f[around])
        both = around[(f[around] == target).any(axis=1)]
        alive[both] = False
        moved = around[~(f[around] == target).any(axis=1)]
        f[moved] = np.where(f[moved] == i, target, f[moved])
        for k in ring.tolist():
            version[k] += 1
        for k in ring.tolist():
            if k != i and not prot[k]:
                push(k)
    f = f[alive]
    used = np.unique(f)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return v[used], remap[f]


def _valid_collapse(v: np.ndarray, f: np.ndarray, alive: np.ndarray, i: int, t: int, eps: float) -> bool:
    """Link condition, no flip, no degenerate triangle, no fold, no crossing."""
    has_i = alive & (f == i).any(axis=1)
    has_t = alive & (f == t).any(axis=1)
    ring_i = np.setdiff1d(np.unique(f[has_i]), [i])
    ring_t = np.setdiff1d(np.unique(f[has_t]), [t])
    if t not in ring_i or len(np.setdiff1d(np.intersect1d(ring_i, ring_t), [])) != 2:
        return False
    moved_mask = has_i & ~has_t
    old = f[moved_mask]
    if len(old) == 0:
        return False
    new = np.where(old == i, t, old)
    a, b, c = v[new[:, 0]], v[new[:, 1]], v[new[:, 2]]
    n_new = np.cross(b - a, c - a)
    area = np.linalg.norm(n_new, axis=1)
    if np.any(area <= 1e3 * eps * eps):
        return False
    oa, ob, oc = v[old[:, 0]], v[old[:, 1]], v[old[:, 2]]
    n_old = np.cross(ob - oa, oc - oa)
    cos = np.einsum("kd,kd->k", n_new, n_old) / (area * np.maximum(np.linalg.norm(n_old, axis=1), 1e-300))
    if np.any(cos <= 0.2):
        return False
    rest = f[alive & ~has_i]  # triangles that stay as they are
    # only those within the new fan's bounding box can fold onto or cross it
    pts = v[new].reshape(-1, 3)
    lo, hi = pts.min(axis=0) - eps, pts.max(axis=0) + eps
    rv = v[rest]
    rest = rest[np.all((rv.min(axis=1) <= hi) & (rv.max(axis=1) >= lo), axis=1)]
    unit = n_new / area[:, None]
    # folds: a new triangle and one sharing an edge with it face nearly opposite ways
    tris = np.concatenate([new, rest])
    n_all = np.cross(v[tris[:, 1]] - v[tris[:, 0]], v[tris[:, 2]] - v[tris[:, 0]])
    n_all /= np.maximum(np.linalg.norm(n_all, axis=1), 1e-300)[:, None]
    shared = (tris[None, :, :, None] == new[:, None, None, :]).any(axis=3).sum(axis=2)  # (k, all)
    shared[np.arange(len(new)), np.arange(len(new))] = 0
    edge_nb = shared == 2
    if np.any(edge_nb & ((unit @ n_all.T) < -0.9)):
        return False
    # duplicate triangles (same three vertices) would be non-manifold
    if np.any(shared == 3):
        return False
    # crossings with triangles that share at most a vertex with the new one
    far = shared <= 1
    far[:, : len(new)] = False
    pa, pb = np.nonzero(far)
    if len(pa) == 0:
        return True
    ta, tb = v[new[pa]], v[tris[pb]]
    near = np.all((ta.min(axis=1) <= tb.max(axis=1) + eps) & (tb.min(axis=1) <= ta.max(axis=1) + eps), axis=1)
    if not np.any(near):
        return True
    return not bool(triangle_pairs_intersect(ta[near], tb[near], eps).any())
