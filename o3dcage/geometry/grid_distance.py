"""Distances from the points of a regular lattice to a triangle set, exact only near it.

The distance to a set is 1-Lipschitz, so the distance ``D`` at a node of a
coarse grid bounds it from below at every point within ``r`` of that node:
``d >= D - r``.  Points whose bound exceeds ``near`` keep the bound (it is
all a caller that only needs the points within ``near`` can use); the others
get the exact distance (Open3D RaycastingScene ``compute_distance``).
"""
from __future__ import annotations

import numpy as np


def distances_near(scene, points: np.ndarray, near: float, coarse_spacing: float) -> np.ndarray:
    """(...) float64: the distance of each of ``points`` (..., 3) to the triangles of ``scene``
    where it is at most ``near``; elsewhere a lower bound above ``near``.

    coarse_spacing: spacing of the coarse grid whose nodes are queried first (a few times the
    spacing of ``points`` pays off: its nodes are fewer, its bounds still tight)."""
    import open3d as o3d

    shape = points.shape[:-1]
    flat = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    lo = flat.min(axis=0)
    counts = np.floor((flat.max(axis=0) - lo) / coarse_spacing).astype(np.int64) + 2
    axes = [lo[a] + coarse_spacing * np.arange(counts[a]) for a in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    coarse = _exact(scene, nodes, o3d).reshape(tuple(counts))
    index = np.clip(np.rint((flat - lo) / coarse_spacing).astype(np.int64), 0, counts - 1)
    offset = np.linalg.norm(flat - (lo + index * coarse_spacing), axis=1)
    bound = coarse[index[:, 0], index[:, 1], index[:, 2]] - offset
    close = np.flatnonzero(bound <= near)
    out = bound
    if len(close):
        out[close] = _exact(scene, flat[close], o3d)
    return out.reshape(shape)


def _exact(scene, points: np.ndarray, o3d) -> np.ndarray:
    query = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32))
    return scene.compute_distance(query).numpy().astype(np.float64)
