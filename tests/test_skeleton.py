"""Curve skeleton topology on built shapes, components, the CD-Con/HD-Con metric, real meshes."""
from __future__ import annotations

import manifold3d as m3d
import numpy as np
import pytest

from o3dcage.config import InputConfig, MedialConfig, SamplingConfig, SkeletonConfig
from o3dcage.errors import StageError
from o3dcage.medial.shrinking_ball import compute_medial_axis
from o3dcage.records import MedialAxis, Skeleton
from o3dcage.mesh.sampling import sample_surface
from o3dcage.skeleton.reeb import build_skeleton
from o3dcage.skeleton.metrics import skeleton_quality
from o3dcage.mesh.topology import face_components

from o3dcage.testing.analytic_shapes import capsule, capsule_solid, star, to_shape, torus
from tests.shared import shared_meshes

POINTS = 12000


def skeleton_of(shape, points: int = POINTS, seed: int = 0) -> Skeleton:
    samples = sample_surface(shape, SamplingConfig(points=points), seed=seed)
    medial = compute_medial_axis(shape, samples, MedialConfig())
    return build_skeleton(medial, shape, SkeletonConfig(), seed)


def cycle_rank(sk: Skeleton) -> int:
    return int(len(sk.edges) - len(sk.nodes) + sk.components().max() + 1)


def test_capsule_is_one_chain_with_two_leaves():
    shape, scale = capsule(length=2.0, radius=0.5)
    sk = skeleton_of(shape)
    assert len(sk.leaf_nodes) == 2 and len(sk.branch_nodes) == 0 and cycle_rank(sk) == 0
    # the leaves sit near the two ends of the axis, the chain on it
    ends = np.sort(sk.nodes[sk.leaf_nodes, 2])
    assert ends[0] < -0.7 / scale and ends[1] > 0.7 / scale
    off_axis = np.hypot(sk.nodes[:, 0], sk.nodes[:, 1])
    assert np.median(off_axis) < 0.02 * 0.5 / scale and off_axis.max() < 0.3 * 0.5 / scale


@pytest.mark.parametrize("k", [3, 4, 5, 6])
def test_star_has_one_junction_and_k_leaves(k):
    shape, _ = star(k)
    sk = skeleton_of(shape)
    assert len(sk.branch_nodes) == 1
    assert sk.degree[sk.branch_nodes[0]] == k
    assert len(sk.leaf_nodes) == k
    assert cycle_rank(sk) == 0
    # the junction is at the hub
    hub = shape.normalization.to_unit(np.zeros(3))
    assert np.linalg.norm(sk.nodes[sk.branch_nodes[0]] - hub) < 0.05


def test_torus_is_one_cycle_without_leaves():
    shape, scale = torus(major=1.0, minor=0.3)
    sk = skeleton_of(shape)
    assert cycle_rank(sk) == 1
    assert len(sk.leaf_nodes) == 0 and len(sk.branch_nodes) == 0
    rho = np.hypot(sk.nodes[:, 0], sk.nodes[:, 1])
    assert np.abs(rho - 1.0 / scale).max() < 0.3 * 0.3 / scale


def test_tpose_character_has_five_leaves():
    character = pytest.importorskip("data_synth.character")
    from o3dcage.mesh.shape import make_shape

    synth = character.tpose_character(0)
    shape = make_shape(synth.vertices, synth.faces, name="tpose")
    sk = skeleton_of(shape)
    assert len(sk.leaf_nodes) == 5
    assert cycle_rank(sk) == 0


def test_one_skeleton_component_per_surface_component():
    a = capsule_solid(np.zeros(3), np.array([0.0, 0.0, 2.0]), 0.4, 48)
    b = capsule_solid(np.array([2.0, 0.0, 0.0]), np.array([2.0, 0.0, 2.0]), 0.4, 48)
    shape, _ = to_shape(m3d.Manifold.batch_boolean([a, b], m3d.OpType.Add), "two")
    assert face_components(shape.faces).max() == 1
    sk = skeleton_of(shape, points=8000)
    labels = sk.components()
    assert labels.max() == 1
    # each component is a chain along its own capsule
    for c in (0, 1):
        x = sk.nodes[labels == c, 0]
        assert np.ptp(x) < 0.2
    assert len(sk.leaf_nodes) == 4 and len(sk.branch_nodes) == 0


def test_deterministic_and_radii_positive():
    shape, _ = star(3)
    samples = sample_surface(shape, SamplingConfig(points=6000), seed=0)
    medial = compute_medial_axis(shape, samples, MedialConfig())
    a = build_skeleton(medial, shape, SkeletonConfig(), 4)
    b = build_skeleton(medial, shape, SkeletonConfig(), 4)
    assert np.array_equal(a.nodes, b.nodes) and np.array_equal(a.edges, b.edges)
    assert np.all(a.radii > 0)


def test_no_medial_balls_is_an_error():
    shape, _ = capsule()
    empty = MedialAxis(centers=np.zeros((0, 3)), radii=np.zeros(0), contacts=np.zeros((0, 2), dtype=np.int32))
    with pytest.raises(StageError):
        build_skeleton(empty, shape, SkeletonConfig(), 0)


def test_quality_metric_tells_a_good_skeleton_from_a_bad_one():
    shape, scale = capsule(length=2.0, radius=0.5)
    z = np.linspace(-1.0, 1.0, 41) / scale
    nodes = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    edges = np.column_stack([np.arange(40), np.arange(1, 41)])
    good = Skeleton(nodes=nodes, radii=np.full(41, 0.5 / scale), edges=edges)
    thin = Skeleton(nodes=nodes, radii=np.full(41, 0.25 / scale), edges=edges)
    q_good = skeleton_quality(shape, good, n_points=5000)
    q_thin = skeleton_quality(shape, thin, n_points=5000)
    assert q_good["cd_con"] < 0.02 and q_good["hd_con"] < 0.07
    # halving the radii moves the sphere union 0.25/scale inside the surface
    assert q_thin["cd_con"] == pytest.approx(0.25 / scale, rel=0.15)
    assert q_thin["hd_con"] > q_good["hd_con"]


@pytest.mark.shared
def test_real_mesh_skeleton_components_and_quality():
    from o3dcage.mesh.shape import load_shape

    path = next((p for p in shared_meshes() if p.name == "vhacd_horse.off"), None)
    if path is None:
        pytest.skip("vhacd_horse.off not in ../shared/meshes")
    shape = load_shape(path, InputConfig())
    sk = skeleton_of(shape, points=20000)
    assert sk.components().max() == face_components(shape.faces).max()
    assert len(sk.leaf_nodes) >= 5  # four legs and the head at least
    q = skeleton_quality(shape, sk)
    assert q["cd_con"] < 0.04 and q["hd_con"] < 0.2
