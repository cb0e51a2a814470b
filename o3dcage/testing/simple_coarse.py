"""Simple coarse cages for inflation: shrunk hulls and welded per-part boxes.

These are *inputs* for :func:`o3dcage.inflate.driver.inflate_cage` that do not need the
medial-axis stages: a coarse cage lying inside (or on) the mesh, split into
parts, with the mesh vertices labelled by part.  They serve tests, benchmarks
and shapes whose parts are already known (procedural shapes carry part labels).

- :func:`hull_coarse`: the convex hull of a few well-spread shape vertices,
  shrunk toward its centroid — one part (id 0).
- :func:`part_boxes_coarse`: one principal-axes box per labelled part, its two
  minor axes shrunk (so the box lies inside a tube-like part), welded into one
  closed cage with a manifold3d union; ``face_part`` follows manifold3d's
  per-triangle provenance.
"""
from __future__ import annotations

import numpy as np

from o3dcage.errors import StageError
from o3dcage.geometry.hulls import manifold_hull
from o3dcage.geometry.manifold_ops import from_manifold, status_name, to_manifold
from o3dcage.records import Cage, CoarseCage, Shape


def farthest_point_indices(points: np.ndarray, k: int) -> np.ndarray:
    """(k,) int64 indices of a farthest-point subset of ``points`` (n, 3).

    Deterministic: starts from the point farthest from the centroid.
    """
    p = np.asarray(points, dtype=np.float64)
    k = int(min(k, len(p)))
    first = int(np.argmax(np.linalg.norm(p - p.mean(axis=0), axis=1)))
    chosen = np.empty(k, dtype=np.int64)
    chosen[0] = first
    dist = np.linalg.norm(p - p[first], axis=1)
    for j in range(1, k):  # k is small (tens); each step is vectorised over n
        nxt = int(np.argmax(dist))
        chosen[j] = nxt
        dist = np.minimum(dist, np.linalg.norm(p - p[nxt], axis=1))
    return chosen


def hull_coarse(shape: Shape, points: int = 40, shrink: float = 0.85) -> CoarseCage:
    """One-part coarse cage: hull of ``points`` spread shape vertices scaled by
    ``shrink`` about the vertex centroid (so it lies inside convex shapes)."""
    v = np.asarray(shape.vertices, dtype=np.float64)
    hv, _ = from_manifold(manifold_hull(v))
    subset = hv[farthest_point_indices(hv, points)]
    center = v.mean(axis=0)
    cage_m = manifold_hull(center + shrink * (subset - center))
    cv, cf = from_manifold(cage_m)
    if len(cf) < 4:
        raise StageError("coarse", f"hull coarse cage is degenerate ({len(cf)} faces)")
    cage = Cage(vertices=cv, faces=cf, face_part=np.zeros(len(cf), dtype=np.int32))
    return CoarseCage(cage=cage, vertex_part=np.zeros(len(v), dtype=np.int32), part_kind=("junction",))


def _part_box(points: np.ndarray, minor_shrink: float, major_grow: float):  # -> m3d.Manifold
    """Principal-axes box of ``points`` (k, 3): minor half-extents scaled by
    ``minor_shrink``, major half-extent by ``major_grow``."""
    import manifold3d as m3d

    center = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - center, full_matrices=False)
    axes = vt  # rows: principal directions, major first
    if np.linalg.det(axes) < 0:
        axes = axes.copy()
        axes[2] *= -1.0
    local = (points - center) @ axes.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    half = half * np.array([major_grow, minor_shrink, minor_shrink])
    half = np.maximum(half, 1e-4 * max(float(half.max()), 1e-12))
    cube = m3d.Manifold.cube(tuple((2.0 * half).tolist()), True)
    transform = np.zeros((3, 4))
    transform[:, :3] = axes.T
    transform[:, 3] = center + mid @ axes
    return cube.transform(transform.tolist())


def part_boxes_coarse(
    shape: Shape,
    vertex_labels: np.ndarray,
    minor_shrink: float = 0.6,
    major_grow: float = 1.0,
    simplify: float = 0.01,
) -> CoarseCage:
    """Welded per-part boxes.

    vertex_labels: (n,) int part id per shape vertex (ids 0..p-1; a part with
    fewer than 4 vertices gets no box); ``simplify``: manifold3d simplification
    tolerance (unit space) applied to the union.  Returns a CoarseCage whose
    ``vertex_part`` is ``vertex_labels``; raises StageError when the union is
    not one closed manifold.
    """
    import manifold3d as m3d

    labels = np.asarray(vertex_labels, dtype=np.int64)
    v = np.asarray(shape.vertices, dtype=np.float64)
    parts = int(labels.max()) + 1
    solids, part_of_id, centers = [], {}, {}
    for part in range(parts):
        pts = v[labels == part]
        if len(pts) < 4:
            continue
        solid = _part_box(pts, minor_shrink, major_grow).as_original()
        part_of_id[int(solid.original_id())] = part
        lo, hi = np.asarray(solid.bounding_box(), dtype=np.float64).reshape(2, 3)
        centers[part] = 0.5 * (lo + hi)
        solids.append(solid)
    if not solids:
        raise StageError("coarse", "no part has 4 or more vertices")
    solids.extend(_bridges(v, np.asarray(shape.faces, dtype=np.int64), labels, minor_shrink, centers))
    merged = m3d.Manifold.batch_boolean(solids, m3d.OpType.Add)
    if status_name(merged) != "NoError" or merged.is_empty():
        raise StageError("coarse", f"union of part boxes failed ({status_name(merged)})")
    if simplify > 0:
        merged = merged.simplify(simplify)
    mesh = merged.to_mesh64()
    cv = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3].copy()
    cf = np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3).astype(np.int32)
    run_ids = np.asarray(mesh.run_original_id, dtype=np.int64)
    run_start = np.asarray(mesh.run_index, dtype=np.int64) // 3
    run_part = np.array([part_of_id.get(int(i), -1) for i in run_ids], dtype=np.int32)
    face_part = np.repeat(run_part, np.diff(run_start)).astype(np.int32)
    if len(face_part) != len(cf):
        raise StageError("coarse", "manifold3d provenance does not cover every triangle")
    unknown = face_part < 0
    if np.any(unknown):  # bridge faces: the part of the nearest mesh vertex
        from scipy.spatial import cKDTree

        _, nearest = cKDTree(v).query(cv[cf[unknown]].mean(axis=1))
        face_part[unknown] = labels[nearest]
    components = len(merged.decompose())
    if components != 1:
        raise StageError("coarse", f"part boxes do not connect: {components} components")
    # sanity: the welded cage must itself be a valid closed manifold
    if status_name(to_manifold(cv, cf)) != "NoError":
        raise StageError("coarse", "welded part boxes are not a closed 2-manifold")
    cage = Cage(vertices=cv, faces=cf, face_part=face_part)
    return CoarseCage(cage=cage, vertex_part=labels.astype(np.int32), part_kind=tuple("tube" for _ in range(parts)))


def _bridges(v: np.ndarray, f: np.ndarray, labels: np.ndarray, shrink: float, centers: dict) -> list:
    """Convex bridges between adjacent parts: hull of the seam ring (mesh
    vertices of faces spanning both parts) shrunk toward its centroid, plus
    both parts' box centres (``centers``: part -> (3,))."""
    fl = labels[f]
    spanning = fl.min(axis=1) != fl.max(axis=1)
    pairs = np.unique(np.sort(np.stack([fl[spanning].min(axis=1), fl[spanning].max(axis=1)], axis=1), axis=1), axis=0)
    out = []
    for a, b in pairs.tolist():  # one bridge per adjacent part pair (tens)
        seam_faces = spanning & np.any(fl == a, axis=1) & np.any(fl == b, axis=1)
        ring = v[np.unique(f[seam_faces])]
        c = ring.mean(axis=0)
        ring = ring[farthest_point_indices(ring, 6)]
        if a not in centers or b not in centers:
            continue
        pts = np.concatenate([c + shrink * (ring - c), centers[a][None], centers[b][None]])
        if len(pts) >= 4:
            out.append(manifold_hull(pts))
    return out


def vertex_labels_from_faces(faces: np.ndarray, face_labels: np.ndarray, n_vertices: int) -> np.ndarray:
    """(n,) int32 label per vertex: the smallest label of its incident faces."""
    f = np.asarray(faces, dtype=np.int64)
    lab = np.repeat(np.asarray(face_labels, dtype=np.int64), 3)
    out = np.full(n_vertices, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(out, f.ravel(), lab)
    out[out == np.iinfo(np.int64).max] = 0
    return out.astype(np.int32)
