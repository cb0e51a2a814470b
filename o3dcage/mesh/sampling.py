"""Dense, even surface sampling with exact outward normals.

Two steps:

1. **Uniform oversampling** (numpy, seeded): ``oversample * points`` points
   drawn area-weighted over the triangles with uniform barycentric
   coordinates.  Each point's normal comes from its triangle (outward, since
   a :class:`~o3dcage.records.Shape` is oriented outward): with
   ``smooth_angle_deg = 0`` the triangle's own normal; otherwise the
   barycentric interpolation of the triangle's three *corner normals*, each
   the area-weighted mean of the normals of the faces around that vertex that
   lie within ``smooth_angle_deg`` of the triangle (auto-smoothing with a
   crease angle: curved tessellated surfaces get the normals of the smooth
   surface they approximate, sharp edges keep their faces' normals).  The
   medial axis needs this: a facet normal on a coarse sphere misses the
   centre by up to the facet's angular size times the radius.
2. **Poisson-disk thinning** (Open3D's weighted sample elimination,
   ``TriangleMesh.sample_points_poisson_disk`` given the cloud of step 1):
   deterministic for a given input cloud, it removes the points in the densest
   neighbourhoods until ``points`` remain, which makes the spacing even.

Normals are never estimated from the points: the thinning keeps the normals
of the input cloud, which come from the triangles.
"""
from __future__ import annotations

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from o3dcage.config import SamplingConfig
from o3dcage.errors import StageError
from o3dcage.geometry.normals import face_normals
from o3dcage.records import Samples, Shape


#: corners of vertices with more incident faces than this keep the face normal
_MAX_FAN = 64


def corner_normals(vertices: np.ndarray, faces: np.ndarray, smooth_angle_deg: float) -> np.ndarray:
    """Crease-aware normal at every face corner.

    vertices: (n, 3) float64; faces: (m, 3) int; smooth_angle_deg: crease angle.
    Returns (m, 3, 3) float64 unit normals: ``[f, i]`` is the area-weighted mean
    of the normals of the faces around vertex ``faces[f, i]`` that are within
    the crease angle of face ``f`` (the face itself always counts).
    """
    normals, double_area = face_normals(vertices, faces, zero_degenerate=True)
    areas = 0.5 * double_area
    m = len(faces)
    out = np.repeat(normals[:, None, :], 3, axis=1)
    if smooth_angle_deg <= 0.0 or m == 0:
        return out
    cos_limit = np.cos(np.deg2rad(smooth_angle_deg))
    corner_vertex = faces.reshape(-1)
    corner_face = np.repeat(np.arange(m), 3)
    order = np.argsort(corner_vertex, kind="stable")
    sv, sf = corner_vertex[order], corner_face[order]
    starts = np.flatnonzero(np.r_[True, sv[1:] != sv[:-1]])
    fan = np.diff(np.r_[starts, len(sv)])
    accum = np.zeros((3 * m, 3))
    # fans of the same size are processed together: (fans, size, size) pairs
    for size in np.unique(fan):
        if size > _MAX_FAN:
            continue
        first = starts[fan == size]
        idx = first[:, None] + np.arange(size)[None, :]  # (g, size) positions in the sorted corners
        fcs = sf[idx]  # faces of each fan
        nf = normals[fcs]  # (g, size, 3)
        agree = np.einsum("gik,gjk->gij", nf, nf) >= cos_limit
        weighted = nf * areas[fcs][:, :, None]
        accum[order[idx]] = np.einsum("gij,gjk->gik", agree, weighted)
    length = np.linalg.norm(accum, axis=1)
    smooth = accum / np.maximum(length, 1e-300)[:, None]
    smooth = smooth.reshape(m, 3, 3)
    ok = (length > 0).reshape(m, 3)
    out[ok] = smooth[ok]
    return out


def uniform_samples(
    vertices: np.ndarray,
    faces: np.ndarray,
    count: int,
    rng: np.random.Generator,
    smooth_angle_deg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area-weighted uniform points on the surface with their normals.

    vertices: (n, 3) float64; faces: (m, 3) int; count: number of points;
    smooth_angle_deg: crease angle of the interpolated normals (0 = face normals).
    Returns ((count, 3) float64 points, (count, 3) float64 unit outward normals,
    (count,) int64 triangle of each point).
    """
    normals, double_area = face_normals(vertices, faces, zero_degenerate=True)
    areas = 0.5 * double_area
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
    if smooth_angle_deg <= 0.0:
        return points, normals[tri], tri
    corners = corner_normals(vertices, faces, smooth_angle_deg)[tri]
    n = (1.0 - u - v)[:, None] * corners[:, 0] + u[:, None] * corners[:, 1] + v[:, None] * corners[:, 2]
    length = np.linalg.norm(n, axis=1)
    bad = length < 1e-12
    n[bad] = normals[tri[bad]]
    length[bad] = 1.0
    return points, n / length[:, None], tri


def sample_surface(shape: Shape, cfg: SamplingConfig, seed: int) -> Samples:
    """Even Poisson-disk samples of ``shape`` with outward unit normals from its triangles.

    Returns :class:`Samples` with exactly ``cfg.points`` points (k, 3) and
    normals (k, 3).  Same ``shape``, ``cfg`` and ``seed`` give identical output.
    """
    samples, _ = sample_surface_with_faces(shape, cfg, seed)
    return samples


def sample_surface_with_faces(shape: Shape, cfg: SamplingConfig, seed: int) -> tuple[Samples, np.ndarray]:
    """:func:`sample_surface` plus the (k,) int64 triangle each sample lies on."""
    rng = np.random.default_rng(seed)
    vertices = np.array(shape.vertices, dtype=np.float64)
    faces = np.array(shape.faces, dtype=np.int64)
    dense_points, dense_normals, dense_tri = uniform_samples(
        vertices, faces, cfg.points * cfg.oversample, rng, cfg.smooth_angle_deg
    )
    if cfg.oversample == 1:
        return Samples(points=dense_points, normals=dense_normals), dense_tri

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
    # the thinning keeps a subset of the dense points: find each one's source
    dist, source = cKDTree(dense_points).query(points)
    if float(dist.max()) > 1e-9:
        raise StageError("sampling", f"a thinned point is {dist.max():.3g} from every dense point")
    # the thinning copies the input normals; renormalise against float round-off
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    return Samples(points=points, normals=normals), dense_tri[source]
