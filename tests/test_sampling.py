"""Dense surface sampling: count, determinism, on-surface points, outward normals, evenness."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from o3dcage.config import SamplingConfig
from o3dcage.errors import ConfigError
from o3dcage.geometry.normals import face_normals
from o3dcage.mesh.sampling import corner_normals, sample_surface, sample_surface_with_faces

from o3dcage.testing.analytic_shapes import box, sphere, star


@pytest.fixture(scope="module")
def star_shape():
    return star(4)[0]


def test_exact_count_and_determinism(star_shape):
    cfg = SamplingConfig(points=3000, oversample=3)
    a = sample_surface(star_shape, cfg, seed=5)
    b = sample_surface(star_shape, cfg, seed=5)
    c = sample_surface(star_shape, cfg, seed=6)
    assert a.points.shape == (3000, 3) and a.normals.shape == (3000, 3)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.normals, b.normals)
    assert not np.array_equal(a.points, c.points)


def test_points_lie_on_their_triangles_and_normals_point_out(star_shape):
    cfg = SamplingConfig(points=3000, oversample=2, smooth_angle_deg=30.0)
    samples, tri = sample_surface_with_faces(star_shape, cfg, seed=0)
    v, f = star_shape.vertices, star_shape.faces
    a, b, c = (v[f[tri, i]] for i in range(3))
    # barycentric coordinates of each point in its triangle
    e1, e2, w = b - a, c - a, samples.points - a
    d11, d12, d22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    w1, w2 = (w * e1).sum(1), (w * e2).sum(1)
    den = d11 * d22 - d12**2
    s = (d22 * w1 - d12 * w2) / den
    t = (d11 * w2 - d12 * w1) / den
    assert np.all(s >= -1e-9) and np.all(t >= -1e-9) and np.all(s + t <= 1 + 1e-9)
    fn, _ = face_normals(v, f, zero_degenerate=True)
    plane = np.abs(((samples.points - a) * fn[tri]).sum(1))
    assert plane.max() < 1e-9
    assert np.allclose(np.linalg.norm(samples.normals, axis=1), 1.0)
    # interpolated normals stay within the crease angle of their triangle's normal
    cosine = (samples.normals * fn[tri]).sum(1)
    assert cosine.min() > np.cos(np.deg2rad(30.0)) - 1e-9


def test_poisson_thinning_spreads_points_evenly(star_shape):
    samples = sample_surface(star_shape, SamplingConfig(points=4000, oversample=3), seed=1)
    d, _ = cKDTree(samples.points).query(samples.points, k=2)
    nn = d[:, 1]
    # uniform random points would have many near-coincident pairs; the thinned cloud has none
    assert nn.min() > 0.5 * nn.mean()


def test_smooth_normals_follow_a_faceted_sphere():
    shape, _ = sphere(segments=48)
    radial = lambda s: (s.normals * s.points / np.linalg.norm(s.points, axis=1, keepdims=True)).sum(1)
    smooth = sample_surface(shape, SamplingConfig(points=3000, oversample=2, smooth_angle_deg=30.0), 0)
    flat = sample_surface(shape, SamplingConfig(points=3000, oversample=2, smooth_angle_deg=0.0), 0)
    err_smooth = np.degrees(np.arccos(np.clip(radial(smooth), -1, 1))).max()
    err_flat = np.degrees(np.arccos(np.clip(radial(flat), -1, 1))).max()
    assert err_smooth < 1.5 < err_flat


def test_sharp_edges_keep_face_normals():
    shape, _ = box()
    samples = sample_surface(shape, SamplingConfig(points=3000, oversample=2, smooth_angle_deg=30.0), 0)
    # every normal of a box is one of the six axis directions
    assert np.allclose(np.abs(samples.normals).max(axis=1), 1.0)
    corners = corner_normals(shape.vertices, shape.faces, 0.0)
    fn, _ = face_normals(shape.vertices, shape.faces, zero_degenerate=True)
    assert np.allclose(corners, fn[:, None, :])


def test_invalid_counts_are_refused_by_the_config():
    with pytest.raises(ConfigError, match="sampling.points"):
        SamplingConfig(points=0)
    with pytest.raises(ConfigError, match="sampling.oversample"):
        SamplingConfig(oversample=0)
