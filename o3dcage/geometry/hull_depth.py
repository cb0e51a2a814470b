"""How far points lie outside the convex hull of a point set (one test for sections and coarse)."""
from __future__ import annotations

import numpy as np

from o3dcage.geometry.hulls import qhull_planes


def hull_depth(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(p,) float64: for each of points (p, 3), the largest signed distance to the
    facet planes of the convex hull of corners (k, 3): > 0 outside, < 0 inside
    (then minus the distance to the nearest facet plane).  A flat corner set is joggled into
    a thin hull (qhull ``QJ``); +inf everywhere for fewer than four corners or when
    qhull fails."""
    from scipy.spatial import QhullError

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(corners) < 4:
        return np.full(len(pts), np.inf)
    try:
        eq = qhull_planes(corners, joggle=True)  # unit outward normals
    except (QhullError, ValueError):
        return np.full(len(pts), np.inf)
    return (pts @ eq[:, :3].T + eq[:, 3]).max(axis=1)
