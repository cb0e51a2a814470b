"""Convex hulls, the one place they are built.

- :func:`manifold_hull`: manifold3d's hull, a ``Manifold`` (fast; the default);
- :func:`hull_manifold`: the same, or with ``robust`` qhull's triangulation of it;
- :func:`qhull_triangles`, :func:`qhull_mesh`: qhull's (scipy) hull as triangles
  oriented by its outward facet planes;
- :func:`qhull_planes`, :func:`qhull_volume`: qhull's facet planes, its volume.

The qhull functions raise scipy's ``QhullError`` (or ``ValueError``) for a set
that spans no volume; callers catch them.
"""
from __future__ import annotations

import numpy as np

from o3dcage.geometry.normals import face_cross


def manifold_hull(points: np.ndarray):  # -> m3d.Manifold
    """manifold3d's convex hull of points (k, 3) float64 (empty for a flat set)."""
    import manifold3d as m3d

    return m3d.Manifold.hull_points(np.array(points, dtype=np.float64, copy=True))


def hull_arrays(hull) -> tuple[np.ndarray, np.ndarray]:
    """A hull ``Manifold`` -> ((v, 3) float64 vertices, (m, 3) int64 triangles), views of its mesh."""
    mesh = hull.to_mesh64()
    hv = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    ht = np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3)
    return hv, ht


def hull_manifold(points: np.ndarray, robust: bool = False):  # -> m3d.Manifold
    """Convex hull of points (k, 3) as a manifold.

    By default manifold3d's own hull.  For near-degenerate point sets (many
    nearly coplanar points: the octahedral offsets of a sliver hull, clusters
    of half-space vertices) that hull can come out folded: tiny triangles
    turned over that cross their neighbours, for the same points in one order
    and not in another.  ``robust=True`` triangulates qhull's hull instead
    (facets oriented by qhull's outward facet normals), falling back to
    manifold3d's when that mesh is not a valid manifold."""
    from scipy.spatial import QhullError

    from o3dcage.geometry.manifold_ops import status_name, to_manifold

    pts = np.array(points, dtype=np.float64, copy=True)
    if robust:
        try:
            v, f, _ = qhull_mesh(pts)
        except (QhullError, ValueError):
            v = None
        if v is not None:
            solid = to_manifold(v, f)
            if status_name(solid) == "NoError" and not solid.is_empty() and solid.volume() > 0:
                return solid
    return manifold_hull(pts)


def qhull_triangles(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """qhull's hull of points (k, 3) float64 as ((m, 3) int32 indices into ``points``,
    each triangle turned to agree with its facet's outward normal; (m, 4) float64
    facet equations ``n·x + d <= 0`` inside, unit ``n``, one per triangle).

    Each triangle takes the orientation of qhull's facet plane rather than of its
    own edges, which tilt on slivers."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    tri = hull.simplices.copy()
    flip = np.einsum("ij,ij->i", face_cross(points, tri), hull.equations[:, :3]) < 0
    tri[flip] = tri[flip][:, ::-1]
    return tri, hull.equations


def qhull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The convex hull of points (k, 3) as a closed triangle mesh.

    Returns ((v, 3) float64 the hull's vertices (the points qhull kept, in input
    order), (m, 3) int64 triangles oriented along their facet's outward normal,
    (m, 4) float64 qhull's facet equations (:func:`qhull_triangles`)).
    """
    pts = np.asarray(points, dtype=np.float64)
    tri, equations = qhull_triangles(pts)
    used = np.unique(tri)
    remap = np.full(len(pts), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return pts[used], remap[tri], equations


def qhull_planes(points: np.ndarray, joggle: bool = False) -> np.ndarray:
    """(m, 4) float64 facet equations ``n·x + d <= 0`` inside (unit outward ``n``) of
    qhull's hull of points (k, 3); ``joggle``: a flat set is joggled into a thin
    hull (qhull ``QJ``)."""
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, dtype=np.float64)
    return ConvexHull(pts, qhull_options="QJ").equations if joggle else ConvexHull(pts).equations


def qhull_volume(points: np.ndarray) -> float:
    """Volume of qhull's convex hull of points (k, 3)."""
    from scipy.spatial import ConvexHull

    return float(ConvexHull(points).volume)
