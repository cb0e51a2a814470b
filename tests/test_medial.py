"""Shrinking-ball medial axis: analytic shapes, exactness of the tree search, denoising, errors."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from o3dcage.config import MedialConfig, MedialMethod, SamplingConfig
from o3dcage.errors import StageError
from o3dcage.medial.shrinking_ball import compute_medial_axis, initial_balls, shrink_balls, surface_area
from o3dcage.geometry.raycast import RayScene
from o3dcage.records import Shape
from o3dcage.mesh.sampling import sample_surface
from o3dcage.medial.surface_tree import SurfaceTree

from o3dcage.testing.analytic_shapes import box, capsule, sphere, star, torus

POINTS = 12000


def medial_of(shape: Shape, points: int = POINTS, **kw):
    samples = sample_surface(shape, SamplingConfig(points=points), seed=0)
    return samples, compute_medial_axis(shape, samples, MedialConfig(**kw))


def inside(shape: Shape, x: np.ndarray) -> np.ndarray:
    scene = RayScene(shape.vertices, shape.faces)
    d = np.tile(np.array([[0.3, 0.5, 0.81]]) / np.linalg.norm([0.3, 0.5, 0.81]), (len(x), 1))
    hits = scene.first_hits(x, d)
    return hits.hit & hits.backface


def test_sphere_centres_and_radii():
    shape, scale = sphere()
    _, medial = medial_of(shape)
    radius = 1.0 / scale
    assert len(medial.radii) > 0.5 * POINTS
    assert np.linalg.norm(medial.centers, axis=1).max() <= 0.02 * radius
    assert np.abs(medial.radii - radius).max() <= 0.02 * radius


def test_capsule_centres_on_axis_segment():
    shape, scale = capsule(length=2.0, radius=0.5)
    _, medial = medial_of(shape)
    radius, half = 0.5 / scale, 1.0 / scale
    c = medial.centers
    foot = np.zeros_like(c)
    foot[:, 2] = np.clip(c[:, 2], -half, half)
    assert np.linalg.norm(c - foot, axis=1).max() <= 0.01 * radius
    assert np.abs(medial.radii - radius).max() <= 0.02 * radius


def test_torus_centres_on_core_circle():
    shape, scale = torus(major=1.0, minor=0.3)
    _, medial = medial_of(shape)
    major, minor = 1.0 / scale, 0.3 / scale
    c = medial.centers
    off_core = np.hypot(np.hypot(c[:, 0], c[:, 1]) - major, c[:, 2])
    assert off_core.max() <= 0.02 * minor
    assert np.abs(medial.radii - minor).max() <= 0.02 * minor


def test_box_centres_on_medial_planes():
    shape, scale = box((2.0, 1.2, 0.8))
    samples, medial = medial_of(shape)
    half = np.array([1.0, 0.6, 0.4]) / scale
    c = medial.centers
    dist = np.sort(np.concatenate([half - c, half + c], axis=1), axis=1)
    # on a medial plane the two nearest faces are equally far
    gap = dist[:, 1] - dist[:, 0]
    spacing = np.sqrt(surface_area(shape) / len(samples.points))
    assert gap.max() <= 1.5 * spacing
    assert np.quantile(gap, 0.99) <= 0.5 * spacing
    # and the ball reaches exactly those faces
    assert np.abs(medial.radii - dist[:, 0]).max() <= 1.5 * spacing


def test_balls_are_empty_inside_and_well_separated():
    shape, _ = star(4)
    samples, medial = medial_of(shape)
    cfg = MedialConfig()
    d, _ = cKDTree(samples.points).query(medial.centers)
    # no sample deeper inside a ball than the depth tolerance (plus float slack)
    assert np.all(d >= medial.radii * (1.0 - 2.0 * cfg.tolerance) - 1e-9)
    assert inside(shape, medial.centers).all()
    a = samples.points[medial.contacts[:, 0]] - medial.centers
    b = samples.points[medial.contacts[:, 1]] - medial.centers
    cos = (a * b).sum(1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    assert np.all(cos <= np.cos(np.deg2rad(cfg.min_separation_deg)) + 1e-12)


def test_tree_search_is_exact():
    shape, _ = star(5)
    samples = sample_surface(shape, SamplingConfig(points=6000), seed=3)
    p, n = samples.points, samples.normals
    r0, valid, _ = initial_balls(shape, samples, 1e-6)
    idx = np.flatnonzero(valid)[::40]
    tree = SurfaceTree(p, n)
    r, contact, _ = tree.shrink(p[idx], -n[idx], r0[idx])
    for k, i in enumerate(idx.tolist()):
        d = p - p[i]
        depth = d @ -n[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            rq = np.where(depth > 0, (d * d).sum(1) / (2 * depth), np.inf)
        expected = min(rq.min(), r0[i])
        assert r[k] == pytest.approx(expected, rel=1e-9, abs=1e-12)
        if contact[k] >= 0:
            assert rq[contact[k]] == pytest.approx(r[k], rel=1e-9)


def test_sphere_is_not_a_trap_for_the_tree():
    """Near-equidistant samples: the shell bounds certify a sphere's balls almost at the root."""
    shape, _ = sphere()
    samples = sample_surface(shape, SamplingConfig(points=POINTS), seed=0)
    sphere_work = shrink_balls(shape, samples, MedialConfig()).work
    shape_c, _ = capsule()
    samples_c = sample_surface(shape_c, SamplingConfig(points=POINTS), seed=0)
    capsule_work = shrink_balls(shape_c, samples_c, MedialConfig()).work
    assert sphere_work <= capsule_work
    assert sphere_work / POINTS < 60


def test_tree_and_kdtree_methods_agree():
    shape, _ = capsule()
    samples = sample_surface(shape, SamplingConfig(points=4000), seed=0)
    a = shrink_balls(shape, samples, MedialConfig(method=MedialMethod.tree))
    b = shrink_balls(shape, samples, MedialConfig(method=MedialMethod.kdtree))
    both = a.valid & b.valid
    assert both.mean() > 0.95
    rel = np.abs(a.radius[both] / b.radius[both] - 1.0)
    assert np.median(rel) < 0.005 and np.quantile(rel, 0.95) < 0.02


def test_deterministic():
    shape, _ = star(3)
    samples = sample_surface(shape, SamplingConfig(points=4000), seed=0)
    m1 = compute_medial_axis(shape, samples, MedialConfig())
    m2 = compute_medial_axis(shape, samples, MedialConfig(workers=1))
    assert np.array_equal(m1.centers, m2.centers) and np.array_equal(m1.contacts, m2.contacts)


def test_inside_out_shape_gives_no_balls():
    shape, _ = sphere(segments=32)
    flipped = Shape(vertices=shape.vertices, faces=shape.faces[:, ::-1], normalization=shape.normalization)
    samples = sample_surface(flipped, SamplingConfig(points=2000), seed=0)
    with pytest.raises(StageError, match="no medial ball"):
        compute_medial_axis(flipped, samples, MedialConfig())
