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

from .records import Shape, Skeleton


def sphere_union_boundary(nodes: np.ndarray, radii: np.ndarray, n_points: int, seed: int) -> np.ndarray:
    """(k, 3) points on the boundary of the union of spheres (nodes (q, 3), radii (q,))."""
    rng = np.random.default_rng(seed)
    area = radii**2
    # oversample: many sphere points are inside neighbouring spheres
    per = np.maximum(1, np.round(4 * n_points * area / area.sum())).astype(np.int64)
    owner = np.repeat(np.arange(len(nodes)), per)
    d = rng.normal(size=(len(owner), 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pts = nodes[owner] + radii[owner, None] * d
    tree = cKDTree(nodes)
    k = min(32, len(nodes))
    keep = np.ones(len(pts), dtype=bool)
    for start in range(0, len(pts), 50000):
        chunk = pts[start : start + 50000]
        dist, idx = tree.query(chunk, k=k)
        dist, idx = dist.reshape(len(chunk), k), idx.reshape(len(chunk), k)
        inside = (dist < radii[idx] * (1 - 1e-9)) & (idx != owner[start : start + 50000, None])
        keep[start : start + 50000] = ~inside.any(axis=1)
    pts = pts[keep]
    if len(pts) > n_points:
        pts = pts[rng.choice(len(pts), n_points, replace=False)]
    return pts


def surface_points(shape: Shape, n_points: int, seed: int) -> np.ndarray:
    """(n_points, 3) area-uniform points on the mesh surface."""
    rng = np.random.default_rng(seed)
    tri = shape.vertices[shape.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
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
