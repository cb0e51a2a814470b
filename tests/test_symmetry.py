"""Reflection-plane detection and Type I / Type II symmetrisation (o3dcage.symmetry.detect)."""
from __future__ import annotations

import manifold3d as m3d
import numpy as np
import pytest

from o3dcage.coarse.build import build_coarse_cage
from o3dcage.config import SectionsConfig, SymmetryConfig, SymmetryMode
from o3dcage.errors import ConfigError
from o3dcage.records import NodeKind, Section, Skeleton
from o3dcage.sections.cut import cut_sections
from o3dcage.symmetry.detect import _match, _REFLECTIONS, detect_plane, reflect, symmetrize
from o3dcage.testing.analytic_shapes import capsule_solid
from o3dcage.testing.synth_cases import (
    cage_asymmetry, from_synth, manifold_shape, mirror_exact, section_asymmetry, square_section,
)

X_PLANE = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def mirrored():
    """An exactly mirror-symmetric T-pose (vertex for vertex) with its ground-truth skeleton."""
    from data_synth.character import tpose_character

    shape, skel, joints = from_synth(tpose_character())
    return mirror_exact(shape), skel, joints


@pytest.fixture(scope="module")
def lopsided_skeleton(mirrored):
    """The skeleton with its left half (x > 0.05) jittered by ~0.01: symmetric mesh, asymmetric skeleton."""
    _, skel, _ = mirrored
    rng = np.random.default_rng(1)
    nodes = np.array(skel.nodes)
    left = nodes[:, 0] > 0.05
    nodes[left] += rng.normal(scale=0.01, size=(int(left.sum()), 3))
    return Skeleton(nodes=nodes, radii=skel.radii, edges=skel.edges)


def test_detects_the_mirror_plane_of_an_exactly_symmetric_shape(mirrored):
    shape, _, _ = mirrored
    plane = detect_plane(shape, SymmetryConfig(), seed=0)
    assert plane is not None
    assert np.abs(plane - X_PLANE).max() < 1e-6
    again = detect_plane(shape, SymmetryConfig(), seed=0)
    assert np.array_equal(plane, again)


def test_no_plane_for_an_asymmetric_shape():
    parts = [
        capsule_solid((-0.6, -0.3, 0.1), (0.5, 0.2, -0.2), 0.15),
        capsule_solid((0.5, 0.2, -0.2), (0.3, 0.9, 0.4), 0.09),
        capsule_solid((-0.6, -0.3, 0.1), (-0.2, -0.5, 0.8), 0.22),
    ]
    shape, _ = manifold_shape(m3d.Manifold.batch_boolean(parts, m3d.OpType.Add))
    assert detect_plane(shape, SymmetryConfig(), seed=0) is None


def test_modes_off_and_plane(mirrored):
    shape, _, _ = mirrored
    assert detect_plane(shape, SymmetryConfig(mode=SymmetryMode.off), 0) is None
    p = detect_plane(shape, SymmetryConfig(mode=SymmetryMode.plane, plane=[0.0, 0.0, 2.0, 1.0]), 0)
    assert np.allclose(p, [0.0, 0.0, 1.0, 0.5])
    with pytest.raises(ConfigError):
        detect_plane(shape, SymmetryConfig(mode=SymmetryMode.plane, plane=None), 0)
    with pytest.raises(ConfigError):
        detect_plane(shape, SymmetryConfig(mode=SymmetryMode.plane, plane=[0.0, 0.0, 0.0, 1.0]), 0)


def test_sections_and_coarse_cage_symmetric_with_auto_not_with_off(mirrored, lopsided_skeleton):
    shape, _, joints = mirrored
    skel = lopsided_skeleton
    plane = detect_plane(shape, SymmetryConfig(), seed=0)
    raw = cut_sections(shape, skel, joints, SectionsConfig())
    sym = symmetrize(raw, plane, skel)  # as the pipeline calls it: no section leaves its branch
    assert section_asymmetry(raw, plane) > 1e-3  # symmetry=off: the jittered side shows
    assert section_asymmetry(sym, plane) <= 1e-6
    without = symmetrize(raw, plane)  # without the skeleton check: the same here
    assert max(np.abs(a.quad - b.quad).max() for a, b in zip(sym, without)) < 1e-12
    # nodes and kinds kept, order kept
    assert [s.node for s in sym] == [s.node for s in raw] and [s.kind for s in sym] == [s.kind for s in raw]
    cage_off = build_coarse_cage(shape, skel, raw).cage
    cage_on = build_coarse_cage(shape, skel, sym).cage
    assert cage_asymmetry(cage_off, plane) > 1e-3
    assert cage_asymmetry(cage_on, plane) <= 1e-6
    # symmetrising twice changes nothing
    twice = symmetrize(sym, plane)
    assert max(np.abs(a.quad - b.quad).max() for a, b in zip(sym, twice)) < 1e-12


def _section(quad, normal, origin=None, node=0):
    quad = np.asarray(quad, dtype=np.float64)
    return Section(node=node, kind=NodeKind.JOINT, origin=quad.mean(axis=0) if origin is None else origin,
                   normal=np.asarray(normal, dtype=np.float64), quad=quad)


def test_type_one_makes_a_crossed_section_self_symmetric():
    # a slightly skewed quad in the plane z = 0.3, crossed by x = 0
    quad = [[-0.21, -0.1, 0.3], [0.19, -0.12, 0.3], [0.2, 0.11, 0.3], [-0.18, 0.1, 0.3]]
    s = _section(quad, [0.05, 0.0, 1.0 / np.sqrt(1 + 0.05**2) * 1.0])
    out = symmetrize((s,), X_PLANE)[0]
    assert section_asymmetry((out,), X_PLANE) < 1e-12
    assert abs(out.normal @ X_PLANE[:3]) < 1e-12  # the plane now contains the symmetry normal
    assert np.allclose((out.quad - out.origin) @ out.normal, 0.0, atol=1e-12)
    # the paper's pairs: corner 0 <-> 1 and 2 <-> 3, P = midpoint of A' and B
    expected0 = 0.5 * (np.array(quad[0]) + reflect(np.array(quad[1]), X_PLANE))
    assert np.linalg.norm(out.quad[0][:2] - expected0[:2]) < 0.02


def test_type_two_pairs_become_exact_mirrors_with_averaged_geometry():
    rng = np.random.default_rng(0)
    base = np.array([[0.5, -0.1, -0.1], [0.5, 0.1, -0.1], [0.5, 0.1, 0.1], [0.5, -0.1, 0.1]])
    right = _section(base + rng.normal(scale=0.005, size=(4, 3)) * [0, 1, 1], [1.0, 0, 0])
    left_quad = reflect(base, X_PLANE)[[2, 3, 0, 1]] + rng.normal(scale=0.005, size=(4, 3)) * [0, 1, 1]
    left = _section(left_quad, [-1.0, 0, 0])
    a, b = symmetrize((right, left), X_PLANE)
    assert section_asymmetry((a, b), X_PLANE) < 1e-12
    # the result is the average: closer to the noise-free quad than either input
    err_in = max(np.abs(right.quad - base).max(), np.abs(left.quad - reflect(base, X_PLANE)[[2, 3, 0, 1]]).max())
    assert np.abs(a.quad - base).max() <= err_in + 1e-12
    assert np.allclose(b.quad, reflect(a.quad, X_PLANE)[[2, 3, 0, 1]], atol=1e-12)
    assert a.normal[0] > 0 and b.normal[0] < 0  # own orientations kept


def test_far_sections_are_left_alone():
    s = _section([[0.5, 0, 0], [0.6, 0, 0], [0.6, 0.1, 0], [0.5, 0.1, 0]], [0, 0, 1.0])
    out = symmetrize((s,), X_PLANE)[0]
    assert np.array_equal(out.quad, s.quad)
    assert symmetrize((s,), None)[0] is s


def test_nearest_vertex_ties_take_the_smallest_index():
    targets = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]])
    # point 0 is equidistant from targets 0 and 1; the rest are unambiguous
    points = np.array([[0.5, 0.5, 0.0], [0.0, 1.2, 0.0], [-1.2, 0.0, 0.0], [0.0, -1.2, 0.0]])
    assert _match(points, targets, _all_maps()) == (0, 1, 2, 3)  # the tie went to corner 0, not 1


def _all_maps():
    import itertools

    return tuple(itertools.permutations(range(4)))


def test_invalid_nearest_matching_falls_back_to_a_cycle_symmetry():
    targets = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]])
    points = targets[[0, 0, 2, 2]] * 1.01  # nearest matching is not a bijection
    perm = _match(points, targets, _REFLECTIONS)
    assert perm in _REFLECTIONS and len(set(perm)) == 4


def test_refine_ignores_closest_points_without_a_normal():
    """Closest points on a zero-area triangle come back with a NaN normal
    (a NaN row would break the least squares); they are
    left out of the fit and the mirror plane of a symmetric point set is found."""
    from o3dcage.symmetry.detect import _refine, reflect

    rng = np.random.default_rng(0)
    half = rng.uniform(0.1, 1.0, (400, 3))
    pts = np.concatenate([half, half * np.array([-1.0, 1.0, 1.0])])  # mirror plane x = 0

    class Closest:
        def points_normals(self, x):
            d = np.linalg.norm(x[:, None] - pts[None], axis=2)
            q = pts[np.argmin(d, axis=1)]
            m = np.tile([1.0, 0.0, 0.0], (len(x), 1))
            m[::7] = np.nan  # every seventh closest point lies on a degenerate triangle
            return q, m

    start = np.array([np.cos(0.05), np.sin(0.05), 0.0, 0.01])
    plane = _refine(pts, Closest(), start, iterations=6, point_steps=2)
    assert np.all(np.isfinite(plane))
    assert abs(abs(plane[0]) - 1.0) < 1e-3 and abs(plane[3]) < 1e-3
    assert np.allclose(np.sort(reflect(pts, plane), axis=0), np.sort(pts, axis=0), atol=1e-2)


def test_with_the_skeleton_no_section_is_symmetrised_off_its_branch():
    """A junction J with arms to A (right, up), B (left, slightly down) and D (left, up):
    the mirror image of A's arm section lies near B's, so Type II pairs them, and the
    average would put B's section nearer the J-D branch.  Given the skeleton, the pair
    stays as cut; without it, the sections move (and B's leaves its branch)."""
    from o3dcage.skeleton.paths import branch_paths, locate, node_branch_index

    nodes = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [-0.5, -0.1, 0.0], [-0.5, 0.4, 0.0]])
    skel = Skeleton(nodes=nodes, radii=np.full(4, 0.05), edges=np.array([[0, 1], [0, 2], [0, 3]]))

    raw = (
        square_section([0.2, 0.2, 0.0], [1.0, 1.0, 0.0], 0.2),
        square_section([-0.2, -0.04, 0.0], [-0.5, -0.1, 0.0], 0.2),
    )
    paths = branch_paths(skel)
    by_node = node_branch_index(paths, len(nodes))
    branch = [locate(paths, by_node, 0, s.origin)[0] for s in raw]
    loose = symmetrize(raw, X_PLANE)
    assert np.linalg.norm(loose[1].origin - raw[1].origin) > 0.1  # paired and averaged
    assert locate(paths, by_node, 0, loose[1].origin)[0] != branch[1]  # ... onto another branch
    kept = symmetrize(raw, X_PLANE, skel)
    assert [locate(paths, by_node, 0, s.origin)[0] for s in kept] == branch
    for a, b in zip(kept, raw):
        assert np.array_equal(a.quad, b.quad) and np.array_equal(a.origin, b.origin)


def test_a_type_one_section_keeps_its_origin_when_the_projection_would_leave_its_branch():
    """A wide section on the up-branch of a junction J at x = 0.25 crosses the plane x = 0
    (Type I).  Projecting its origin onto the plane would put it nearer J's branch
    across the plane; given the skeleton, the quad is still made symmetric but the
    origin stays on its branch."""
    from o3dcage.skeleton.paths import branch_paths, locate, node_branch_index

    nodes = np.array([[0.25, 0.0, 0.0], [0.25, 0.6, 0.0], [0.25, -0.6, 0.0], [-0.5, 0.0, 0.0]])
    skel = Skeleton(nodes=nodes, radii=np.full(4, 0.05), edges=np.array([[0, 1], [0, 2], [0, 3]]))
    origin = np.array([0.25, 0.15, 0.0])
    quad = origin + np.array([[0.4, 0.0, 0.1], [-0.35, 0.0, 0.1], [-0.35, 0.0, -0.1], [0.4, 0.0, -0.1]])
    raw = (Section(node=0, kind=NodeKind.JUNCTION_ARM, origin=origin, normal=np.array([0.0, 1.0, 0.0]), quad=quad),)
    paths = branch_paths(skel)
    by_node = node_branch_index(paths, len(nodes))
    branch = locate(paths, by_node, 0, origin)[0]
    loose = symmetrize(raw, X_PLANE)[0]
    assert abs(loose.origin[0]) < 1e-12 and locate(paths, by_node, 0, loose.origin)[0] != branch
    kept = symmetrize(raw, X_PLANE, skel)[0]
    assert locate(paths, by_node, 0, kept.origin)[0] == branch
    assert np.allclose(kept.origin, origin)
    assert np.array_equal(kept.quad, loose.quad)  # the symmetric quad all the same
    assert section_asymmetry((kept,), X_PLANE) <= 1e-12
