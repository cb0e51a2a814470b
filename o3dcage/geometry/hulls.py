"""Convex hulls as oriented triangle meshes, from qhull (scipy)."""
from __future__ import annotations

import numpy as np

from o3dcage.geometry.vec3 import cross


def qhull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The convex hull of points (k, 3) as a closed triangle mesh.

    Returns ((v, 3) float64 the hull's vertices (the points qhull kept, in input
    order), (m, 3) int64 triangles oriented along their facet's outward normal,
    (m, 4) float64 qhull's facet equations ``n·x + d <= 0`` inside, unit ``n``,
    one per triangle).  Each triangle takes the orientation of qhull's facet
    plane rather than of its own edges, which tilt on slivers.  Raises
    scipy's ``QhullError`` (or ``ValueError``) for a set that spans no volume.
    """
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, dtype=np.float64)
    hull = ConvexHull(pts)
    used = np.unique(hull.simplices)
    remap = np.full(len(pts), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    v = pts[used]
    f = remap[hull.simplices]
    tri = v[f]
    flip = np.einsum("ij,ij->i", cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), hull.equations[:, :3]) < 0
    f[flip] = f[flip][:, ::-1]
    return v, f, hull.equations
