"""The edge-collapse steps in numpy / plain Python: the references that the
compiled kernels of o3dcage.inflate.decimate and o3dcage.coarse.collapse are checked against
(the same steps vectorised or looped in Python)."""
from __future__ import annotations

import numpy as np

from o3dcage.inflate.decimate import FaceTerms, star_volume, volume_gradient
from o3dcage.geometry.intersect import triangle_pairs_intersect
from o3dcage.geometry.vec3 import cross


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


def independent_collapses(
    order: np.ndarray, edges: np.ndarray, f: np.ndarray, table: np.ndarray, want: int
) -> list[int]:
    """Greedy set of cheapest collapses whose stars share no face, each passing
    the link condition (a and b share exactly the two opposite vertices).

    Stars are disjoint when no endpoint of one collapse lies in the closed
    one-ring of another's endpoints."""
    in_ring = np.zeros(len(table), dtype=bool)  # closed rings of the chosen collapses
    endpoint = np.zeros(len(table), dtype=bool)  # endpoints of the chosen collapses
    chosen: list[int] = []
    for e in order.tolist():  # edges of a cage: hundreds to a few thousand
        a, b = edges[e]
        if in_ring[a] or in_ring[b]:
            continue
        fa = table[a][table[a] >= 0]
        fb = table[b][table[b] >= 0]
        ring_a = set(f[fa].ravel().tolist()) - {a}
        ring_b = set(f[fb].ravel().tolist()) - {b}
        if len((ring_a & ring_b) - {a, b}) != 2 or len(ring_a | ring_b) < 5:
            continue
        ring = list(ring_a | ring_b | {a, b})
        if np.any(endpoint[ring]):
            continue
        in_ring[ring] = True
        endpoint[a] = endpoint[b] = True
        chosen.append(e)
        if len(chosen) >= want:
            break
    return chosen


def star_pairs(edges: np.ndarray, table: np.ndarray, alive: np.ndarray, new_index: np.ndarray) -> list[np.ndarray]:
    """Per collapse (a, b) of ``edges``: (new index, old index) rows of the
    distinct faces around a or b that stay ``alive``, ascending by old index."""
    changed = []
    for (a, b) in edges.tolist():
        star = np.unique(np.concatenate([table[a], table[b]]))
        star = star[star >= 0]
        star = star[alive[star]]
        changed.append(np.stack([new_index[star], star], axis=1))
    return changed


def clear_of_others(v: np.ndarray, f: np.ndarray, alive: np.ndarray, fans, i: int, t: int, eps: float) -> bool:
    """For a collapse of i into t that passed :func:`_shape_ok`: no fold onto a
    neighbour, no duplicate triangle and no crossing with any other triangle."""
    fan_i, fan_t = fans.sets[i], fans.sets[t]
    old = f[np.array(sorted(fan_i - fan_t), dtype=np.int64)]
    new = np.where(old == i, t, old)
    a, b, c = v[new[:, 0]], v[new[:, 1]], v[new[:, 2]]
    n_new = cross(b - a, c - a)
    area = np.linalg.norm(n_new, axis=1)
    # triangles that stay as they are; only those within the new fan's bounding box
    # can fold onto or cross it
    pts = v[new].reshape(-1, 3)
    lo, hi = pts.min(axis=0) - eps, pts.max(axis=0) + eps
    near_box = alive & np.all((fans.lo <= hi) & (fans.hi >= lo), axis=1)
    near_box[list(fan_i)] = False
    rest = f[np.flatnonzero(near_box)]
    unit = n_new / area[:, None]
    # folds: a new triangle and one sharing an edge with it face nearly opposite ways
    tris = np.concatenate([new, rest])
    n_all = cross(v[tris[:, 1]] - v[tris[:, 0]], v[tris[:, 2]] - v[tris[:, 0]])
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
    # box overlap first (each triangle's box once, not once per pair)
    corners = v[tris]  # (all, 3, 3); the new triangles come first
    lo_t = np.minimum(np.minimum(corners[:, 0], corners[:, 1]), corners[:, 2])
    hi_t = np.maximum(np.maximum(corners[:, 0], corners[:, 1]), corners[:, 2])
    near = np.all((lo_t[pa] <= hi_t[pb] + eps) & (lo_t[pb] <= hi_t[pa] + eps), axis=1)
    if not np.any(near):
        return True
    return not bool(triangle_pairs_intersect(corners[pa[near]], corners[pb[near]], eps).any())
