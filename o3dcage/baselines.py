"""Baseline cages: offset convex hull and oriented bounding box.

Both strictly enclose the shape: every face plane lies at least
``offset`` (unit-sphere space) outside the shape's vertices.
"""
from __future__ import annotations

import numpy as np

from o3dcage.geometry.hulls import manifold_hull, qhull_mesh
from o3dcage.errors import StageError
from o3dcage.geometry.manifold_ops import from_manifold
from o3dcage.records import Cage, Shape


def hull_cage(shape: Shape, offset: float) -> Cage:
    """Convex hull of the shape, scaled about an interior point so every face
    plane moves outward by at least ``offset``.

    For a convex polytope with interior point c, scaling by s about c moves the
    plane at distance h from c to distance s·h; with s = 1 + offset / h_min every
    plane moves out by ≥ offset, and the hull keeps its face count. The facet
    planes come from qhull (scipy), whose equations are exact outward planes
    even for sliver triangles, where a normal recomputed from the triangle's
    edges can tilt.
    """
    from scipy.spatial import QhullError

    try:
        v, f, equations = qhull_mesh(shape.vertices)
    except QhullError as exc:
        raise StageError("cage", f"convex hull failed: {' '.join(str(exc).split())[:200]}") from exc
    normal, plane_offset = equations[:, :3], equations[:, 3]
    center = v.mean(axis=0)
    heights = -(normal @ center + plane_offset)
    h_min = float(heights.min())
    if h_min <= 0:
        raise StageError("cage", f"hull centroid is not interior (min plane height {h_min:.3g})")
    s = 1.0 + offset / h_min
    return Cage.unlabelled(center + s * (v - center), f.astype(np.int32))


def obb_cage(shape: Shape, offset: float) -> Cage:
    """Minimal-volume oriented bounding box of the convex hull (Open3D), grown
    by ``offset`` on every side: 8 vertices, 12 triangles."""
    import open3d as o3d

    hull_vertices, _ = from_manifold(manifold_hull(shape.vertices))
    pts = o3d.utility.Vector3dVector(hull_vertices)
    box = o3d.geometry.OrientedBoundingBox.create_from_points_minimal(pts)
    R = np.asarray(box.R, dtype=np.float64)
    center = np.asarray(box.center, dtype=np.float64)
    # exact extent of the points in the box frame (guards against loose fits)
    local = (shape.vertices - center) @ R
    lo, hi = local.min(axis=0) - offset, local.max(axis=0) + offset
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=np.float64)
    local_corners = lo + corners * (hi - lo)
    vertices = local_corners @ R.T + center
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2],  # x = lo
            [4, 6, 7], [4, 7, 5],  # x = hi
            [0, 4, 5], [0, 5, 1],  # y = lo
            [2, 3, 7], [2, 7, 6],  # y = hi
            [0, 2, 6], [0, 6, 4],  # z = lo
            [1, 5, 7], [1, 7, 3],  # z = hi
        ],
        dtype=np.int32,
    )
    if np.linalg.det(R) < 0:
        faces = faces[:, ::-1]
    from o3dcage.records import mesh_volume

    if mesh_volume(vertices, faces) < 0:
        faces = faces[:, ::-1]
    return Cage.unlabelled(vertices, faces)
