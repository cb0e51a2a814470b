"""Mean value coordinates of points w.r.t. a closed triangle cage.

Ju, Schaefer & Warren 2005, "Mean value coordinates for closed triangular
meshes". For a point x and a triangle with corners p_i: d_i = |p_i - x|,
u_i = (p_i - x) / d_i, θ_i the arc of the spherical triangle opposite corner
i, and the triangle adds to the corner's weight

    w_i += (θ_i - c_{i+1} θ_{i-1} - c_{i-1} θ_{i+1}) / (d_i sin θ_{i+1} s_{i-1}),

c_i and s_i the cosine and the signed (by det[u_0 u_1 u_2]) sine of the
spherical angle at corner i. That numerator is 2 n_i · m: the paper derives
it from the triangle's (signed) mean vector m = ½ Σ_j θ_j n_j, n_j the unit
normal u_{j+1} × u_{j+2} / sin θ_j of the arc opposite corner j, with w_i
solving Σ_i w_i (p_i - x) = m, i.e. w_i = n_i · m / (n_i · (p_i - x)) and
n_i · u_i = det / sin θ_i. We evaluate that vector form, not the scalar one:

* the paper's half-angle c_i = 2 sin h sin(h - θ_i) / (sin θ_{i+1} sin θ_{i-1}) - 1,
  h = Σθ / 2, loses every digit near a face (h → π to second order in the
  distance, so sin h drowns in rounding first);
* for a face seen edge-on (the point near the face's plane, outside it, which
  happens inside non-convex cages) the scalar numerators are each a
  difference of O(1) terms divided by a vanishing det, with independent
  errors; in the vector form the error is one perturbation of m, which the
  three weights still reproduce exactly (Σ w_i (p_i - x) = m for any m), so
  linear precision survives;
* θ = atan2(|u × v|, u · v), exact near 0 and π (not 2 arcsin(|u - v| / 2));
  det = (p_0 - x) · N / (d_0 d_1 d_2) with N the face's normal vector.

Degenerate positions, as in the paper: a point within ``SNAP_EPS`` x the
cage diagonal of a vertex gets weight 1 there; a point within ``SNAP_EPS`` x
diagonal of a face's plane and inside the face (on an edge included) gets
the face's barycentric weights (on an edge the third one vanishes: the edge's
linear weights); a face whose plane holds the point outside it adds nothing.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from o3dcage.mesh.topology import undirected_edges
from o3dcage.deform.cage_check import check_cage, check_points

#: a point closer than this fraction of the cage diagonal to a vertex is at the vertex,
#: closer to a face's plane is in the plane
SNAP_EPS = 1e-12
#: sin θ below this: the point lies on the line of an edge (outside it: in the plane of its faces)
LINE_EPS = 1e-14
#: points handled per parallel task (scratch arrays are allocated once per task)
CHUNK = 64


@njit(cache=True, inline="always")
def _edge_arcs(u: np.ndarray, edges: np.ndarray, th: np.ndarray, sn: np.ndarray, nrm: np.ndarray) -> None:
    """Arc of every edge (a, b) between unit vectors u (c, 3): θ (e,), sin θ (e,) and
    the unit normal u_a × u_b / sin θ (e, 3) (zero when sin θ vanishes)."""
    for e in range(edges.shape[0]):
        a, b = edges[e, 0], edges[e, 1]
        x = u[a, 1] * u[b, 2] - u[a, 2] * u[b, 1]
        y = u[a, 2] * u[b, 0] - u[a, 0] * u[b, 2]
        z = u[a, 0] * u[b, 1] - u[a, 1] * u[b, 0]
        s = math.sqrt(x * x + y * y + z * z)
        sn[e] = s
        th[e] = math.atan2(s, u[a, 0] * u[b, 0] + u[a, 1] * u[b, 1] + u[a, 2] * u[b, 2])
        r = 1.0 / s if s > 0.0 else 0.0
        nrm[e, 0], nrm[e, 1], nrm[e, 2] = x * r, y * r, z * r


@njit(cache=True)
def _on_face(x: np.ndarray, cv: np.ndarray, tri: np.ndarray, area2: float, out: np.ndarray) -> bool:
    """When x (in the face's plane) lies in the triangle: out (c,) = its barycentric weights, True."""
    sub = np.empty(3)
    for i in range(3):
        b, c = cv[tri[(i + 1) % 3]] - x, cv[tri[(i + 2) % 3]] - x
        sub[i] = math.sqrt((b[1] * c[2] - b[2] * c[1]) ** 2 + (b[2] * c[0] - b[0] * c[2]) ** 2
                           + (b[0] * c[1] - b[1] * c[0]) ** 2)
    total = sub[0] + sub[1] + sub[2]
    if total > area2 * (1.0 + 1e-12):  # outside: the sub-triangles overlap
        return False
    out[:] = 0.0
    for i in range(3):
        out[tri[i]] += sub[i] / total
    return True


@njit(cache=True, inline="always")
def _distances(x: np.ndarray, cv: np.ndarray, u: np.ndarray, d: np.ndarray, eps: float) -> int:
    """Fill u (c, 3) unit vectors and d (c,) distances from x; a vertex index when x is at it, else -1."""
    for i in range(cv.shape[0]):
        r0, r1, r2 = cv[i, 0] - x[0], cv[i, 1] - x[1], cv[i, 2] - x[2]
        d[i] = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        if d[i] < eps:
            return i
        u[i, 0], u[i, 1], u[i, 2] = r0 / d[i], r1 / d[i], r2 / d[i]
    return -1


@njit(cache=True, inline="always")
def _face_weights(t: int, tri: np.ndarray, height: float, fe: np.ndarray, fs: np.ndarray, d: np.ndarray,
                  th: np.ndarray, sn: np.ndarray, nrm: np.ndarray, out: np.ndarray) -> None:
    """Add face t's MVC terms to out (c,); height = (p_0 - x) · N; fe (f, 3) edge ids
    opposite the corners, fs (f, 3) ±1 their orientation in the face."""
    i0, i1, i2 = tri[t, 0], tri[t, 1], tri[t, 2]
    k0, k1, k2 = fe[t, 0], fe[t, 1], fe[t, 2]
    a0, a1, a2 = 0.5 * th[k0] * fs[t, 0], 0.5 * th[k1] * fs[t, 1], 0.5 * th[k2] * fs[t, 2]
    m0 = a0 * nrm[k0, 0] + a1 * nrm[k1, 0] + a2 * nrm[k2, 0]
    m1 = a0 * nrm[k0, 1] + a1 * nrm[k1, 1] + a2 * nrm[k2, 1]
    m2 = a0 * nrm[k0, 2] + a1 * nrm[k1, 2] + a2 * nrm[k2, 2]
    scale = d[i0] * d[i1] * d[i2] / height  # 1 / det[u_0 u_1 u_2]
    out[i0] += fs[t, 0] * (nrm[k0, 0] * m0 + nrm[k0, 1] * m1 + nrm[k0, 2] * m2) * sn[k0] * scale / d[i0]
    out[i1] += fs[t, 1] * (nrm[k1, 0] * m0 + nrm[k1, 1] * m1 + nrm[k1, 2] * m2) * sn[k1] * scale / d[i1]
    out[i2] += fs[t, 2] * (nrm[k2, 0] * m0 + nrm[k2, 1] * m1 + nrm[k2, 2] * m2) * sn[k2] * scale / d[i2]


@njit(cache=True, inline="always")
def _mvc_point(x, cv, cf, normals, area2, edges, face_edge, face_sign, eps, u, d, th, sn, nrm, out) -> None:  # noqa: ANN001
    """out (c,) = normalised MVC weights of x (3,); u, d, th, sn, nrm are scratch arrays;
    normals (f, 4) = the faces' N and N · p_0."""
    out[:] = 0.0
    tol = eps * area2[-1]
    at = _distances(x, cv, u, d, tol)
    if at >= 0:
        out[at] = 1.0
        return
    _edge_arcs(u, edges, th, sn, nrm)
    for t in range(cf.shape[0]):
        height = normals[t, 3] - (normals[t, 0] * x[0] + normals[t, 1] * x[1] + normals[t, 2] * x[2])
        if abs(height) < tol * area2[t]:
            if _on_face(x, cv, cf[t], area2[t], out):
                return
            continue
        if sn[face_edge[t, 0]] < LINE_EPS or sn[face_edge[t, 1]] < LINE_EPS or sn[face_edge[t, 2]] < LINE_EPS:
            continue
        _face_weights(t, cf, height, face_edge, face_sign, d, th, sn, nrm, out)
    out /= out.sum()


@njit(cache=True, parallel=True)
def _mvc_kernel(points, cv, cf, normals, area2, edges, face_edge, face_sign, eps, out) -> None:  # noqa: ANN001
    """out (n, c) = MVC weights of points (n, 3); area2 (f + 1,) = 2 x face areas, then the diagonal."""
    chunks = (points.shape[0] + CHUNK - 1) // CHUNK
    for k in prange(chunks):
        c = cv.shape[0]
        u, d = np.empty((c, 3)), np.empty(c)
        e = edges.shape[0]
        th, sn, nrm = np.empty(e), np.empty(e), np.empty((e, 3))
        for j in range(k * CHUNK, min((k + 1) * CHUNK, points.shape[0])):
            _mvc_point(points[j], cv, cf, normals, area2, edges, face_edge, face_sign, eps, u, d, th, sn, nrm, out[j])


def cage_tables(vertices: np.ndarray, faces: np.ndarray, diagonal: float) -> tuple[np.ndarray, ...]:
    """Per-face tables of a checked cage: ``(normals (f, 4) float64 = N = (p1 - p0) x (p2 - p0) and N · p0,
    area2 (f + 1,) float64 = |normals| then the diagonal, edges (e, 2) int64 sorted pairs,
    face_edge (f, 3) int64 = edge id opposite each corner, face_sign (f, 3) float64 =
    +1 where the face runs that edge from its lower to its higher vertex, else -1)``."""
    v, f = vertices, faces
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    area2 = np.append(np.linalg.norm(n, axis=1), diagonal)
    normals = np.ascontiguousarray(np.hstack([n, np.einsum("ij,ij->i", n, v[f[:, 0]])[:, None]]))
    edges, _, inverse = undirected_edges(f)  # inverse: edge of corner k -> k+1, face-major
    order = [1, 2, 0]  # the edge opposite corner i starts at corner i + 1
    face_edge = np.ascontiguousarray(inverse.reshape(-1, 3)[:, order])
    face_sign = np.where(f[:, order] < f[:, [2, 0, 1]], 1.0, -1.0)
    return normals, area2, np.ascontiguousarray(edges), face_edge, np.ascontiguousarray(face_sign)


def mvc_weights(cage_vertices: np.ndarray, cage_faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Mean value coordinates: (n, c) float64, rows sum to 1, sum_i w_i v_i = point.

    cage_vertices: (c, 3) float64; cage_faces: (f, 3) int, closed and outward;
    points: (n, 3) float64, anywhere (weights may be negative outside a
    convex cage or inside a non-convex one). InvalidMeshError on a bad cage
    or non-finite points.
    """
    cage = check_cage(cage_vertices, cage_faces)
    p = check_points(points)
    out = np.zeros((len(p), len(cage.vertices)))
    if len(p):
        tables = cage_tables(cage.vertices, cage.faces, cage.diagonal)
        _mvc_kernel(p, cage.vertices, cage.faces, *tables, SNAP_EPS, out)
    return out
