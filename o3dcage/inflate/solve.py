"""The constrained vertex solve of cage inflation (the paper's Eq. 5).

Every cage vertex i should move to

    x_i = argmin ‖x − v_i‖² + λ Σ_{f∋i} ‖n_f − n_f^orig‖²   s.t.  n_t·x = d_t  ∀ t ∋ i,

i.e. onto the anchor planes ``n_t·x = d_t`` of all its incident faces t while
the faces keep their orientation.  A vertex of degree k has k planes; with
k > 3 (the usual case: 5–7 on a triangulated cage) the equalities have no
common solution.  Our treatment, for all vertices at once:

1. **Sparse least squares** (:func:`solve_planes`).  One global linear system
   over the 3c unknowns with three row blocks —
   proximity ``x_i − v_i`` (weight 1), soft plane rows ``n_t·x_i − d_t``
   (weight ``plane_weight``, one per face corner) and the linearised normal
   term: a face keeps its normal n_t exactly when its edges stay orthogonal to
   it, so every face edge (i, j) contributes ``√λ (x_j − x_i)·n_t / |e_ij|``
   (the sine of the edge's tilt, ≈ the normal change).  Normal equations,
   scipy.sparse, one sparse LU solve.  For a vertex with ≤ 3 independent
   planes and a large ``plane_weight`` this converges to the exact KKT point;
   for over-constrained vertices it is the least-squares compromise.
2. **One-sided feasibility** (:func:`project_feasible`).  The compromise may
   sit inside some of its planes, so each vertex is then moved to the nearest
   point of ``{x : n_t·x ≥ d_t ∀ t ∋ i}`` — solved exactly by enumerating the
   active sets of at most three planes (vectorised over vertices).  After it,
   all three corners of every face t satisfy ``n_t·x ≥ d_t``, hence the whole
   face does: the face lies on the outer side of its anchor plane.  That is
   the property the enclosure argument of :mod:`o3dcage.inflate.driver` rests on;
   equality (the paper's hard constraint) holds wherever it is feasible.
"""
from __future__ import annotations

from itertools import combinations

import numpy as np
from scipy.sparse import coo_matrix, identity, vstack
from scipy.sparse.linalg import spsolve

from o3dcage.geometry.normals import face_cross


def face_frames(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit normals (f, 3), centroids (f, 3) and areas (f,) of the faces.

    A face with (near) zero area gets the area-weighted normal of the faces
    around its corners, so every face has a usable direction.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tri = v[f]
    cprod = face_cross(v, f)
    double_area = np.linalg.norm(cprod, axis=1)
    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) or 1.0
    bad = double_area <= 1e-12 * scale * scale
    normals = cprod / np.maximum(double_area, 1e-300)[:, None]
    if np.any(bad):
        vertex_n = np.zeros_like(v)
        np.add.at(vertex_n, f.ravel(), np.repeat(cprod, 3, axis=0))
        repl = vertex_n[f[bad]].sum(axis=1)
        length = np.linalg.norm(repl, axis=1, keepdims=True)
        fallback = np.tile([0.0, 0.0, 1.0], (int(bad.sum()), 1))
        normals[bad] = np.where(length > 0, repl / np.maximum(length, 1e-300), fallback)
    return normals, tri.mean(axis=1), 0.5 * double_area


def solve_planes(
    vertices: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray,
    offsets: np.ndarray,
    lambda_normal: float,
    plane_weight: float,
    reference: np.ndarray | None = None,
) -> np.ndarray:
    """Least-squares Eq. 5 for every vertex at once.

    vertices: (c, 3) float64 — v_i, the positions the proximity term pulls to
    (``reference`` (c, 3) overrides them; edge lengths are measured on
    ``vertices``); faces: (f, 3) int; normals: (f, 3) unit n_t; offsets: (f,)
    d_t of the anchor planes ``n_t·x = d_t``.  Returns (c, 3) float64.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    n = np.asarray(normals, dtype=np.float64)
    d = np.asarray(offsets, dtype=np.float64)
    ref = v if reference is None else np.asarray(reference, dtype=np.float64)
    c, m = len(v), len(f)
    size = 3 * c
    blocks, rhs = [], []

    # proximity: x_i - v_i
    blocks.append(identity(size, format="csr"))
    rhs.append(ref.ravel())

    # soft planes: sqrt(w) n_t . x_i = sqrt(w) d_t, one row per face corner
    # (a face whose offset is not finite has no plane)
    sw = np.sqrt(plane_weight)
    active = np.repeat(np.isfinite(d), 3)
    corner_v = f.ravel()[active]
    corner_n = np.repeat(n, 3, axis=0)[active]
    k = len(corner_v)
    rows = np.repeat(np.arange(k), 3)
    cols = (3 * corner_v[:, None] + np.arange(3)[None, :]).ravel()
    vals = (sw * corner_n).ravel()
    blocks.append(coo_matrix((vals, (rows, cols)), shape=(k, size)).tocsr())
    rhs.append(sw * np.repeat(d, 3)[active])

    # normal term: sqrt(lambda) (x_j - x_i) . n_t / |e|, one row per face edge
    if lambda_normal > 0:
        ei = f.ravel()
        ej = np.roll(f, -1, axis=1).ravel()
        length = np.linalg.norm(v[ej] - v[ei], axis=1)
        scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) or 1.0
        wgt = np.sqrt(lambda_normal) / np.maximum(length, 1e-9 * scale)
        en = np.repeat(n, 3, axis=0) * wgt[:, None]  # (3m, 3)
        r = np.repeat(np.arange(3 * m), 6)
        cj = 3 * ej[:, None] + np.arange(3)[None, :]
        ci = 3 * ei[:, None] + np.arange(3)[None, :]
        cc = np.concatenate([cj, ci], axis=1).ravel()
        vv = np.concatenate([en, -en], axis=1).ravel()
        blocks.append(coo_matrix((vv, (r, cc)), shape=(3 * m, size)).tocsr())
        rhs.append(np.zeros(3 * m))

    a = vstack(blocks, format="csr")
    b = np.concatenate(rhs)
    x = spsolve((a.T @ a).tocsc(), a.T @ b)
    return np.asarray(x, dtype=np.float64).reshape(c, 3)


def incident_table(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(c, K) int64 incident face ids per vertex, padded with -1 (K = max degree)."""
    f = np.asarray(faces, dtype=np.int64)
    corner_v = f.ravel()
    corner_f = np.repeat(np.arange(len(f)), 3)
    order = np.argsort(corner_v, kind="stable")
    corner_v, corner_f = corner_v[order], corner_f[order]
    degree = np.bincount(corner_v, minlength=n_vertices)
    k = int(degree.max()) if len(degree) else 0
    start = np.concatenate([[0], np.cumsum(degree)[:-1]])
    slot = np.arange(len(corner_v)) - start[corner_v]
    table = np.full((n_vertices, max(k, 1)), -1, dtype=np.int64)
    table[corner_v, slot] = corner_f
    return table


def _dedupe_planes(a: np.ndarray, b: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Mark as invalid a plane parallel to an earlier one of the same vertex
    (normals within 1e-9); the earlier one takes the larger offset, so the pair's
    intersection of half-spaces is unchanged.  ``b`` is updated in place."""
    k = a.shape[1]
    keep = valid.copy()
    for i in range(k):  # K is small (max vertex degree)
        for j in range(i + 1, k):
            same = (
                keep[:, i]
                & keep[:, j]
                & (np.einsum("cd,cd->c", a[:, i], a[:, j]) > 1.0 - 1e-9)
            )
            if np.any(same):
                b[same, i] = np.maximum(b[same, i], b[same, j])
                keep[same, j] = False
    return keep


def project_feasible(
    points: np.ndarray,
    table: np.ndarray,
    normals: np.ndarray,
    offsets: np.ndarray,
    tol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Nearest point of ``{x : n_t·x ≥ d_t, t in table[i]}`` to every point.

    points: (c, 3) float64; table: (c, K) int64 face ids (-1 = none);
    normals: (f, 3) unit; offsets: (f,).  ``tol`` (length) is the feasibility
    tolerance.  Exact: the optimum's active set has at most three independent
    planes, so subsets of ≤ 3 incident planes are tried (vectorised) and the
    nearest feasible candidate kept — first among the most violated planes,
    then, for vertices that found no feasible point, among all.  Returns ((c, 3) points, (c,) largest
    remaining violation — 0 where feasible; > 0 only where the planes of a
    vertex have no common point, in which case the candidate with the smallest
    violation is returned).
    """
    x0 = np.asarray(points, dtype=np.float64)
    valid = table >= 0
    idx = np.where(valid, table, 0)
    valid &= np.isfinite(np.asarray(offsets)[idx])
    a = np.where(valid[..., None], np.asarray(normals)[idx], 0.0)  # (c, K, 3)
    b = np.where(valid, np.asarray(offsets)[idx], -np.inf)  # (c, K)
    valid = _dedupe_planes(a, b, valid)
    b = np.where(valid, b, -np.inf)
    a = np.where(valid[..., None], a, 0.0)
    # compact: feasible-already vertices need nothing
    slack = np.einsum("ckd,cd->ck", a, x0) - b
    viol0 = np.max(np.where(valid, -slack, -np.inf), axis=1)
    out = x0.copy()
    worst = np.zeros(len(x0))
    todo = np.flatnonzero(viol0 > tol)
    if len(todo) == 0:
        return out, worst
    # sort the planes of each vertex, most violated first (invalid last); trim K
    slack_t = np.where(valid[todo], slack[todo], np.inf)
    order = np.argsort(slack_t, axis=1, kind="stable")
    av = np.take_along_axis(a[todo], order[..., None], axis=1)
    bv = np.take_along_axis(b[todo], order, axis=1)
    vv = np.take_along_axis(valid[todo], order, axis=1)
    kmax = int(vv.sum(axis=1).max())
    av, bv, vv = av[:, :kmax], bv[:, :kmax], vv[:, :kmax]
    # active sets are first sought among the few most violated planes (checked
    # against all of them); vertices left without a feasible point get them all
    best = x0[todo].copy()
    viol = np.full(len(todo), np.inf)
    rest = np.arange(len(todo))
    for m in sorted({min(kmax, _FIRST_PLANES), kmax}):
        if len(rest) == 0:
            break
        subsets = [np.array(list(combinations(range(m), s)), dtype=np.int64) for s in (1, 2, 3) if s <= m]
        per_vertex = sum(len(c) for c in subsets) * kmax
        chunk = max(1, 2_000_000 // max(per_vertex, 1))
        for start in range(0, len(rest), chunk):
            sl = rest[start : start + chunk]
            best[sl], viol[sl] = _nearest_in_polyhedron(x0[todo[sl]], av[sl], bv[sl], vv[sl], subsets, tol)
        rest = rest[viol[rest] > 0]
    out[todo] = best
    worst[todo] = viol
    return out, worst


#: planes tried first by the active-set enumeration of :func:`project_feasible`
_FIRST_PLANES = 7


def _nearest_in_polyhedron(
    xs: np.ndarray, av: np.ndarray, bv: np.ndarray, vv: np.ndarray, subsets: list[np.ndarray], tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact projection of xs (t, 3) onto ``{y : av_k·y ≥ bv_k}`` by active-set
    enumeration over ``subsets``; returns (points, remaining violation)."""
    t = len(xs)
    rows = np.arange(t)
    best = xs.copy()
    best_dist = np.full(t, np.inf)
    best_viol = np.full(t, np.inf)
    for combos in subsets:
        cand, ok = _affine_projections(xs, av, bv, vv, combos)  # (t, s, 3), (t, s)
        resid = np.einsum("tkd,tsd->tsk", av, cand) - bv[:, None, :]
        viol = np.max(np.where(vv[:, None, :], -resid, -np.inf), axis=2)
        viol = np.where(ok, np.maximum(viol, 0.0), np.inf)
        dist = np.linalg.norm(cand - xs[:, None, :], axis=2)
        dist_f = np.where(viol <= tol, dist, np.inf)
        j = np.argmin(dist_f, axis=1)
        dj = dist_f[rows, j]
        better = dj < best_dist
        best[better] = cand[better, j[better]]
        best_dist[better] = dj[better]
        best_viol[better] = 0.0
        # least-violation fallback while a vertex has no feasible candidate
        none = ~np.isfinite(best_dist)
        if np.any(none):
            jv = np.argmin(viol, axis=1)
            vj = viol[rows, jv]
            upd = none & (vj < best_viol)
            best[upd] = cand[upd, jv[upd]]
            best_viol[upd] = vj[upd]
    return best, np.where(np.isfinite(best_dist), 0.0, best_viol)


def _affine_projections(
    x: np.ndarray, a: np.ndarray, b: np.ndarray, valid: np.ndarray, combos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Projection of x (t, 3) onto ``{y : a_k·y = b_k, k in S}`` for every
    subset S (rows of ``combos`` (s, size)).  Returns ((t, s, 3), (t, s) ok) —
    ok is False for subsets with padding or (near) dependent normals."""
    aS = a[:, combos]  # (t, s, size, 3)
    bS = b[:, combos]  # (t, s, size)
    ok = np.all(valid[:, combos], axis=2)
    gram = np.einsum("tsid,tsjd->tsij", aS, aS)  # (t, s, size, size)
    det = np.linalg.det(gram)
    ok &= det > 1e-10
    safe = np.where(ok[..., None, None], gram, np.eye(combos.shape[1]))
    r = np.einsum("tsid,td->tsi", aS, x) - np.where(ok[..., None], bS, 0.0)
    lam = np.linalg.solve(safe, r[..., None])[..., 0]  # (t, s, size)
    proj = x[:, None, :] - np.einsum("tsi,tsid->tsd", lam, aS)
    return proj, ok
