"""Green coordinates of points inside a closed triangle cage.

Lipman, Levin & Cohen-Or 2008, "Green Coordinates". Green's third identity
for the harmonic coordinate function x gives, for a point η inside the cage,

    η = Σ_i φ_i(η) v_i + Σ_j ψ_j(η) n_j,

φ_i the double-layer integrals of the hat functions (vertex coordinates),
ψ_j = ∫_{t_j} 1 / (4π |ξ - η|) dξ the single-layer integrals (face-normal
coordinates), n_j the faces' outward unit normals. A deformed cage maps η to
Σ φ_i v'_i + Σ ψ_j s_j n'_j with s_j the face's stretch (:func:`face_stretch`),
which makes the map conformal and exact for similarities.

Per face we follow the paper's Algorithm 1 with η at the origin: ψ_j = -I
with I = -(1/4π) ∫_{t_j} 1/r, the vector w = n_j I + Σ_l N_l II_l, N_l the
unit normal of v_{l+1} x v_l and II_l = -(1/4π) ∫ 1/r over the triangle
(η, v_{l+1}, v_l), and φ_{j_l} += N_{l+1} · w / (N_{l+1} · v_l). The paper's
GCTriInt evaluates each 1/r integral as three signed sub-triangles with two
atan and two log terms each (12 of each per face); we use the equivalent
edge form of the same integrals (2-D divergence theorem in the face's plane,
F = ρ (r - |h|) / |ρ|²):

    ∫_t 1/r = Σ_edges P_e L_e - |h| Ω_t,   ∫_(η, a, b) 1/r = ρ_e L_e,

h the height of η over the face's plane, Ω_t the solid angle of the face
(one atan2, Van Oosterom & Strackee), P_e the signed in-plane distance from
η's foot to the edge's line (positive inside), ρ_e the distance from η to the
edge's line and L_e = ∫_e ds / r = log((R_b + l_b) / (R_a + l_a)), l the
positions of the ends along the edge from η's foot, R their distances to η.
L_e belongs to the edge, whichever face asks: one log per edge, one atan2 per
face. L_e is evaluated in the form without cancellation (R + l = ρ² / (R - l)).

A face whose plane passes within ``PLANE_EPS`` x diagonal of η adds no vertex
coordinates (its double layer vanishes in its plane); η on the cage itself is
not supported (φ jumps there).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from o3dcage.mesh.topology import undirected_edges
from o3dcage.deform.cage_check import check_cage, check_points

#: a face's plane closer than this fraction of the diagonal to η adds no vertex coordinates
PLANE_EPS = 1e-12
#: points handled per parallel task
CHUNK = 64
_INV_4PI = 1.0 / (4.0 * math.pi)


@njit(cache=True, inline="always")
def _line_log(ra: float, la: float, rb: float, lb: float, rho2: float) -> float:
    """∫ ds / r along an edge: log((R_b + l_b) / (R_a + l_a)), l_a < l_b, in a form without cancellation."""
    if la >= 0.0:
        return math.log((rb + lb) / (ra + la))
    if lb <= 0.0:
        return math.log((ra - la) / (rb - lb))
    return math.log((rb + lb) * (ra - la) / rho2)


@njit(cache=True, inline="always")
def _edge_terms(rel, dist, edges, edge_dir, line, apex, nrm) -> None:  # noqa: ANN001
    """Per edge (a, b), a < b, η at the origin: line (e,) = L_e, apex (e,) = II_e =
    -ρ_e L_e / 4π, nrm (e, 3) = unit normal of v_b x v_a. rel (c, 3) vertices - η,
    dist (c,) their norms, edge_dir (e, 3) unit a -> b."""
    for e in range(edges.shape[0]):
        a, b = edges[e, 0], edges[e, 1]
        va, vb, u = rel[a], rel[b], edge_dir[e]
        x, y, z = vb[1] * va[2] - vb[2] * va[1], vb[2] * va[0] - vb[0] * va[2], vb[0] * va[1] - vb[1] * va[0]
        q = math.sqrt(x * x + y * y + z * z)
        nrm[e, 0], nrm[e, 1], nrm[e, 2] = x / q, y / q, z / q
        la = va[0] * u[0] + va[1] * u[1] + va[2] * u[2]
        lb = vb[0] * u[0] + vb[1] * u[1] + vb[2] * u[2]
        rho = q / (lb - la)  # |v_a x v_b| / |b - a|
        line[e] = _line_log(dist[a], la, dist[b], lb, rho * rho)
        apex[e] = -rho * line[e] * _INV_4PI


@njit(cache=True, inline="always")
def _single_layer(t, rel, dist, cf, unit, side, face_edge, line) -> tuple[float, float]:  # noqa: ANN001
    """(ψ_t = ∫_t 1 / (4π r), h = height of η under face t's plane) for η at the origin."""
    n = unit[t]
    a, b, c = rel[cf[t, 0]], rel[cf[t, 1]], rel[cf[t, 2]]
    ra, rb, rc = dist[cf[t, 0]], dist[cf[t, 1]], dist[cf[t, 2]]
    h = a[0] * n[0] + a[1] * n[1] + a[2] * n[2]
    det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])
    ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    bc = b[0] * c[0] + b[1] * c[1] + b[2] * c[2]
    ca = c[0] * a[0] + c[1] * a[1] + c[2] * a[2]
    omega = 2.0 * math.atan2(abs(det), ra * rb * rc + ab * rc + bc * ra + ca * rb)
    acc = -abs(h) * omega
    for l in range(3):
        v, s = rel[cf[t, l]], side[t, l]
        acc += (v[0] * s[0] + v[1] * s[1] + v[2] * s[2]) * line[face_edge[t, l]]
    return acc * _INV_4PI, h


@njit(cache=True, inline="always")
def _face_coordinates(t, rel, dist, cf, unit, side, face_edge, face_sign, line, apex, nrm, tol, phi) -> float:  # noqa: ANN001
    """Add face t's vertex coordinates to phi (c,); returns its normal coordinate ψ_t."""
    psi, h = _single_layer(t, rel, dist, cf, unit, side, face_edge, line)
    if abs(h) < tol:
        return psi
    w0, w1, w2 = -psi * unit[t, 0], -psi * unit[t, 1], -psi * unit[t, 2]
    for l in range(3):
        k, s = face_edge[t, l], face_sign[t, l] * apex[face_edge[t, l]]
        w0, w1, w2 = w0 + s * nrm[k, 0], w1 + s * nrm[k, 1], w2 + s * nrm[k, 2]
    for l in range(3):
        k, v = face_edge[t, (l + 1) % 3], rel[cf[t, l]]
        num = nrm[k, 0] * w0 + nrm[k, 1] * w1 + nrm[k, 2] * w2
        phi[cf[t, l]] += num / (nrm[k, 0] * v[0] + nrm[k, 1] * v[1] + nrm[k, 2] * v[2])
    return psi


@njit(cache=True, parallel=True)
def _green_kernel(points, cv, cf, unit, side, edges, edge_dir, face_edge, face_sign, tol, phi, psi) -> None:  # noqa: ANN001
    """phi (n, c), psi (n, f) = Green coordinates of points (n, 3)."""
    chunks = (points.shape[0] + CHUNK - 1) // CHUNK
    for k in prange(chunks):
        rel, dist = np.empty_like(cv), np.empty(cv.shape[0])
        e = edges.shape[0]
        line, apex, nrm = np.empty(e), np.empty(e), np.empty((e, 3))
        for j in range(k * CHUNK, min((k + 1) * CHUNK, points.shape[0])):
            for i in range(cv.shape[0]):
                r0, r1, r2 = cv[i, 0] - points[j, 0], cv[i, 1] - points[j, 1], cv[i, 2] - points[j, 2]
                rel[i, 0], rel[i, 1], rel[i, 2] = r0, r1, r2
                dist[i] = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
            _edge_terms(rel, dist, edges, edge_dir, line, apex, nrm)
            phi[j, :] = 0.0
            for t in range(cf.shape[0]):
                psi[j, t] = _face_coordinates(t, rel, dist, cf, unit, side, face_edge, face_sign, line, apex, nrm,
                                              tol, phi[j])


def green_tables(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, ...]:
    """Tables of a checked cage: ``(unit normals (f, 3), side (f, 3, 3) = outward in-plane unit
    normal of each face's edge l -> l + 1, edges (e, 2) int64 sorted pairs, edge_dir (e, 3)
    unit a -> b, face_edge (f, 3) int64 = edge of corner l -> l + 1, face_sign (f, 3) = +1
    where the face runs that edge from its lower vertex)``, float64 unless said."""
    v, f = vertices, faces
    unit = unit_normals(v, f)
    along = v[np.roll(f, -1, axis=1)] - v[f]  # (f, 3, 3) edge l -> l + 1
    along /= np.linalg.norm(along, axis=2)[:, :, None]
    side = np.cross(along, unit[:, None, :])
    edges, _, inverse = undirected_edges(f)
    edge_dir = v[edges[:, 1]] - v[edges[:, 0]]
    edge_dir /= np.linalg.norm(edge_dir, axis=1)[:, None]
    face_edge = inverse.reshape(-1, 3)
    face_sign = np.where(f < np.roll(f, -1, axis=1), 1.0, -1.0)
    tables = (unit, side, edges, edge_dir, face_edge, face_sign)
    return tuple(np.ascontiguousarray(a) for a in tables)


def green_weights(cage_vertices: np.ndarray, cage_faces: np.ndarray, points: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Green coordinates ``(phi (n, c) float64, psi (n, f) float64)`` of points inside the cage.

    cage_vertices: (c, 3) float64; cage_faces: (f, 3) int, closed and outward;
    points: (n, 3) float64 strictly inside (rows of phi sum to 1 there, to 0
    outside). Then point = phi @ vertices + psi @ unit_normals(cage).
    """
    cage = check_cage(cage_vertices, cage_faces)
    p = check_points(points)
    phi = np.zeros((len(p), len(cage.vertices)))
    psi = np.zeros((len(p), len(cage.faces)))
    if len(p):
        tables = green_tables(cage.vertices, cage.faces)
        _green_kernel(p, cage.vertices, cage.faces, *tables, PLANE_EPS * cage.diagonal, phi, psi)
    return phi, psi


def unit_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(f, 3) float64 outward unit normals of the faces."""
    v, f = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.linalg.norm(n, axis=1)[:, None]


def face_stretch(rest_vertices: np.ndarray, new_vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(f,) float64 the paper's s_j = √(|u'|²|v|² - 2(u'·v')(u·v) + |v'|²|u|²) / (√8 area_j).

    u, v are a face's edge vectors v2 - v1, v3 - v1 in the rest cage (c, 3),
    u', v' in the deformed one (c, 3); s_j is 1 under a rigid motion and k
    under a uniform scaling by k.
    """
    f = np.asarray(faces, dtype=np.int64)
    r, d = np.asarray(rest_vertices, dtype=np.float64), np.asarray(new_vertices, dtype=np.float64)
    u, v = r[f[:, 1]] - r[f[:, 0]], r[f[:, 2]] - r[f[:, 0]]
    u2, v2 = d[f[:, 1]] - d[f[:, 0]], d[f[:, 2]] - d[f[:, 0]]
    dot = lambda a, b: np.einsum("ij,ij->i", a, b)  # noqa: E731
    num = dot(u2, u2) * dot(v, v) - 2.0 * dot(u2, v2) * dot(u, v) + dot(v2, v2) * dot(u, u)
    area = 0.5 * np.linalg.norm(np.cross(u, v), axis=1)
    return np.sqrt(np.maximum(num, 0.0)) / (np.sqrt(8.0) * area)
