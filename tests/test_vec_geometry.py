"""The small vector helpers: the same numbers as the general numpy / pairwise forms."""
import numpy as np

from o3dcage.geometry.tridist import point_triangle_distance, point_triangle_pairs
from o3dcage.geometry.vec3 import cross


def test_cross_is_numpy_cross_bit_for_bit_and_broadcasts():
    rng = np.random.default_rng(7)
    for shape in [(1, 3), (50, 3), (4, 9, 3)]:
        a, b = rng.normal(size=shape), rng.normal(size=shape)
        assert np.array_equal(cross(a, b), np.cross(a, b))
    a, b = rng.normal(size=(6, 1, 3)), rng.normal(size=(1, 5, 3))
    assert cross(a, b).shape == (6, 5, 3)
    assert np.array_equal(cross(a, b), np.cross(a, b))
    # orthogonal to both factors, length |a||b| sin
    c = cross(a, b)
    assert np.allclose(np.einsum("ijd,ijd->ij", c, np.broadcast_to(a, c.shape)), 0.0, atol=1e-12)


def test_point_triangle_pairs_is_the_diagonal_of_the_all_pairs_distance():
    rng = np.random.default_rng(3)
    tri = rng.normal(size=(40, 3, 3))
    tri[5] = [[0, 0, 0], [1, 0, 0], [2, 0, 0]]  # degenerate: a segment
    pts = rng.normal(size=(40, 3)) * 2.0
    pts[7] = tri[7].mean(axis=0)  # on the triangle: distance 0
    pairs = point_triangle_pairs(pts, tri)
    assert np.allclose(pairs, np.diag(point_triangle_distance(pts, tri)), rtol=0, atol=1e-12)
    assert pairs[7] < 1e-12
    # the distance to the segment triangle is the distance to the segment [0, 2] on x
    p = pts[5]
    nearest = np.array([np.clip(p[0], 0.0, 2.0), 0.0, 0.0])
    assert abs(pairs[5] - np.linalg.norm(p - nearest)) < 1e-12
    assert point_triangle_pairs(np.zeros((0, 3)), np.zeros((0, 3, 3))).shape == (0,)


def test_greedy_normal_groups_match_the_one_by_one_greedy():
    """support_planes' facet grouping, vectorised per group, against the plain loop."""
    from o3dcage.inflate.parts import _greedy_groups

    rng = np.random.default_rng(11)
    for trial in range(20):
        n = rng.normal(size=(int(rng.integers(1, 200)), 3))
        if trial % 2:  # clustered normals, as on a hull with near-coplanar facets
            n = np.repeat(n[:8], 25, axis=0)[: len(n)] + 0.05 * rng.normal(size=(len(n), 3))
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        order = rng.permutation(len(n))
        cos = float(np.cos(np.deg2rad(rng.uniform(5.0, 40.0))))
        reps, expect = [], np.full(len(n), -1)
        for i in order:
            if reps:
                dots = n[reps] @ n[i]
                j = int(np.argmax(dots))
                if dots[j] >= cos:
                    expect[i] = j
                    continue
            expect[i] = len(reps)
            reps.append(i)
        got = _greedy_groups(n, order, cos)
        assert np.array_equal(got, expect)
        # every member is within the angle of its group's first normal
        first = n[np.array(reps)][got]
        assert np.all(np.einsum("kd,kd->k", first, n) >= cos - 1e-12)


def test_compiled_pair_test_equals_the_vectorised_reference():
    """intersect's kernel (pair by pair, first separating axis stops) gives
    exactly the answers of the eleven-axis test vectorised in numpy
    (tests/reference/sat.py) on random, vertex-sharing, coplanar, touching,
    near-coplanar and degenerate pairs, for several eps."""
    from tests.reference.sat import pairs_intersect, random_pairs

    from o3dcage.geometry.intersect import triangle_pairs_intersect

    k = 6000
    a, b, _ = random_pairs(k, 11, scale=0.4, share=0.3, flat=0.15, degenerate=0.0)
    rng = np.random.default_rng(12)
    tilt = rng.random(k) < 0.05  # nearly coplanar: within and just outside the parallel test
    b[tilt, :, 2] = rng.choice([1e-13, 1e-7], size=(int(tilt.sum()), 1)) * rng.normal(size=(int(tilt.sum()), 3))
    degenerate = rng.random(k) < 0.03
    b[degenerate, 2] = b[degenerate, 1]
    a[rng.random(k) < 0.01] = 0.0  # a point
    for eps in (0.0, 1e-9, 1e-3, 0.1):
        got = triangle_pairs_intersect(a, b, eps)
        want = pairs_intersect(a, b, eps)
        assert got.dtype == bool and got.shape == (k,)
        assert 0 < want.sum() < k
        assert np.array_equal(got, want)
    assert triangle_pairs_intersect(np.zeros((0, 3, 3)), np.zeros((0, 3, 3)), 1e-9).shape == (0,)
    # a corner that is not a number crosses nothing, as in the vectorised form
    a[:5, 0, 0] = np.nan
    assert np.array_equal(triangle_pairs_intersect(a[:50], b[:50], 1e-9), pairs_intersect(a[:50], b[:50], 1e-9))
    assert not triangle_pairs_intersect(a[:5], b[:5], 1e-9).any()


def test_compiled_point_triangle_distances_equal_the_vectorised_reference():
    """tridist's kernels give the vectorised numpy distances
    (tests/reference/tridist.py) in every Voronoi region and on degenerate
    triangles (a segment, a point): to the last bit on this numpy (the kernel
    sums three products in einsum's order), to 1e-12 in any case."""
    from tests.reference import tridist as ref

    rng = np.random.default_rng(4)
    tri = rng.normal(size=(60, 3, 3))
    tri[50:55, 2] = tri[50:55, 1]  # segments
    tri[55:] = tri[55:, :1]  # points
    pts = np.concatenate([rng.normal(scale=2.0, size=(300, 3)), tri[:20].mean(axis=1), tri[:20, 0]])
    got = point_triangle_distance(pts, tri)
    want = ref.point_triangle_distance(pts, tri)
    assert got.shape == (len(pts), len(tri))
    assert np.allclose(got, want, rtol=0, atol=1e-12)
    q = rng.normal(size=(500, 3))
    t = tri[rng.integers(0, len(tri), 500)]
    assert np.allclose(point_triangle_pairs(q, t), ref.point_triangle_pairs(q, t), rtol=0, atol=1e-12)
    # against dense sampling of the triangles: the distances are the true ones
    u, v = np.meshgrid(np.linspace(0, 1, 201), np.linspace(0, 1, 201))
    inside = u + v <= 1
    for j in (0, 7, 51, 57):
        a, b, c = tri[j]
        samples = a + u[inside][:, None] * (b - a) + v[inside][:, None] * (c - a)
        brute = np.linalg.norm(pts[:50, None] - samples[None], axis=2).min(axis=1)
        assert np.all(got[:50, j] <= brute + 1e-12) and np.all(brute - got[:50, j] <= 0.02)
    assert point_triangle_distance(np.zeros((0, 3)), tri).shape == (0, 60)
    assert point_triangle_pairs(np.zeros((0, 3)), np.zeros((0, 3, 3))).shape == (0,)
