"""Points on the boundary of a union of spheres, and the distances between two point sets.

The skeleton quality (CD-Con / HD-Con of a skeleton's node spheres against the
mesh) and the joint metric (the same between predicted and true joint spheres)
both sample a union's boundary, keeping the points of each sphere that lie in
no other sphere, and measure :func:`chamfer_hausdorff`:

- :func:`random_union_boundary`: seeded uniform points, drawn in batches until enough remain;
- :func:`fibonacci_union_boundary`: a fixed Fibonacci spiral on every sphere (deterministic).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def random_union_boundary(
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


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) float64 nearly even unit vectors (golden-angle spiral)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def fibonacci_union_boundary(centers: np.ndarray, radii: np.ndarray, per_sphere: int = 200) -> np.ndarray:
    """(k, 3) float64 samples of the boundary of the union of spheres (j, 3), (j,):
    ``per_sphere`` Fibonacci points on each, minus those inside another sphere
    (all of them when every point is inside another)."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    if len(centers) == 0:
        return np.zeros((0, 3))
    u = fibonacci_sphere(per_sphere)
    pts = (centers[:, None, :] + radii[:, None, None] * u[None, :, :]).reshape(-1, 3)
    owner = np.repeat(np.arange(len(centers)), per_sphere)
    d = np.linalg.norm(pts[:, None, :] - centers[None, :, :], axis=-1)  # (k, j)
    inside = d < radii[None, :] * (1.0 - 1e-9)
    inside[np.arange(len(pts)), owner] = False
    keep = ~inside.any(axis=1)
    return pts[keep] if keep.any() else pts


def chamfer_hausdorff(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(symmetric Chamfer, Hausdorff) distance between point sets a (p, 3) and b (q, 3):
    ½ (mean_a d(a, B) + mean_b d(b, A)) and max(max_a d(a, B), max_b d(b, A))."""
    dab, _ = cKDTree(b).query(a)
    dba, _ = cKDTree(a).query(b)
    return float(0.5 * (dab.mean() + dba.mean())), float(max(dab.max(), dba.max()))
