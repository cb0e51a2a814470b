"""Robust triangle–triangle intersection, vectorised over pairs.

Used to confirm or refute self-intersections of cages. Open3D's
``is_self_intersecting`` is a fast broad test but flags triangles that only
touch (slivers, shared vertices); here a pair counts as intersecting only when
it penetrates by more than ``eps`` along every separating-axis candidate — so
touching is not crossing — and coplanar overlapping pairs are tested in their
plane.
"""
from __future__ import annotations

import numpy as np

from .box_pairs import overlapping_pairs
from .vec3 import cross


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    valid = n[..., 0] > 1e-12
    return np.where(n > 1e-12, v / np.maximum(n, 1e-300), 0.0), valid


def _overlap(a: np.ndarray, b: np.ndarray, axes: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Penetration of triangles a, b (k, 3, 3) along axes (k, x, 3).

    The distance either triangle must move along the axis to separate:
    ``min(maxA - minB, maxB - minA)`` — negative when the projections are apart,
    0 when they touch, positive when they overlap (even for a flat triangle
    projected on its own normal, whose interval is a point). Returns (k, x);
    +inf on invalid (zero) axes.
    """
    amax, amin = _span(a, axes)
    bmax, bmin = _span(b, axes)
    ov = np.minimum(amax - bmin, bmax - amin)
    return np.where(valid, ov, np.inf)


def _span(t: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((k, x), (k, x)) the largest and smallest projections of the three
    corners of triangles t (k, 3, 3) on axes (k, x, 3).

    Written out corner by corner: an einsum with a max / min over the corner
    axis costs several times more on these (k, x, 3) shapes.  The sums may
    round differently from an einsum's by an ulp or two (~1e-16 relative);
    the callers compare overlaps with an eps far above that."""
    x0, x1, x2 = axes[..., 0], axes[..., 1], axes[..., 2]
    p0, p1, p2 = (t[:, c, 0, None] * x0 + t[:, c, 1, None] * x1 + t[:, c, 2, None] * x2 for c in range(3))
    return np.maximum(np.maximum(p0, p1), p2), np.minimum(np.minimum(p0, p1), p2)


def triangle_pairs_intersect(a: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """Which triangle pairs cross each other by more than ``eps``.

    a, b: (k, 3, 3) float64 triangle vertices. Returns (k,) bool.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if len(a) == 0:
        return np.zeros(0, dtype=bool)
    ea = a[:, [1, 2, 0]] - a  # (k, 3, 3) edges: corner k + 1 - corner k
    eb = b[:, [1, 2, 0]] - b
    na, va = _unit(cross(ea[:, 0], ea[:, 1]))
    nb, vb = _unit(cross(eb[:, 0], eb[:, 1]))
    # the two face normals first: they separate most pairs (neighbours that share a
    # vertex touch there, overlap 0); only the rest need the nine edge-cross axes
    crossing = _overlap(a, b, np.stack([na, nb], axis=1), np.stack([va, vb], axis=1)).min(axis=1) > eps
    rest = np.flatnonzero(crossing)
    if len(rest):
        cprod = cross(ea[rest, :, None, :], eb[rest, None, :, :]).reshape(len(rest), 9, 3)
        cu, cv = _unit(cprod)
        crossing[rest] = _overlap(a[rest], b[rest], cu, cv).min(axis=1) > eps

    # coplanar pairs: 3-D overlap is zero-thickness; test in the common plane
    parallel = np.abs(np.einsum("kd,kd->k", na, nb)) > 1.0 - 1e-9
    gap = np.abs(np.einsum("kd,kd->k", b[:, 0] - a[:, 0], na))
    coplanar = parallel & (gap <= eps) & va & vb
    if np.any(coplanar):
        ac, bc, nc = a[coplanar], b[coplanar], na[coplanar]
        eac = ac[:, [1, 2, 0]] - ac
        ebc = bc[:, [1, 2, 0]] - bc
        in_plane = np.concatenate(
            [cross(nc[:, None, :], eac), cross(nc[:, None, :], ebc)], axis=1
        )
        ipu, ipv = _unit(in_plane)
        crossing[coplanar] = _overlap(ac, bc, ipu, ipv).min(axis=1) > eps
    return crossing


def self_intersecting_pairs(
    vertices: np.ndarray, faces: np.ndarray, eps: float, candidates: np.ndarray | None = None
) -> np.ndarray:
    """Pairs of faces of one mesh that cross each other.

    vertices: (n, 3) float64; faces: (m, 3) int. ``candidates`` (c, 2) limits the
    test to those pairs; by default every pair whose bounding boxes overlap.
    Returns (p, 2) int64 face index pairs (i < j).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tri = v[f]
    if candidates is None:
        candidates = _aabb_pairs(tri, eps)
    candidates = np.asarray(candidates, dtype=np.int64).reshape(-1, 2)
    if len(candidates) == 0:
        return candidates
    hits = []
    for start in range(0, len(candidates), 200_000):
        chunk = candidates[start : start + 200_000]
        mask = triangle_pairs_intersect(tri[chunk[:, 0]], tri[chunk[:, 1]], eps)
        hits.append(chunk[mask])
    out = np.concatenate(hits)
    return np.sort(out, axis=1)


def _aabb_pairs(tri: np.ndarray, eps: float) -> np.ndarray:
    """(c, 2) face pairs i < j whose axis-aligned boxes (grown by eps) overlap."""
    return overlapping_pairs(tri.min(axis=1) - eps, tri.max(axis=1) + eps)
