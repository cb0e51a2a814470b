"""Anchor planes of cage inflation (the paper's Eq. 3 and Eq. 4).

For a cage face t with centroid g_t, outward unit normal n_t and mesh part M',

    P_f = argmax_{p ∈ M'} (p − g_t)·n_t                                  (Eq. 3)
    P_a = P_f + Δd n_t  if (P_f − g_t)·n_t ≥ 0,  else  g_t                (Eq. 4)

and the face is rebuilt on the plane through P_a with normal n_t, i.e.
``n_t·x = d_t``.  We compute d_t for all faces at once:

- M' is the set of mesh vertices labelled with the face's part.  Every mesh
  triangle with all three vertices in the part lies in the half-space
  ``n_t·x ≤ max_{p∈M'} n_t·p`` (a triangle is the convex hull of its
  vertices), so a face on the outer side of its plane misses all of them.
  Triangles spanning two parts are left to the repair rounds (extending the
  part by a one-ring instead drags supports far along long, thin triangles).
  Only the convex-hull vertices of each part are kept: the maximum of a linear
  function is attained there.
- Eq. 4 with its jump smoothed: ``d_t = n_t·g_t + max(s_t + Δd, 0)`` with
  ``s_t = (P_f − g_t)·n_t``.  It equals the paper's rule except for
  −Δd < s_t < 0, where the paper keeps the face at g_t (clearance |s_t| < Δd)
  and we move it to clearance Δd; so every face clears its part by ≥ Δd.
  ``inward=True`` drops the floor (``d_t = n_t·P_f + Δd``): faces that start
  outside their part move in to it.
- Extra support points per face (``extra``: (face, mesh vertex) pairs) come
  from the repair rounds: mesh vertices of *other* parts found crossing or
  outside that face (see :mod:`o3dcage.inflate.probe`).
"""
from __future__ import annotations

import numpy as np

from o3dcage.geometry.distance_scene import distance_scene
from o3dcage.geometry.hulls import hull_arrays, manifold_hull


def part_points(vertices: np.ndarray, vertex_part: np.ndarray, n_parts: int) -> list[np.ndarray]:
    """Support points of each part: the convex-hull vertices of its mesh vertices.

    vertices: (n, 3) float64; vertex_part: (n,) int, ids in [0, n_parts)
    (negative = unlabelled).  Returns ``n_parts`` arrays (k_p, 3).
    """
    v = np.asarray(vertices, dtype=np.float64)
    lab = np.asarray(vertex_part, dtype=np.int64)
    order = np.argsort(lab, kind="stable")
    bounds = np.searchsorted(lab[order], np.arange(n_parts + 1))
    out = []
    for p in range(n_parts):  # parts are few (tens); each step vectorised
        pts = v[order[bounds[p] : bounds[p + 1]]]
        if len(pts) >= 8:
            hv, _ = hull_arrays(manifold_hull(pts))
            if len(hv) >= 4:
                pts = hv
        out.append(np.array(pts, dtype=np.float64))
    return out


def resolve_face_parts(
    face_part: np.ndarray,
    centroids: np.ndarray,
    vertices: np.ndarray,
    vertex_part: np.ndarray,
    point_sets: list[np.ndarray],
) -> np.ndarray:
    """(f,) int64 part per cage face; a face whose part is unknown (< 0, out of
    range or without mesh vertices) takes the part of the mesh vertex nearest
    its centroid."""
    from scipy.spatial import cKDTree

    fp = np.asarray(face_part, dtype=np.int64).copy()
    n_parts = len(point_sets)
    sizes = np.array([len(p) for p in point_sets] + [0])
    bad = (fp < 0) | (fp >= n_parts)
    bad |= sizes[np.where(bad, n_parts, fp)] == 0
    if np.any(bad):
        labelled = np.flatnonzero((vertex_part >= 0) & (vertex_part < n_parts))
        _, nearest = cKDTree(np.asarray(vertices)[labelled]).query(np.asarray(centroids)[bad])
        fp[bad] = np.asarray(vertex_part)[labelled[nearest]]
    return fp


def face_support(
    normals: np.ndarray,
    face_part: np.ndarray,
    point_sets: list[np.ndarray],
    points: np.ndarray | None = None,
    pairs: np.ndarray | None = None,
) -> np.ndarray:
    """Support value ``max_p n_t·p`` of every face: n_t·P_f of Eq. 3.

    normals: (f, 3) unit; face_part: (f,) int (valid ids); point_sets: per part
    (k_p, 3) — the paper's M' (empty arrays: not used); points: (n, 3) and
    ``pairs``: (e, 2) int (face, point index), the points of each face in the
    nearest-feature modes and the repair rounds; sorted by face is fastest.
    Returns (f,) float64, -inf for a face without any point.
    """
    n = np.asarray(normals, dtype=np.float64)
    fp = np.asarray(face_part, dtype=np.int64)
    support = np.full(len(n), -np.inf)
    for p in np.unique(fp).tolist():  # per part: one (faces x points) product
        pts = point_sets[p] if p < len(point_sets) else np.zeros((0, 3))
        if len(pts) == 0:
            continue
        sel = np.flatnonzero(fp == p)
        support[sel] = np.max(n[sel] @ pts.T, axis=1)
    if pairs is not None and len(pairs):
        e = np.asarray(pairs, dtype=np.int64)
        if np.any(np.diff(e[:, 0]) < 0):
            e = e[np.argsort(e[:, 0], kind="stable")]
        val = np.einsum("kd,kd->k", n[e[:, 0]], np.asarray(points, dtype=np.float64)[e[:, 1]])
        starts = np.flatnonzero(np.r_[True, e[1:, 0] != e[:-1, 0]])
        faces = e[starts, 0]
        support[faces] = np.maximum(support[faces], np.maximum.reduceat(val, starts))
    return support


def anchor_offsets(
    normals: np.ndarray,
    centroids: np.ndarray,
    support: np.ndarray,
    delta: float | np.ndarray,
    inward: bool = False,
) -> np.ndarray:
    """(f,) offsets d_t of the anchor planes ``n_t·x = d_t`` (Eq. 4, see module doc).

    normals: (f, 3); centroids: (f, 3) g_t; support: (f,) ``n_t·P_f``
    (-inf for a face without points: it stays at g_t); delta: Δd (absolute),
    scalar or (f,) per face.
    """
    ng = np.einsum("fd,fd->f", np.asarray(normals), np.asarray(centroids))
    sup = np.asarray(support, dtype=np.float64)
    if inward:
        return np.where(np.isfinite(sup), sup + delta, ng)
    s = np.where(np.isfinite(sup), sup - ng, -np.inf)
    return ng + np.maximum(s + delta, 0.0)


def anchor_points(normals: np.ndarray, centroids: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(f, 3) the anchor P_a of each face: its centroid moved along n_t onto its plane."""
    n = np.asarray(normals)
    g = np.asarray(centroids)
    return g + (np.asarray(offsets) - np.einsum("fd,fd->f", n, g))[:, None] * n


def nearest_face_pairs(
    cage_vertices: np.ndarray,
    cage_faces: np.ndarray,
    points: np.ndarray,
    point_ids: np.ndarray | None = None,
    feature_tol: float = 1e-3,
) -> np.ndarray:
    """(k, 2) int64 (cage face, point id) pairs: each point goes to the cage
    faces of the feature nearest to it — the face, both faces of an edge, or
    every face around a vertex (a point in an edge's / vertex's region must be
    below all of those face planes to be enclosed).

    cage_vertices: (c, 3); cage_faces: (f, 3); points: (n, 3) float64;
    point_ids: (n,) ids to report (default 0..n-1); feature_tol: barycentric
    threshold under which the closest point counts as on an edge / vertex.
    """
    import open3d as o3d

    cv = np.asarray(cage_vertices, dtype=np.float64)
    cf = np.asarray(cage_faces, dtype=np.int64)
    pts = np.asarray(points, dtype=np.float64)
    ids = np.arange(len(pts)) if point_ids is None else np.asarray(point_ids, dtype=np.int64)
    if len(pts) == 0 or len(cf) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    scene = distance_scene(cv, cf)
    res = scene.compute_closest_points(o3d.core.Tensor(np.array(pts, dtype=np.float32)))
    tri = res["primitive_ids"].numpy().astype(np.int64)
    uv = res["primitive_uvs"].numpy().astype(np.float64)
    bary = np.stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]], axis=1)
    small = bary < feature_tol
    n_small = small.sum(axis=1)
    pairs = [np.stack([tri[n_small == 0], ids[n_small == 0]], axis=1)]

    # vertex regions: every face around the corner with the large coordinate
    at_vertex = np.flatnonzero(n_small >= 2)
    if len(at_vertex):
        from o3dcage.inflate.solve import incident_table

        table = incident_table(cf, len(cv))
        corner = cf[tri[at_vertex], np.argmax(bary[at_vertex], axis=1)]
        faces = table[corner]  # (k, K)
        rep = np.repeat(ids[at_vertex], faces.shape[1])
        flat = faces.ravel()
        ok = flat >= 0
        pairs.append(np.stack([flat[ok], rep[ok]], axis=1))

    # edge regions: the two faces of the edge opposite the small coordinate
    at_edge = np.flatnonzero(n_small == 1)
    if len(at_edge):
        from o3dcage.mesh.topology import undirected_edges

        edges, _, inverse = undirected_edges(cf)
        face_of = np.repeat(np.arange(len(cf)), 3)
        # directed edge k of face t runs corner k -> k+1, opposite corner k+2
        opposite = np.argmax(small[at_edge], axis=1)
        slot = (opposite + 1) % 3
        edge_id = inverse[3 * tri[at_edge] + slot]
        order = np.argsort(inverse, kind="stable")
        starts = np.searchsorted(inverse[order], np.arange(len(edges)))
        ends = np.searchsorted(inverse[order], np.arange(len(edges)), side="right")
        for side in (0, 1):
            pos = starts[edge_id] + side
            ok = pos < ends[edge_id]
            pairs.append(np.stack([face_of[order[pos[ok]]], ids[at_edge][ok]], axis=1))
    pairs = np.concatenate(pairs)
    # distinct rows in (face, point id) order: one integer key per row (ids shifted to 0..span-1)
    low = int(ids.min())
    span = int(ids.max()) - low + 1
    key = np.unique(pairs[:, 0] * span + (pairs[:, 1] - low))
    return np.stack([key // span, key % span + low], axis=1)
