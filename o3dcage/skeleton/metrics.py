"""Skeleton quality as the reference paper's Table 1: CD-Con and HD-Con.

The shape a skeleton represents is the union of its node spheres. Points are
sampled on the boundary of that union (points of each sphere that lie in no
other sphere) and on the mesh surface; with d(x, Y) the distance to the
nearest point of Y, in unit-sphere space:

    CD = ½ (mean_a d(a, B) + mean_b d(b, A)),   HD = max(max_a d(a, B), max_b d(b, A)).
"""
from __future__ import annotations

import numpy as np

from o3dcage.geometry.normals import face_areas
from o3dcage.geometry.sphere_union import chamfer_hausdorff, random_union_boundary
from o3dcage.records import Shape, Skeleton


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
    a = random_union_boundary(np.asarray(skeleton.nodes), np.asarray(skeleton.radii), n_points, seed)
    cd, hd = chamfer_hausdorff(a, surface_points(shape, n_points, seed + 1))
    return {"cd_con": cd, "hd_con": hd}
