"""Point–triangle distances vectorised in numpy: the reference that
o3dcage.geometry.tridist's compiled kernels are checked against."""
from __future__ import annotations

import numpy as np


def point_triangle_distance(points: np.ndarray, triangles: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Euclidean distance from every point to every triangle.

    points: (k, 3) float64; triangles: (m, 3, 3) float64.
    Returns (k, m) float64.  Closest points by the Voronoi-region method
    (vertex, edge and face regions), degenerate triangles handled as segments.
    """
    p = np.asarray(points, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.float64)
    out = np.empty((len(p), len(t)))
    if len(p) == 0 or len(t) == 0:
        return out
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    ab, ac = b - a, c - a
    for start in range(0, len(p), chunk):
        q = p[start : start + chunk, None, :]  # (k, 1, 3)
        out[start : start + chunk] = np.linalg.norm(q - _closest(q, a, b, c, ab, ac), axis=2)
    return out


def point_triangle_pairs(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Euclidean distance from point k to triangle k: points (k, 3), triangles
    (k, 3, 3) float64; returns (k,) float64 (same method as
    :func:`point_triangle_distance`)."""
    q = np.asarray(points, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.float64)
    if len(q) == 0:
        return np.zeros(0)
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    return np.linalg.norm(q - _closest(q, a, b, c, b - a, c - a), axis=-1)


def _closest(q, a, b, c, ab, ac):
    """(k, m, 3) closest points of triangles (a, b, c) to points q (k, 1, 3)."""
    dot = lambda u, v: np.einsum("...d,...d->...", u, v)  # noqa: E731
    ap = q - a
    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp = q - b
    d3, d4 = dot(ab, bp), dot(ac, bp)
    cp = q - c
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v = np.where(denom != 0, vb / denom, 0.0)
        w = np.where(denom != 0, vc / denom, 0.0)
        result = a + v[..., None] * ab + w[..., None] * ac  # face region
        # edge regions
        t_ab = np.clip(np.where(d1 - d3 != 0, d1 / (d1 - d3), 0.0), 0, 1)
        t_ac = np.clip(np.where(d2 - d6 != 0, d2 / (d2 - d6), 0.0), 0, 1)
        t_bc = np.clip(np.where((d4 - d3) + (d5 - d6) != 0, (d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0), 0, 1)
    on_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    on_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    on_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
    result = np.where(on_bc[..., None], b + t_bc[..., None] * (c - b), result)
    result = np.where(on_ac[..., None], a + t_ac[..., None] * ac, result)
    result = np.where(on_ab[..., None], a + t_ab[..., None] * ab, result)
    # vertex regions
    at_a = (d1 <= 0) & (d2 <= 0)
    at_b = (d3 >= 0) & (d4 <= d3)
    at_c = (d6 >= 0) & (d5 <= d6)
    shape = result.shape
    result = np.where(at_c[..., None], np.broadcast_to(c, shape), result)
    result = np.where(at_b[..., None], np.broadcast_to(b, shape), result)
    result = np.where(at_a[..., None], np.broadcast_to(a, shape), result)
    # degenerate (zero-area) triangles: nearest of the three edges as segments
    degenerate = np.abs(denom) <= 1e-30
    if np.any(degenerate):
        best = result
        bestd = np.full(shape[:-1], np.inf)
        for u, e in ((a, ab), (a, ac), (b, c - b)):
            ee = dot(e, e)
            tt = np.clip(np.where(ee > 0, dot(q - u, e) / np.where(ee > 0, ee, 1.0), 0.0), 0, 1)
            cand = u + tt[..., None] * e
            dd = np.linalg.norm(q - cand, axis=-1)
            better = degenerate & (dd < bestd)
            best = np.where(better[..., None], cand, best)
            bestd = np.where(better, dd, bestd)
        result = best
    return result
