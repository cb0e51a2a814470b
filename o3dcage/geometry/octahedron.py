"""The tiny closed mesh the numba kernels are warmed up on (each module's ``warm_up``)."""
from __future__ import annotations

import numpy as np


def octahedron() -> tuple[np.ndarray, np.ndarray]:
    """((6, 3) float64 vertices, (8, 3) int64 outward faces) of the unit octahedron:
    every vertex of degree 4."""
    v = np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return v, f


def octahedron_boxes() -> tuple[np.ndarray, np.ndarray]:
    """((8, 3) lower, (8, 3) upper corners) of the octahedron's face boxes, the first
    stretched 100 along x (one long box, so range kernels run too)."""
    v, f = octahedron()
    tri = v[f]
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    hi[0] += 100.0
    return lo, hi
