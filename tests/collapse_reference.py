"""The edge-collapse candidates vectorised over edges in numpy: the reference
that o3dcage.decimate's compiled candidate kernel is checked against (the
form the project used before the kernel)."""
from __future__ import annotations

import numpy as np

from o3dcage.decimate import FaceTerms, star_volume, volume_gradient


def candidates(
    v: np.ndarray, f: np.ndarray, edges: np.ndarray, table: np.ndarray, normals: np.ndarray, clearance: float,
    terms: FaceTerms | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Position (e, 3) and added volume (e,) of every edge collapse (inf = none);
    ``terms``: the faces' :class:`FaceTerms` (computed here when None)."""
    if terms is None:
        terms = FaceTerms(v, f, normals)
    a, b = edges[:, 0], edges[:, 1]
    star = np.concatenate([table[a], table[b]], axis=1)  # (e, 2K) face ids, -1 pad
    valid = star >= 0
    sid = np.where(valid, star, 0)
    n = normals[sid]  # (e, S, 3)
    d = terms.offset[sid] + clearance
    u = np.where(valid[..., None], n, 0.0).sum(axis=1)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    # the volume the collapse adds is linear in v: c . v + const over the new faces
    # (every star face except the two on the edge, with a / b replaced by v)
    c = volume_gradient(v, f, edges, sid, valid, terms.corner_cross)  # (e, 3)
    # starting points: the midpoint and the least-squares point of the star's planes
    # (a quadric-error position); each is pushed along the star's mean normal and along
    # the two vertex normals until it clears every plane
    w = np.where(valid, 1.0, 0.0)
    gram = np.einsum("es,esi,esj->eij", w, n, n) + 1e-9 * np.eye(3)
    rhs = np.einsum("es,esi,es->ei", w, n, d)
    lsq = np.linalg.solve(gram, rhs[..., None])[..., 0]
    mid = 0.5 * (v[a] + v[b])
    length = np.linalg.norm(v[a] - v[b], axis=1)
    far = np.linalg.norm(lsq - mid, axis=1) > 4.0 * length
    lsq[far] = mid[far]
    starts = [mid, lsq]
    ua = np.where(valid[:, : table.shape[1], None], n[:, : table.shape[1]], 0.0).sum(axis=1)
    ub = np.where(valid[:, table.shape[1] :, None], n[:, table.shape[1] :], 0.0).sum(axis=1)
    dirs = [u] + [x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-300) for x in (ua, ub)]
    best = np.full((len(edges), 3), np.nan)
    cost = np.full(len(edges), np.inf)
    slacks = [d - np.einsum("esd,ed->es", n, x0) for x0 in starts]  # > 0: violated by that much
    for uu in dirs:
        nu = np.einsum("esd,ed->es", n, uu)  # (e, S)
        for x0, slack in zip(starts, slacks):
            viol = valid & (slack > 0)
            blocked = np.any(viol & (nu <= 1e-6), axis=1)
            need = np.where(viol & (nu > 1e-6), slack / np.where(nu > 1e-6, nu, 1.0), 0.0)
            t = need.max(axis=1)
            x = x0 + t[:, None] * uu
            ok = ~blocked & np.all(~valid | (np.einsum("esd,ed->es", n, x) >= d - 1e-12), axis=1)
            vol = np.einsum("ed,ed->e", c, x)
            better = ok & (vol < cost)
            best[better], cost[better] = x[better], vol[better]
    # cost relative to the volume of the star before (its c . a + c . b parts are constant per edge,
    # so ordering by c . v alone is not comparable across edges): subtract the old star volume
    old = star_volume(v, f, sid, valid, terms.volume)
    return best, cost - old


def collapse_candidates(
    v: np.ndarray, f: np.ndarray, edges: np.ndarray, table: np.ndarray, normals: np.ndarray, clearance: float
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_candidates` on groups of edges of similar endpoint degree, each
    with the incident table cut to its largest degree: a few high-degree
    vertices would otherwise pad every edge's star to twice the maximum."""
    degree = (table >= 0).sum(axis=1)
    need = np.maximum(degree[edges[:, 0]], degree[edges[:, 1]])
    pos = np.empty((len(edges), 3))
    cost = np.empty(len(edges))
    limits = sorted({min(k, table.shape[1]) for k in (6, 8, 12)} | {table.shape[1]})
    terms = FaceTerms(v, f, normals)
    lower = 0
    for k in limits:
        ids = np.flatnonzero((need > lower) & (need <= k))
        lower = k
        if len(ids):
            pos[ids], cost[ids] = _candidates(v, f, edges[ids], table[:, :k], normals, clearance, terms)
    return pos, cost


