"""Exact point–triangle distances (compiled kernels over pairs / all pairs)."""
from __future__ import annotations

import numba
import numpy as np

from o3dcage.geometry.octahedron import octahedron


def point_triangle_distance(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Euclidean distance from every point to every triangle.

    points: (k, 3) float64; triangles: (m, 3, 3) float64.
    Returns (k, m) float64.  Closest points by the Voronoi-region method
    (vertex, edge and face regions), degenerate triangles handled as segments.
    """
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    t = np.ascontiguousarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
    return _all_pairs_kernel(p, t)


def point_triangle_pairs(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Euclidean distance from point k to triangle k: points (k, 3), triangles
    (k, 3, 3) float64; returns (k,) float64 (same method as
    :func:`point_triangle_distance`)."""
    q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    t = np.ascontiguousarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
    if len(q) != len(t):
        raise ValueError(f"point_triangle_pairs: {len(q)} points and {len(t)} triangles")
    return _pairs_kernel(q, t)


@numba.njit(cache=True)
def _pairs_kernel(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.empty(len(q))
    for k in range(len(q)):
        out[k] = _distance(q[k], t[k])
    return out


@numba.njit(cache=True)
def _all_pairs_kernel(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.empty((len(p), len(t)))
    for i in range(len(p)):
        for j in range(len(t)):
            out[i, j] = _distance(p[i], t[j])
    return out


@numba.njit(cache=True)
def _dot(u0: float, u1: float, u2: float, v0: float, v1: float, v2: float) -> float:
    # summed in the order numpy's einsum sums three products ((0 + 2) + 1): the same
    # floats as the vectorised form (tests/reference/tridist.py), so the same decisions
    return (u0 * v0 + u2 * v2) + u1 * v1


@numba.njit(cache=True)
def _clip01(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@numba.njit(cache=True)
def _distance(q: np.ndarray, tri: np.ndarray) -> float:
    """Distance from q (3,) to triangle tri (3, 3): the closest point by region
    (the vertex regions first, then the edges ab, ac, bc, then the face), the
    nearest of the three edges as segments for a degenerate triangle
    (|ab x ac|^2, the sum of the three region terms, <= 1e-30)."""
    a, b, c = tri[0], tri[1], tri[2]
    ab = b - a
    ac = c - a
    ap = q - a
    bp = q - b
    cp = q - c
    d1 = _dot(ab[0], ab[1], ab[2], ap[0], ap[1], ap[2])
    d2 = _dot(ac[0], ac[1], ac[2], ap[0], ap[1], ap[2])
    d3 = _dot(ab[0], ab[1], ab[2], bp[0], bp[1], bp[2])
    d4 = _dot(ac[0], ac[1], ac[2], bp[0], bp[1], bp[2])
    d5 = _dot(ab[0], ab[1], ab[2], cp[0], cp[1], cp[2])
    d6 = _dot(ac[0], ac[1], ac[2], cp[0], cp[1], cp[2])
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    denom = va + vb + vc
    if abs(denom) <= 1e-30:
        best = np.inf
        for s in range(3):
            u = a if s < 2 else b
            e = ab if s == 0 else (ac if s == 1 else c - b)
            ee = _dot(e[0], e[1], e[2], e[0], e[1], e[2])
            tt = 0.0
            if ee > 0:
                w = q - u
                tt = _dot(w[0], w[1], w[2], e[0], e[1], e[2]) / ee
            tt = _clip01(tt)
            x = q - (u + tt * e)
            dd = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            if dd < best:
                best = dd
        return best
    if d1 <= 0 and d2 <= 0:
        r = a
    elif d3 >= 0 and d4 <= d3:
        r = b
    elif d6 >= 0 and d5 <= d6:
        r = c
    elif vc <= 0 and d1 >= 0 and d3 <= 0:
        r = a + _clip01(d1 / (d1 - d3) if d1 - d3 != 0 else 0.0) * ab
    elif vb <= 0 and d2 >= 0 and d6 <= 0:
        r = a + _clip01(d2 / (d2 - d6) if d2 - d6 != 0 else 0.0) * ac
    elif va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        den = (d4 - d3) + (d5 - d6)
        r = b + _clip01((d4 - d3) / den if den != 0 else 0.0) * (c - b)
    else:
        v = vb / denom
        w = vc / denom
        r = a + v * ab + w * ac
    x = q - r
    return np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernels on a tiny input."""
    v, f = octahedron()
    tri = v[f]
    point_triangle_distance(v, tri)
    point_triangle_pairs(v[:2], tri[:2])
