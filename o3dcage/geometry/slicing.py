"""Plane–mesh cross-sections: contour loops, the loop around a point, cut edges.

A plane ``(x - origin) . normal = 0`` splits the vertices into a negative side
(d < 0) and a non-negative side (d >= 0); treating d == 0 as positive means no
vertex lies *on* the plane, so every triangle with mixed sides has exactly two
crossing edges and, on a closed 2-manifold, the crossings form closed loops.
Loops are the connected components of the graph "crossing edge — triangle —
crossing edge"; vectorised over triangles (the triangles that cross, one
compiled pass).
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from o3dcage.geometry.octahedron import octahedron
from o3dcage.geometry.vec3 import cross


@dataclass(frozen=True, slots=True)
class ContourLoop:
    """One closed contour of a plane section.

    points: (k, 3) float64 crossing points (one per crossed mesh edge, unordered);
    edges: (k, 2) int64 crossed mesh edges as (negative-side vertex, positive-side vertex);
    segments: (t, 2) int64 index pairs into ``points`` (one per crossed triangle).
    """

    points: np.ndarray
    edges: np.ndarray
    segments: np.ndarray


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) spanning the plane of unit ``normal`` (u x w = normal)."""
    n = np.asarray(normal, dtype=np.float64)
    helper = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = cross(n, helper)
    u /= np.linalg.norm(u)
    w = cross(n, u)
    return u, w


def plane_loops(
    vertices: np.ndarray, faces: np.ndarray, origin: np.ndarray, normal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All contour loops of the plane section of a closed mesh.

    vertices: (n, 3) float64; faces: (m, 3) int; origin, normal: (3,).
    Returns (points (k, 3) crossing points, edges (k, 2) (neg, pos) vertex pairs,
    segments (t, 2) point-index pairs, loop (k,) int64 loop label per point).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    d = (v - np.asarray(origin, dtype=np.float64)) @ np.asarray(normal, dtype=np.float64)
    pos = d >= 0.0
    mixed = _mixed_faces(f, pos)  # triangles with both sides
    empty = (np.zeros((0, 3)), np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64), np.zeros(0, np.int64))
    if len(mixed) == 0:
        return empty
    fm = f[mixed]  # (t, 3)
    a = fm
    b = np.roll(fm, -1, axis=1)
    crosses = pos[a] != pos[b]  # (t, 3), exactly two True per row
    ea, eb = a[crosses].reshape(-1, 2), b[crosses].reshape(-1, 2)  # two crossed edges per triangle
    neg = np.where(pos[ea], eb, ea)  # (t, 2) negative-side endpoint
    psv = np.where(pos[ea], ea, eb)
    key = neg * len(v) + psv  # unique per undirected edge (neg/pos order is canonical)
    ukey, inverse = np.unique(key.ravel(), return_inverse=True)
    inverse = inverse.reshape(-1, 2)
    edges = np.stack([ukey // len(v), ukey % len(v)], axis=1)
    da, db = d[edges[:, 0]], d[edges[:, 1]]
    t = da / (da - db)  # da < 0 <= db, so denominator < 0 and t in (0, 1]
    points = v[edges[:, 0]] + t[:, None] * (v[edges[:, 1]] - v[edges[:, 0]])
    k = len(ukey)
    graph = coo_matrix((np.ones(len(inverse)), (inverse[:, 0], inverse[:, 1])), shape=(k, k))
    _, loop = connected_components(graph, directed=False)
    return points, edges, inverse, loop.astype(np.int64)


@numba.njit(cache=True)
def _mixed_faces(f: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """(t,) int64 ascending indices of the faces f (m, 3) whose corners lie on
    both sides (pos (n,) bool); one compiled pass over the faces."""
    out = np.empty(len(f), dtype=np.int64)
    count = 0
    for t in range(len(f)):
        a = pos[f[t, 0]]
        if a != pos[f[t, 1]] or a != pos[f[t, 2]]:
            out[count] = t
            count += 1
    return out[:count]


def loop_around(
    vertices: np.ndarray,
    faces: np.ndarray,
    origin: np.ndarray,
    normal: np.ndarray,
    max_distance: float = np.inf,
) -> ContourLoop | None:
    """The contour loop of the plane section that surrounds ``origin``.

    Among the loops whose polygon contains ``origin`` (even–odd ray test in
    the plane) the one with the smallest extent is taken (the innermost; on a
    solid cut that is the outer boundary of the material around ``origin``).
    If no loop contains it, the loop nearest to ``origin`` if it is closer than
    ``max_distance``; otherwise (or when the plane misses the mesh) None.
    """
    points, edges, segments, loop = plane_loops(vertices, faces, origin, normal)
    if len(points) == 0:
        return None
    u, w = plane_basis(normal)
    rel = points - origin
    xy = np.stack([rel @ u, rel @ w], axis=1)
    p, q = xy[segments[:, 0]], xy[segments[:, 1]]
    seg_loop = loop[segments[:, 0]]
    straddle = (p[:, 1] > 0.0) != (q[:, 1] > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = p[:, 0] + (0.0 - p[:, 1]) * (q[:, 0] - p[:, 0]) / (q[:, 1] - p[:, 1])
    hits = straddle & (x_cross > 0.0)
    n_loops = int(loop.max()) + 1
    crossings = np.bincount(seg_loop[hits], minlength=n_loops)
    contains = crossings % 2 == 1
    lo = np.full((n_loops, 2), np.inf)
    hi = np.full((n_loops, 2), -np.inf)
    np.minimum.at(lo, loop, xy)
    np.maximum.at(hi, loop, xy)
    extent = np.prod(hi - lo, axis=1)
    if np.any(contains):
        cand = np.flatnonzero(contains)
        chosen = int(cand[np.argmin(extent[cand])])
    else:
        dist = np.linalg.norm(xy, axis=1)
        nearest = np.full(n_loops, np.inf)
        np.minimum.at(nearest, loop, dist)
        chosen = int(np.argmin(nearest))
        if nearest[chosen] > max_distance:
            return None
    keep = np.flatnonzero(loop == chosen)
    remap = np.full(len(points), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    seg = remap[segments[seg_loop == chosen]]
    return ContourLoop(points=points[keep], edges=edges[keep], segments=seg)


def fit_quad(points: np.ndarray, origin: np.ndarray, normal: np.ndarray, min_half: float = 0.0) -> np.ndarray:
    """SVD-aligned bounding rectangle of in-plane points (paper Sec. 3.3).

    points: (k, 3) float64 contour points on the plane (origin, normal).
    The principal direction of the centred points (first right singular vector,
    made exactly in-plane) and its in-plane perpendicular span the 2-D frame;
    the axis-aligned box of the projected points in that frame, lifted back to
    3-D, is the quad.  Half-sizes below ``min_half`` are widened about the
    box centre.  Returns (4, 3) float64 corners, counter-clockwise about ``normal``.
    """
    n = np.asarray(normal, dtype=np.float64)
    o = np.asarray(origin, dtype=np.float64)
    centred = points - points.mean(axis=0)
    u = None
    if len(points) >= 2:
        _, sv, vt = np.linalg.svd(centred, full_matrices=False)
        cand = vt[0] - (vt[0] @ n) * n
        if np.linalg.norm(cand) > 1e-9:
            u = cand / np.linalg.norm(cand)
            # deterministic sign: largest-magnitude component positive
            if u[int(np.argmax(np.abs(u)))] < 0:
                u = -u
    if u is None:
        u, _ = plane_basis(n)
    w = cross(n, u)
    rel = points - o
    x, y = rel @ u, rel @ w
    lo = np.array([x.min(), y.min()])
    hi = np.array([x.max(), y.max()])
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    half = np.maximum(half, min_half)
    lo, hi = mid - half, mid + half
    corners2 = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    return o + corners2[:, :1] * u + corners2[:, 1:] * w


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernel on a tiny input, also on
    read-only faces: a Shape's faces are read-only, and numba compiles that type apart."""
    v, f = octahedron()
    plane_loops(v, f, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    frozen = f.copy()
    frozen.setflags(write=False)
    plane_loops(v, frozen, np.zeros(3), np.array([0.0, 0.0, 1.0]))
