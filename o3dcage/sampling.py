"""Dense, even surface sampling with exact outward normals.

Two steps:

1. **Uniform oversampling** (numpy, seeded): ``oversample * points`` points
   drawn area-weighted over the triangles with uniform barycentric
   coordinates; each point takes the unit normal of the triangle it lies on
   (outward, because a :class:`~o3dcage.records.Shape` is oriented outward).
2. **Poisson-disk thinning** (Open3D's weighted sample elimination,
   ``TriangleMesh.sample_points_poisson_disk`` given the cloud of step 1):
   deterministic for a given input cloud, it removes the points in the densest
   neighbourhoods until ``points`` remain, which makes the spacing even.

Normals are never estimated: the thinning keeps the normals of the input
cloud, which are those of the triangles.
"""
from __future__ import annotations

import numpy as np
import open3d as o3d

from .config import SamplingConfig
from .errors import StageError
from .records import Samples, Shape


def triangle_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and areas of the triangles.

    vertices: (n, 3) float64; faces: (m, 3) int.
    Returns ((m, 3) float64 unit normals (zero for degenerate faces), (m,) float64 areas).
    """
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    cross = np.cross(b - a, c - a)
    norm = np.linalg.norm(cross, axis=1)
    normals = np.divide(cross, norm[:, None], out=np.zeros_like(cross), where=norm[:, None] > 0)
    return normals, 0.5 * norm


def uniform_samples(
    vertices: np.ndarray, faces: np.ndarray, count: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform points on the surface with their triangle normals.

    vertices: (n, 3) float64; faces: (m, 3) int; count: number of points.
    Returns ((count, 3) float64 points, (count, 3) float64 unit outward normals).
    """
    normals, areas = triangle_normals(vertices, faces)
    total = float(areas.sum())
    if not np.isfinite(total) or total <= 0.0:
        raise StageError("sampling", f"surface area is {total}: nothing to sample", area=total)
    cdf = np.cumsum(areas)
    tri = np.searchsorted(cdf, rng.random(count) * cdf[-1], side="right")
    tri = np.minimum(tri, len(faces) - 1)
    u = rng.random(count)
    v = rng.random(count)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    f = faces[tri]
    a, b, c = vertices[f[:, 0]], vertices[f[:, 1]], vertices[f[:, 2]]
    points = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    return points, normals[tri]


def sample_surface(shape: Shape, cfg: SamplingConfig, seed: int) -> Samples:
    """Even Poisson-disk samples of ``shape`` with outward unit triangle normals.

    Returns :class:`Samples` with exactly ``cfg.points`` points (k, 3) and
    normals (k, 3).  Same ``shape``, ``cfg`` and ``seed`` give identical output.
    """
    if cfg.points < 1:
        raise StageError("sampling", f"sampling.points must be positive, got {cfg.points}")
    if cfg.oversample < 1:
        raise StageError("sampling", f"sampling.oversample must be >= 1, got {cfg.oversample}")
    rng = np.random.default_rng(seed)
    vertices = np.array(shape.vertices, dtype=np.float64)
    faces = np.array(shape.faces, dtype=np.int64)
    dense_points, dense_normals = uniform_samples(vertices, faces, cfg.points * cfg.oversample, rng)
    if cfg.oversample == 1:
        return Samples(points=dense_points, normals=dense_normals)

    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(vertices), o3d.utility.Vector3iVector(faces.astype(np.int32))
    )
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(dense_points))
    cloud.normals = o3d.utility.Vector3dVector(dense_normals)
    thinned = mesh.sample_points_poisson_disk(cfg.points, pcl=cloud)
    points = np.asarray(thinned.points)
    normals = np.asarray(thinned.normals)
    if len(points) != cfg.points or normals.shape != points.shape:
        raise StageError(
            "sampling",
            f"Poisson-disk thinning returned {len(points)} points with {len(normals)} normals, "
            f"expected {cfg.points}",
            returned=len(points),
            expected=cfg.points,
        )
    # the thinning copies the input normals; renormalise against float round-off
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    return Samples(points=points, normals=normals)
