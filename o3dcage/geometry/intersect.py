"""Robust triangle–triangle intersection over pairs (a compiled kernel).

Used to confirm or refute self-intersections of cages. Open3D's
``is_self_intersecting`` is a fast broad test but flags triangles that only
touch (slivers, shared vertices); here a pair counts as intersecting only when
it penetrates by more than ``eps`` along every separating-axis candidate — so
touching is not crossing — and coplanar overlapping pairs are tested in their
plane.

The test runs pair by pair in a numba kernel that stops at the first axis
that separates (most pairs of a broad phase separate along a face normal):
about 20x faster than the same arithmetic vectorised over all axes in numpy,
with the same floats (the corner projections, norms, cross products and the
coplanarity dots are evaluated in the order numpy evaluates them;
tests/reference/sat.py keeps the vectorised form the kernel is checked
against) and the same answer where a penetration is not a number (it
separates).
"""
from __future__ import annotations

import numba
import numpy as np

from o3dcage.geometry.box_pairs import overlapping_pairs
from o3dcage.geometry.octahedron import octahedron


@numba.njit(cache=True)
def _cross(ax: float, ay: float, az: float, bx: float, by: float, bz: float):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@numba.njit(cache=True)
def _unit(x: float, y: float, z: float):
    """The unit vector and whether it is valid (length > 1e-12; else zeros)."""
    n = np.sqrt(x * x + y * y + z * z)
    if n > 1e-12:
        return x / n, y / n, z / n, True
    return 0.0, 0.0, 0.0, False


@numba.njit(cache=True)
def _penetration(a: np.ndarray, b: np.ndarray, x0: float, x1: float, x2: float) -> float:
    """min(maxA - minB, maxB - minA) of triangles a, b (3, 3) projected on the
    axis: negative when the projections are apart, 0 when they touch."""
    p0 = a[0, 0] * x0 + a[0, 1] * x1 + a[0, 2] * x2
    p1 = a[1, 0] * x0 + a[1, 1] * x1 + a[1, 2] * x2
    p2 = a[2, 0] * x0 + a[2, 1] * x1 + a[2, 2] * x2
    q0 = b[0, 0] * x0 + b[0, 1] * x1 + b[0, 2] * x2
    q1 = b[1, 0] * x0 + b[1, 1] * x1 + b[1, 2] * x2
    q2 = b[2, 0] * x0 + b[2, 1] * x1 + b[2, 2] * x2
    amax, amin = max(max(p0, p1), p2), min(min(p0, p1), p2)
    bmax, bmin = max(max(q0, q1), q2), min(min(q0, q1), q2)
    return min(amax - bmin, bmax - amin)


@numba.njit(cache=True)
def _pairs_cross(ta: np.ndarray, tb: np.ndarray, eps: float) -> np.ndarray:
    """(k,) bool: :func:`pair_crosses` of ta[i], tb[i] (k, 3, 3)."""
    out = np.zeros(ta.shape[0], dtype=np.bool_)
    for i in range(ta.shape[0]):
        out[i] = pair_crosses(ta[i], tb[i], eps)
    return out


@numba.njit(cache=True)
def pair_crosses(a: np.ndarray, b: np.ndarray, eps: float) -> bool:
    """Triangles a, b (3, 3) penetrate by more than eps along every valid
    separating axis (zero-length axes do not separate); a compiled function,
    for other kernels (:func:`triangle_pairs_intersect` from Python)."""
    ea = np.empty((3, 3))
    eb = np.empty((3, 3))
    for c in range(3):
        nxt = (c + 1) % 3
        for d in range(3):
            ea[c, d] = a[nxt, d] - a[c, d]
            eb[c, d] = b[nxt, d] - b[c, d]
    nax, nay, naz, va = _unit(*_cross(ea[0, 0], ea[0, 1], ea[0, 2], ea[1, 0], ea[1, 1], ea[1, 2]))
    nbx, nby, nbz, vb = _unit(*_cross(eb[0, 0], eb[0, 1], eb[0, 2], eb[1, 0], eb[1, 1], eb[1, 2]))
    # the dot products summed (x + z) + y, as numpy's einsum sums three products: the
    # coplanarity decisions of the vectorised form (tests/reference/sat.py), also at eps
    parallel = abs((nax * nbx + naz * nbz) + nay * nby) > 1.0 - 1e-9
    gap = abs(((b[0, 0] - a[0, 0]) * nax + (b[0, 2] - a[0, 2]) * naz) + (b[0, 1] - a[0, 1]) * nay)
    if parallel and gap <= eps and va and vb:
        # coplanar: the 3-D overlap has zero thickness; the six in-plane edge normals decide
        for e in (ea, eb):
            for c in range(3):
                ux, uy, uz, ok = _unit(*_cross(nax, nay, naz, e[c, 0], e[c, 1], e[c, 2]))
                if ok and not _penetration(a, b, ux, uy, uz) > eps:
                    return False
        return True
    # the two face normals first: they separate most pairs (neighbours sharing a vertex touch)
    if (va and not _penetration(a, b, nax, nay, naz) > eps) or (vb and not _penetration(a, b, nbx, nby, nbz) > eps):
        return False
    for c in range(3):
        for d in range(3):
            ux, uy, uz, ok = _unit(*_cross(ea[c, 0], ea[c, 1], ea[c, 2], eb[d, 0], eb[d, 1], eb[d, 2]))
            if ok and not _penetration(a, b, ux, uy, uz) > eps:
                return False
    return True


def triangle_pairs_intersect(a: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """Which triangle pairs cross each other by more than ``eps``.

    a, b: (k, 3, 3) float64 triangle vertices. Returns (k,) bool.
    """
    a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 3, 3)
    b = np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 3, 3)
    if len(a) != len(b):
        raise ValueError(f"triangle_pairs_intersect: {len(a)} and {len(b)} triangles")
    if len(a) == 0:
        return np.zeros(0, dtype=bool)
    return _pairs_cross(a, b, float(eps))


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


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernels on a tiny input."""
    v, f = octahedron()
    tri = v[f]
    triangle_pairs_intersect(tri[:4], tri[4:], 1e-9)
