"""Skeleton quality as the reference paper's Table 1: CD-Con and HD-Con.

The shape a skeleton represents is the union of its node spheres. Points are
sampled on the boundary of that union (points of each sphere that lie in no
other sphere) and on the mesh surface; with d(x, Y) the distance to the
nearest point of Y, in unit-sphere space:

    CD = ½ (mean_a d(a, B) + mean_b d(b, A)),   HD = max(max_a d(a, B), max_b d(b, A)).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from o3dcage.geometry.normals import face_areas
from o3dcage.records import Shape, Skeleton


def sphere_union_boundary(
    nodes: np.ndarray, radii: np.ndarray, n_points: int, seed: int, max_batches: int = 40
) -> np.ndarray:
    """(k, 3) points uniform on the boundary of the union of spheres, k <= n_points.

    nodes: (q, 3) float64; radii: (q,) float64.  Batches of points uniform on
    every sphere (counts proportional to sphere area) are drawn and the points
    inside another sphere dropped, until ``n_points`` remain (or
    ``max_batches`` batches): overlapping spheres of a skeleton chain expose
    only a small band each, so one batch would leave the union sparsely sampled.
    """
    rng = np.random.default_rng(seed)
    nodes = np.asarray(nodes, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    area = radii**2
    per = np.maximum(1, np.round(4 * n_points * area / area.sum())).astype(np.int64)
    owner = np.repeat(np.arange(len(nodes)), per)
    tree = cKDTree(nodes)
    k = min(16, len(nodes))
    kept: list[np.ndarray] = []
    total = 0
    for _ in range(max_batches):
        d = rng.normal(size=(len(owner), 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        pts = nodes[owner] + radii[owner, None] * d
        dist, idx = tree.query(pts, k=k)
        dist, idx = dist.reshape(len(pts), k), idx.reshape(len(pts), k)
        inside = (dist < radii[idx] * (1 - 1e-9)) & (idx != owner[:, None])
        batch = pts[~inside.any(axis=1)]
        kept.append(batch)
        total += len(batch)
        if total >= n_points:
            break
    out = np.concatenate(kept) if kept else np.zeros((0, 3))
    if len(out) > n_points:
        out = out[rng.choice(len(out), n_points, replace=False)]
    return out


def surface_points(shape: Shape, n_points: int, seed: int) -> np.ndarray:
    """(n_points, 3) area-uniform points on the mesh surface."""
    rng = np.random.default_rng(seed)
    tri = shape.vertices[shape.faces]
    area = face_areas(shape.vertices, shape.faces)
    face = rng.choice(len(tri), n_points, p=area / area.sum())
    u, w = rng.random(n_points), rng.random(n_points)
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    t = tri[face]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + w[:, None] * (t[:, 2] - t[:, 0])


def skeleton_quality(shape: Shape, skeleton: Skeleton, n_points: int = 20000, seed: int = 0) -> dict[str, float]:
    """{"cd_con": float, "hd_con": float} of the skeleton's sphere union against the mesh."""
    a = sphere_union_boundary(np.asarray(skeleton.nodes), np.asarray(skeleton.radii), n_points, seed)
    b = surface_points(shape, n_points, seed + 1)
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return {"cd_con": float(0.5 * (da.mean() + db.mean())), "hd_con": float(max(da.max(), db.max()))}
