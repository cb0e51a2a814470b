"""Cage inflation: Eq. 3-5 pieces, the repair loop, the fallbacks and the guarantee."""
from __future__ import annotations

from itertools import combinations

import manifold3d as m3d
import numpy as np
import pytest

from o3dcage.inflate.anchors import anchor_offsets, face_support, nearest_face_pairs
from o3dcage.inflate.clean import tidy_cage, triangle_heights, weld_close_vertices
from o3dcage.inflate.solve import face_frames, incident_table, project_feasible, solve_planes
from o3dcage.config import (
    CleanConfig,
    Eq5Config,
    InflateConfig,
    InflateMethod,
    ShrinkConfig,
    SupportMode,
    VerifyConfig,
)
from o3dcage.inflate.driver import inflate_cage
from o3dcage.geometry.manifold_ops import from_manifold
from o3dcage.mesh.surface_points import surface_points
from o3dcage.records import Cage, Normalization, Shape
from o3dcage.testing.simple_coarse import hull_coarse, part_boxes_coarse, vertex_labels_from_faces
from o3dcage.inflate.probe import MeshProbe, cage_self_crossings
from o3dcage.verify.checks import verify_arrays


def _unit_shape(manifold: m3d.Manifold, name: str) -> Shape:
    v, f = from_manifold(manifold)
    center = 0.5 * (v.max(axis=0) + v.min(axis=0))
    scale = float(np.linalg.norm(v - center, axis=1).max())
    norm = Normalization(center=center, scale=scale)
    return Shape(vertices=norm.to_unit(v), faces=f, normalization=norm, name=name)


@pytest.fixture(scope="module")
def blob() -> Shape:
    """A smooth convex-ish solid: an ellipsoid."""
    return _unit_shape(m3d.Manifold.sphere(1.0, 48).scale((1.0, 0.6, 0.45)), "ellipsoid")


@pytest.fixture(scope="module")
def dumbbell() -> Shape:
    """Two balls on a bar: concave, one part per ball for the box fixture."""
    a = m3d.Manifold.sphere(0.5, 32).translate((-1.0, 0.0, 0.0))
    b = m3d.Manifold.sphere(0.5, 32).translate((1.0, 0.0, 0.0))
    bar = m3d.Manifold.cylinder(2.0, 0.2, 0.2, 24).rotate((0.0, 90.0, 0.0)).translate((-1.0, 0.0, 0.0))
    return _unit_shape(a + b + bar, "dumbbell")


@pytest.fixture(scope="module")
def character():
    from data_synth.character import tpose_character

    synth = tpose_character(0)
    norm = synth.normalization()
    shape = Shape(vertices=norm.to_unit(synth.vertices), faces=synth.faces, normalization=norm, name="tpose")
    labels = vertex_labels_from_faces(synth.faces, synth.face_part, len(synth.vertices))
    return shape, labels


def _check(shape: Shape, result) -> None:
    """The guarantee: ok means watertight, enclosing, no crossings — re-measured."""
    v = result.verification
    again = verify_arrays(shape.vertices, shape.faces, result.cage.vertices, result.cage.faces, VerifyConfig())
    assert again.ok == v.ok
    assert v.ok, (result.stats.get("method"), v.to_dict())
    assert len(cage_self_crossings(result.cage.vertices, result.cage.faces)) == 0
    assert v.volume_ratio > 1.0


# ---------------------------------------------------------------- solver pieces


def test_project_feasible_is_the_exact_nearest_point():
    rng = np.random.default_rng(3)
    c, k = 40, 6
    normals = rng.normal(size=(c * k, 3))
    normals[:, 2] = np.abs(normals[:, 2]) + 0.5  # a common outward cone: always feasible
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = rng.uniform(-0.2, 0.5, size=c * k)
    table = np.arange(c * k).reshape(c, k)
    x0 = rng.normal(scale=0.3, size=(c, 3))
    x, viol = project_feasible(x0, table, normals, offsets, 1e-12)
    assert np.all(viol == 0)
    slack = np.einsum("ckd,cd->ck", normals[table], x) - offsets[table]
    assert slack.min() > -1e-9
    # brute force: the nearest feasible point among all active sets of <= 3 planes
    for i in range(c):
        best = np.inf
        a_all, b_all = normals[table[i]], offsets[table[i]]
        for size in (0, 1, 2, 3):
            for s in combinations(range(k), size):
                a, b = a_all[list(s)], b_all[list(s)]
                if size == 0:
                    y = x0[i]
                else:
                    g = a @ a.T
                    if abs(np.linalg.det(g)) < 1e-10:
                        continue
                    y = x0[i] - a.T @ np.linalg.solve(g, a @ x0[i] - b)
                if np.all(a_all @ y - b_all >= -1e-9):
                    best = min(best, float(np.linalg.norm(y - x0[i])))
        assert np.linalg.norm(x[i] - x0[i]) == pytest.approx(best, abs=1e-9)


def test_solve_planes_moves_a_cube_onto_its_offset_planes():
    v, f = from_manifold(m3d.Manifold.cube((1.0, 1.0, 1.0), True))
    normals, centroids, _ = face_frames(v, f)
    offsets = np.einsum("fd,fd->f", normals, centroids) + 0.1
    x = solve_planes(v, f, normals, offsets, lambda_normal=0.1, plane_weight=1e6)
    x, viol = project_feasible(x, incident_table(f, len(v)), normals, offsets, 1e-12)
    assert np.all(viol == 0)
    # every corner of the cube moves out to (+-0.6, +-0.6, +-0.6)
    assert np.allclose(np.abs(x), 0.6, atol=1e-4)


def test_anchor_offsets_follow_eq4():
    normals = np.array([[0.0, 0.0, 1.0]] * 3)
    centroids = np.zeros((3, 3))
    support = np.array([0.3, -0.3, -np.inf])  # outside, inside, no points
    d = anchor_offsets(normals, centroids, support, 0.05)
    assert d == pytest.approx([0.35, 0.0, 0.0])  # P_f + Δd; g_t; g_t
    d_in = anchor_offsets(normals, centroids, support, 0.05, inward=True)
    assert d_in[:2] == pytest.approx([0.35, -0.25])


def test_face_support_with_pairs_and_parts():
    normals = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    points = np.array([[2.0, 0.0, 0.0], [0.0, 5.0, 0.0], [3.0, 1.0, 0.0]])
    pairs = np.array([[1, 2], [0, 0], [1, 1]])
    sup = face_support(normals, np.array([0, 0]), [np.zeros((0, 3))], points, pairs)
    assert sup == pytest.approx([2.0, 5.0])
    sup_part = face_support(normals, np.array([0, 0]), [points], None, None)
    assert sup_part == pytest.approx([3.0, 5.0])


def test_nearest_face_pairs_gives_vertex_regions_to_all_faces():
    v, f = from_manifold(m3d.Manifold.cube((1.0, 1.0, 1.0), True))
    corner = np.array([[1.0, 1.0, 1.0]])  # beyond the (+,+,+) corner
    pairs = nearest_face_pairs(v, f, corner)
    normals, _, _ = face_frames(v, f)
    hit = normals[pairs[:, 0]]
    # the faces around the corner: normals +x, +y and +z all present
    for axis in range(3):
        assert np.any(hit[:, axis] > 0.99)


def test_surface_points_cover_long_triangles():
    v = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1.0, 0], [0.0, 0, 1.0]])
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    pts, part = surface_points(v, f, np.zeros(4, dtype=np.int64), 0.1)
    assert len(pts) > 4 and np.allclose(pts[:4], v) and np.all(part == 0)
    # every point lies on the tetrahedron's surface
    on_face = np.isclose(pts.min(axis=1), 0.0) | np.isclose(pts.sum(axis=1), 1.0)
    assert np.all(on_face)


def test_weld_and_tidy_remove_degenerate_triangles():
    v, f = from_manifold(m3d.Manifold.cube((1.0, 1.0, 1.0), True))
    # split one edge with a vertex 1e-9 from an endpoint: two slivers appear
    a, b = f[0][0], f[0][1]
    extra = v[a] + 1e-9 * (v[b] - v[a])
    v2 = np.vstack([v, extra])
    faces = []
    for tri in f.tolist():
        s = set(tri)
        if {a, b} <= s:
            i = tri.index(a)
            j = tri.index(b)
            t1, t2 = list(tri), list(tri)
            t1[j] = len(v)
            t2[i] = len(v)
            faces += [t1, t2]
        else:
            faces.append(tri)
    f2 = np.array(faces)
    assert triangle_heights(v2, f2).min() < 1e-8
    welded = weld_close_vertices(v2, f2, np.zeros(len(f2), dtype=np.int32), 1e-6)
    assert welded is not None and len(welded.faces) == len(f)
    tidy = tidy_cage(Cage.unlabelled(v2, f2), 1e-6)
    assert triangle_heights(tidy.vertices, tidy.faces).min() > 1e-3


def test_probe_finds_what_pokes_out(blob):
    probe = MeshProbe(blob.vertices, blob.faces)
    inner = hull_coarse(blob, points=30, shrink=0.9).cage  # wholly inside the mesh
    found = probe.offenders(inner.vertices, inner.faces)
    assert found.outside_points == len(blob.vertices) and found.mesh_edge_hits == 0
    crossing = hull_coarse(blob, points=30, shrink=1.05).cage  # partly outside
    found = probe.offenders(crossing.vertices, crossing.faces)
    assert 0 < found.outside_points < len(blob.vertices) and found.mesh_edge_hits > 0
    assert len(found.faces) == len(found.points) and found.faces.max() < len(crossing.faces)


# ------------------------------------------------------------------ inflation


def test_eq5_encloses_a_convex_shape(blob):
    coarse = hull_coarse(blob, points=40, shrink=0.85)
    cfg = InflateConfig(methods=[InflateMethod.eq5], compete=[])
    result = inflate_cage(blob, coarse, cfg, VerifyConfig())
    _check(blob, result)
    assert result.verification.faces <= len(coarse.cage.faces)
    assert result.verification.volume_ratio < 1.6


@pytest.mark.parametrize("support", list(SupportMode))
def test_support_modes_all_enclose(blob, support):
    """The eq5 cage (the only method that reads the support mode) encloses with every mode."""
    coarse = hull_coarse(blob, points=30, shrink=0.9)
    cfg = InflateConfig(methods=[InflateMethod.eq5], compete=[], eq5=Eq5Config(support=support))
    result = inflate_cage(blob, coarse, cfg, VerifyConfig())
    _check(blob, result)
    assert result.verification.faces <= len(coarse.cage.faces)


def test_support_modes_bound_the_faces_differently(blob):
    """The whole part M' (the paper) bounds a face by every point of its part, the
    nearest modes by the points nearest to it: the eq5 cages differ, and the part
    mode starts without (face, point) pairs (only its repairs add them)."""
    coarse = hull_coarse(blob, points=30, shrink=0.9)
    results = {
        mode: inflate_cage(blob, coarse, InflateConfig(methods=[InflateMethod.eq5], compete=[], repair_budget=0,
                                                       eq5=Eq5Config(support=mode)), VerifyConfig())
        for mode in (SupportMode.part, SupportMode.nearest)
    }
    part, nearest = results[SupportMode.part], results[SupportMode.nearest]
    assert part.stats["eq5"]["support_pairs"] == 0 < nearest.stats["eq5"]["support_pairs"]
    assert not np.array_equal(part.cage.vertices, nearest.cage.vertices)


def test_delta_sweep_tightens_while_enclosing(blob):
    coarse = hull_coarse(blob, points=40, shrink=0.85)
    ratios = []
    for delta in (0.02, 0.01, 0.004, 0.001):
        cfg = InflateConfig(delta=delta, methods=[InflateMethod.eq5], compete=[])
        result = inflate_cage(blob, coarse, cfg, VerifyConfig())
        _check(blob, result)
        ratios.append(result.verification.volume_ratio)
    assert all(a > b for a, b in zip(ratios, ratios[1:])), ratios


@pytest.mark.parametrize("method", list(InflateMethod))
def test_every_method_on_a_two_part_shape(dumbbell, method):
    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    # eq5 may fold and the dumbbell is too fine for mesh: parts backs them up
    methods = [method] if method not in (InflateMethod.eq5, InflateMethod.mesh) else [method, InflateMethod.parts]
    # the hull is tested as built (shrinking it makes it non-convex)
    sweeps = 0 if method is InflateMethod.hull else ShrinkConfig().sweeps
    cfg = InflateConfig(methods=methods, shrink=ShrinkConfig(sweeps=sweeps), compete=[], max_faces=100000)
    result = inflate_cage(dumbbell, coarse, cfg, VerifyConfig())
    _check(dumbbell, result)
    if method is InflateMethod.hull:
        # the last resort is convex: every mesh point on the inner side of every face plane
        n, g, _ = face_frames(result.cage.vertices, result.cage.faces)
        side = np.einsum("pfd,fd->pf", dumbbell.vertices[:, None, :] - g[None], n)
        assert side.max() < 1e-9


def test_articulated_character_is_enclosed(character):
    shape, labels = character
    coarse = part_boxes_coarse(shape, labels, minor_shrink=0.6, major_grow=1.2, simplify=0.001)
    result = inflate_cage(shape, coarse, InflateConfig(), VerifyConfig())
    _check(shape, result)
    # every method tried reports its facts; the returned cage is the method's that verified best
    tried = [m.value for m in InflateMethod if m.value in result.stats]
    assert result.stats["method"] in tried
    best = result.stats[result.stats["method"]]
    assert best["ok"] and best["volume_ratio"] == result.verification.volume_ratio
    assert all(result.stats[m]["volume_ratio"] >= best["volume_ratio"] for m in tried if result.stats[m]["ok"])


def test_failure_is_reported_not_hidden(dumbbell):
    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    # eq5 without repair and with the faces pulled onto the supports (inward, Δd = 0)
    cfg = InflateConfig(methods=[InflateMethod.eq5], repair_budget=0, delta=0.0, inward=True,
                        clean=CleanConfig(coarse_simplify=0.0), compete=[])
    result = inflate_cage(dumbbell, coarse, cfg, VerifyConfig())
    again = verify_arrays(dumbbell.vertices, dumbbell.faces, result.cage.vertices, result.cage.faces, VerifyConfig())
    assert result.verification.ok == again.ok
    assert result.stats["eq5"]["ok"] == result.verification.ok


def test_decimation_keeps_the_cage_enclosing(dumbbell):
    from o3dcage.inflate.decimate import decimate_enclosing
    from o3dcage.geometry.manifold_ops import to_manifold

    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    cfg = InflateConfig(methods=[InflateMethod.parts], max_faces=100000)
    fine = inflate_cage(dumbbell, coarse, cfg, VerifyConfig()).cage
    decimated = decimate_enclosing(fine.vertices, fine.faces, 60)
    v, f = decimated.vertices, decimated.faces
    assert len(f) < len(fine.faces) and decimated.facts.collapses > 0
    # the decimated cage contains the one it came from, and it is a valid cage
    assert (to_manifold(fine.vertices, fine.faces) - to_manifold(v, f)).volume() <= 1e-9
    check = verify_arrays(dumbbell.vertices, dumbbell.faces, v, f, VerifyConfig())
    assert check.ok


def test_deterministic(blob):
    coarse = hull_coarse(blob, points=30, shrink=0.9)
    a = inflate_cage(blob, coarse, InflateConfig(), VerifyConfig())
    b = inflate_cage(blob, coarse, InflateConfig(), VerifyConfig())
    assert np.array_equal(a.cage.vertices, b.cage.vertices)
    assert np.array_equal(a.cage.faces, b.cage.faces)


# ------------------------------------------------------- decimation, shrink, weld


def test_compiled_candidates_equal_the_vectorised_reference():
    """collapse_candidates (a per-edge kernel) gives the positions and costs of
    the numpy form vectorised over edges (tests/collapse_reference.py) on a cage
    with vertices of degree 3 to 20."""
    import open3d as o3d
    from tests.reference.collapse import candidates as _candidates

    from o3dcage.inflate.decimate import collapse_candidates, face_normals
    from o3dcage.mesh.topology import undirected_edges

    sphere = o3d.geometry.TriangleMesh.create_sphere(radius=1.0, resolution=10)  # poles of degree 20
    v = np.asarray(sphere.vertices, dtype=np.float64) * np.array([1.0, 0.7, 1.3])
    f = np.asarray(sphere.triangles, dtype=np.int64)
    table = incident_table(f, len(v))
    degree = (table >= 0).sum(axis=1)
    assert degree.min() <= 6 and degree.max() >= 13  # several groups
    normals, _ = face_normals(v, f)
    edges, _, _ = undirected_edges(f)
    pos, cost = collapse_candidates(v, f, edges, table, normals, 1e-4)
    ref_pos, ref_cost = _candidates(v, f, edges, table, normals, 1e-4)
    assert np.array_equal(np.isfinite(cost), np.isfinite(ref_cost)) and np.isfinite(cost).sum() > len(edges) // 2
    ok = np.isfinite(cost)
    assert np.allclose(pos[ok], ref_pos[ok], rtol=0, atol=1e-10)
    assert np.allclose(cost[ok], ref_cost[ok], rtol=0, atol=1e-12)
    assert len(collapse_candidates(v, f, edges[:0], table, normals, 1e-4)[0]) == 0


def test_face_terms_are_planes_cone_volumes_and_their_gradients():
    """FaceTerms: every corner lies on its face's plane offset, the cone volumes sum to the
    enclosed volume, and corner_cross[f, k] . corner k is six times the cone volume."""
    import open3d as o3d

    from o3dcage.inflate.decimate import FaceTerms, face_normals, star_volume

    box = o3d.geometry.TriangleMesh.create_box(1.0, 2.0, 3.0)
    v = np.asarray(box.vertices, dtype=np.float64) + np.array([0.3, -0.2, 0.1])  # off the origin
    f = np.asarray(box.triangles, dtype=np.int64)
    normals, _ = face_normals(v, f)
    terms = FaceTerms(v, f, normals)
    for k in range(3):
        np.testing.assert_allclose(np.einsum("md,md->m", normals, v[f[:, k]]), terms.offset, atol=1e-12)
        np.testing.assert_allclose(np.einsum("md,md->m", terms.corner_cross[:, k], v[f[:, k]]) / 6.0, terms.volume,
                                   atol=1e-12)
    assert terms.volume.sum() == pytest.approx(6.0, abs=1e-12)
    sid = np.array([[0, 1, 2, 2], [3, 4, 0, 0]])
    valid = np.array([[True, True, True, False], [True, True, True, True]])  # a repeated face counts once
    np.testing.assert_array_equal(star_volume(v, f, sid, valid, terms.volume), star_volume(v, f, sid, valid))
    np.testing.assert_allclose(star_volume(v, f, sid, valid), [terms.volume[[0, 1, 2]].sum(), terms.volume[[3, 4, 0]].sum()])


def test_mesh_side_near_points_and_edges_hold_every_point_and_edge_in_the_boxes(dumbbell):
    from o3dcage.inflate.shrink import MeshSide

    mv, mf = np.asarray(dumbbell.vertices), np.asarray(dumbbell.faces)
    side = MeshSide(mv, mf, mv)
    rng = np.random.default_rng(5)
    lo = rng.uniform(mv.min(axis=0), mv.max(axis=0), (6, 3))
    hi = lo + 0.1
    points, edges = side.near_points(lo, hi), side.near_edges(lo, hi)
    inside = np.any(np.all((mv[:, None] >= lo[None]) & (mv[:, None] <= hi[None]), axis=2), axis=1)
    assert inside.sum() > 0 and set(np.flatnonzero(inside)) <= set(points.tolist())
    assert len(points) < len(mv)  # local
    # an edge with a sample point in a box is among the edges
    a, b = mv[side.edges[:, 0]], mv[side.edges[:, 1]]
    t = np.linspace(0, 1, 9)[None, :, None]
    samples = a[:, None] + t * (b - a)[:, None]  # (e, 9, 3)
    meets = np.any(np.all((samples[:, :, None] >= lo[None, None]) & (samples[:, :, None] <= hi[None, None]), axis=3),
                   axis=(1, 2))
    assert meets.sum() > 0 and set(np.flatnonzero(meets)) <= set(edges.tolist())


def test_mesh_side_near_edges_are_exactly_the_edges_whose_boxes_meet_a_box(dumbbell):
    """The grid only picks candidates: the edges returned are exactly those whose
    bounding boxes meet a box (brute force), for boxes inside, across and off the
    grid, given with lo > hi on an axis too."""
    from o3dcage.inflate.shrink import MeshSide

    mv, mf = np.asarray(dumbbell.vertices), np.asarray(dumbbell.faces)
    side = MeshSide(mv, mf, mv)
    a, b = mv[side.edges[:, 0]], mv[side.edges[:, 1]]
    e_lo, e_hi = np.minimum(a, b), np.maximum(a, b)
    rng = np.random.default_rng(11)
    span = mv.max(axis=0) - mv.min(axis=0)
    lo = rng.uniform(mv.min(axis=0) - 0.3 * span, mv.max(axis=0) + 0.3 * span, (40, 3))
    hi = lo + rng.uniform(0.0, 0.2, (40, 3)) * span
    hi[::7, 1], lo[::7, 1] = lo[::7, 1], hi[::7, 1]  # some boxes given with lo > hi
    for boxes in (slice(0, 1), slice(0, 40), slice(3, 9)):
        bl, bh = np.minimum(lo[boxes], hi[boxes]), np.maximum(lo[boxes], hi[boxes])
        meets = np.any(np.all((e_lo[:, None] <= bh[None]) & (e_hi[:, None] >= bl[None]), axis=2), axis=1)
        np.testing.assert_array_equal(side.near_edges(lo[boxes], hi[boxes]), np.flatnonzero(meets))
    assert len(side.near_edges(lo, hi)) < len(side.edges)
    assert len(side.near_edges(np.zeros((0, 3)), np.zeros((0, 3)))) == 0


def test_mesh_side_distance_bounds_and_reach_filter(dumbbell):
    """The bounds of the points' and edges' distances to a cage are lower bounds
    (exact for the vertices), and within_reach keeps every point / edge sample
    that lies in a box within that box's reach of the cage."""
    import open3d as o3d

    from o3dcage.geometry.distance_scene import distance_scene
    from o3dcage.inflate.shrink import MeshSide

    mv, mf = np.asarray(dumbbell.vertices), np.asarray(dumbbell.faces)
    points, _ = surface_points(mv, mf, np.zeros(len(mv), np.int64), 0.01 * dumbbell.bbox_diagonal, 20000)
    side = MeshSide(mv, mf, points)
    assert side.vertices_first and len(points) > len(mv)
    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    cage = inflate_cage(dumbbell, coarse, InflateConfig(methods=[InflateMethod.hull], shrink=ShrinkConfig(sweeps=0),
                                                        compete=[]), VerifyConfig()).cage
    scene = distance_scene(cage.vertices, cage.faces)
    d_pts, d_edges = side.distance_bounds(scene)
    exact = scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy().astype(np.float64)
    tol = 1e-6
    assert np.all(d_pts <= exact + tol)
    np.testing.assert_allclose(d_pts[: len(mv)], exact[: len(mv)], atol=tol)  # the vertices: exact
    a, b = mv[side.edges[:, 0]], mv[side.edges[:, 1]]
    t = np.linspace(0, 1, 7)[None, :, None]
    samples = (a[:, None] + t * (b - a)[:, None]).reshape(-1, 3)
    d_samples = scene.compute_distance(o3d.core.Tensor(samples.astype(np.float32))).numpy().reshape(len(a), -1)
    assert np.all(d_edges <= d_samples.min(axis=1) + tol)
    # the reach filter: boxes with their own reach; every point in a box within its reach is kept
    rng = np.random.default_rng(3)
    lo = rng.uniform(mv.min(axis=0), mv.max(axis=0), (8, 3))
    hi = lo + 0.15
    reach = rng.uniform(0.0, 0.1, 8)
    near_p, near_e = side.within_reach(lo, hi, reach, d_pts, d_edges)
    in_box = np.all((points[:, None] >= lo[None]) & (points[:, None] <= hi[None]), axis=2)  # (k, b)
    want = np.flatnonzero(np.any(in_box & (exact[:, None] <= reach[None]), axis=1))
    assert len(want) > 0 and set(want.tolist()) <= set(near_p.tolist())
    assert len(near_p) < len(side.near_points(lo, hi))  # the reach drops some of the points near the boxes
    s_in = np.all((samples[:, None] >= lo[None]) & (samples[:, None] <= hi[None]), axis=2).reshape(len(a), -1, len(lo))
    meets = np.any(s_in & (d_samples[:, :, None] <= reach[None, None]), axis=(1, 2))
    assert meets.sum() > 0 and set(np.flatnonzero(meets).tolist()) <= set(near_e.tolist())


def test_lp_placement_is_feasible_exact_and_never_dearer(dumbbell):
    from scipy.optimize import linprog

    from o3dcage.inflate.decimate import _lp_refine, collapse_candidates, face_normals, volume_gradient
    from o3dcage.mesh.topology import undirected_edges

    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    cfg = InflateConfig(methods=[InflateMethod.parts], max_faces=100000, shrink=ShrinkConfig(sweeps=0))
    cage = inflate_cage(dumbbell, coarse, cfg, VerifyConfig()).cage
    v, f = np.asarray(cage.vertices), np.asarray(cage.faces, dtype=np.int64)
    table = incident_table(f, len(v))
    normals, _ = face_normals(v, f)
    edges, _, _ = undirected_edges(f)
    edges = edges[:: max(1, len(edges) // 60)]
    pos, cost = collapse_candidates(v, f, edges, table, normals, 0.0)
    pos2, cost2 = _lp_refine(v, f, edges, table, normals, 0.0, pos, cost, max_planes=30)
    finite = np.isfinite(cost)
    assert np.all(cost2[finite] <= cost[finite] + 1e-12)
    checked = 0
    for e in np.flatnonzero(finite):
        a, b = edges[e]
        star = np.unique(np.concatenate([table[a], table[b]]))
        star = star[star >= 0]
        n = normals[star]
        d = np.einsum("sd,sd->s", n, v[f[star, 0]])
        assert np.all(n @ pos2[e] >= d - 1e-7)  # outside every plane of the star: enclosing
        valid = np.ones((1, len(star)), dtype=bool)
        c = volume_gradient(v, f, edges[e : e + 1], star[None, :], valid)[0]
        mid, length = 0.5 * (v[a] + v[b]), np.linalg.norm(v[a] - v[b])
        box = [(m - 4 * length / np.sqrt(3), m + 4 * length / np.sqrt(3)) for m in mid]  # inside the 4L ball
        ref = linprog(c, A_ub=-n, b_ub=-d, bounds=box)
        if ref.success:
            assert c @ pos2[e] <= ref.fun + 1e-9  # at least as cheap as the LP optimum in the box
            checked += 1
    assert checked >= 10


def test_shrink_keeps_the_cage_enclosing_and_tightens(dumbbell):
    from o3dcage.mesh.surface_points import surface_points
    from o3dcage.inflate.shrink import shrink_cage

    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    cfg = InflateConfig(methods=[InflateMethod.hull], shrink=ShrinkConfig(sweeps=0))
    loose = inflate_cage(dumbbell, coarse, cfg, VerifyConfig())
    assert loose.verification.ok
    diag = dumbbell.bbox_diagonal
    points, _ = surface_points(dumbbell.vertices, dumbbell.faces, labels, 0.01 * diag)
    # the hull blown up by 30% about its centre: every vertex has room to move back in
    hv = np.asarray(loose.cage.vertices)
    center = hv.mean(axis=0)
    blown = center + 1.3 * (hv - center)
    before = verify_arrays(dumbbell.vertices, dumbbell.faces, blown, loose.cage.faces, VerifyConfig())
    assert before.ok
    shrunk = shrink_cage(blown, loose.cage.faces, dumbbell.vertices, dumbbell.faces, points, 0.002 * diag)
    check = verify_arrays(dumbbell.vertices, dumbbell.faces, shrunk.vertices, loose.cage.faces, VerifyConfig())
    assert check.ok, check.to_dict()
    assert shrunk.facts.moved_vertices > 0
    assert check.volume_ratio < 0.8 * before.volume_ratio
    assert check.min_gap > 0.0


def test_a_leaking_shrink_is_put_back_only_near_the_leak(dumbbell):
    from o3dcage.inflate.shrink import revert_near
    from o3dcage.verify.checks import outside_points

    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    cfg = InflateConfig(methods=[InflateMethod.hull], shrink=ShrinkConfig(sweeps=0))
    cage = inflate_cage(dumbbell, coarse, cfg, VerifyConfig())
    v_old, f = np.asarray(cage.cage.vertices), np.asarray(cage.cage.faces)
    assert len(outside_points(dumbbell.vertices, dumbbell.faces, v_old, f)) == 0
    # one vertex pushed far inward: the mesh now pokes out of the cage next to it
    far = int(np.argmax(v_old[:, 0]))
    v_bad = v_old.copy()
    v_bad[far] = v_old[far] + 0.6 * (v_old.mean(axis=0) - v_old[far])
    assert not verify_arrays(dumbbell.vertices, dumbbell.faces, v_bad, f, VerifyConfig()).enclosing
    leaks = outside_points(dumbbell.vertices, dumbbell.faces, v_bad, f)
    assert len(leaks) > 0
    # the leak is on the pushed side of the shape
    assert np.all(leaks[:, 0] > 0.0)
    # moving every vertex a little inward too, then putting back only those near the leak:
    # the far vertex goes back, the other side keeps its move
    v_new = v_bad.copy()
    left = v_old[:, 0] < -0.5 * np.abs(v_old[:, 0]).max()
    assert left.any()
    v_new[left] += 1e-4 * (v_old.mean(axis=0) - v_old[left])
    fixed = revert_near(v_new, v_old, f, leaks, rings=1)
    np.testing.assert_array_equal(fixed[far], v_old[far])
    np.testing.assert_array_equal(fixed[left], v_new[left])
    assert verify_arrays(dumbbell.vertices, dumbbell.faces, fixed, f, VerifyConfig()).enclosing


def _ladder_inputs(shape: Shape, max_faces: int):
    """A verified fine cage of ``shape`` and what the decimation ladder takes with it."""
    from o3dcage.inflate.refine import ExactCheck

    labels = (shape.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(shape, labels, minor_shrink=0.6, major_grow=1.0)
    fine = inflate_cage(shape, coarse, InflateConfig(methods=[InflateMethod.parts], max_faces=100000,
                                                     shrink=ShrinkConfig(sweeps=0), compete=[]), VerifyConfig())
    assert fine.verification.ok and len(fine.cage.faces) > max_faces
    mv, mf = np.asarray(shape.vertices), np.asarray(shape.faces)
    points, _ = surface_points(mv, mf, np.zeros(len(mv), np.int64), 0.01 * shape.bbox_diagonal, 20000)
    probe = MeshProbe(mv, mf, points)
    return fine.cage, probe, InflateConfig(max_faces=max_faces), ExactCheck(mv, mf, VerifyConfig(), probe.scene)


def test_the_ladder_verifies_its_last_cage_and_ends_as_the_eager_one(dumbbell):
    """With every intermediate cage presumed verified, the ladder ends with the
    cage it reaches when it verifies each of them (none fails here), and that
    cage is verified exactly."""
    from o3dcage.inflate.refine import decimation_ladder, refine_cage

    fine, probe, cfg, checker = _ladder_inputs(dumbbell, 60)
    refined = refine_cage(fine, dumbbell, probe, cfg, checker)
    eager = decimation_ladder(fine, dumbbell, probe, cfg, checker)
    assert refined.verified == "last" and refined.presumed_failed is None
    assert refined.facts.checks and all(r.presumed for r in refined.facts.checks)
    assert not any(r.presumed for r in eager.facts.checks)
    lazy, lazy_v, eager_v = refined.cage, refined.verification, eager.verification
    assert lazy_v.ok and "presumed" not in lazy_v.details
    np.testing.assert_array_equal(lazy.vertices, eager.cage.vertices)
    np.testing.assert_array_equal(lazy.faces, eager.cage.faces)
    assert lazy_v.to_dict() == eager_v.to_dict()
    again = verify_arrays(dumbbell.vertices, dumbbell.faces, lazy.vertices, lazy.faces, VerifyConfig())
    assert again.ok and len(lazy.faces) < len(fine.faces)


def test_a_ladder_whose_last_cage_leaks_runs_again_verifying_every_cage(dumbbell):
    """A shrink that lets the mesh out (here: one that pulls every vertex a
    third of the way to the centre, given to the ladder as its shrink) is not
    seen while the intermediate cages are presumed; the last cage then fails
    its exact check and the ladder runs again with every cage verified: the
    leaking shrinks are put back around the leaks or undone, and the cage
    returned verifies."""
    from o3dcage.inflate.refine import refine_cage
    from o3dcage.inflate.shrink import ShrinkFacts, ShrinkResult

    def leaking_shrink(v, f, *args, **kwargs):
        v = np.asarray(v, dtype=np.float64)
        return ShrinkResult(v + (v.mean(axis=0) - v) / 3.0, ShrinkFacts(0, 0, len(v), 0.0))

    fine, probe, cfg, checker = _ladder_inputs(dumbbell, 60)
    refined = refine_cage(fine, dumbbell, probe, cfg, checker, shrink=leaking_shrink)
    cage, verification, facts = refined.cage, refined.verification, refined.facts
    assert refined.verified == "every"
    assert refined.presumed_failed is not None and not refined.presumed_failed.enclosing
    assert facts.checks and not any(r.presumed for r in facts.checks)
    assert verification is not None and verification.ok
    again = verify_arrays(dumbbell.vertices, dumbbell.faces, cage.vertices, cage.faces, VerifyConfig())
    assert again.ok and again.volume_ratio == pytest.approx(verification.volume_ratio)
    # the eager run saw the leaks: put back around them, or the shrink undone
    assert any(r.shrink_rejected for r in facts.checks) or any(x.repairs for x in facts.shrinks)


def test_weld_fills_an_inner_void():
    from o3dcage.inflate.parts import Piece, unite_pieces
    from o3dcage.records import mesh_volume

    axes = np.concatenate([np.eye(3), -np.eye(3)])
    pieces = []
    for k in range(6):  # six slabs of a hollow box [-1, 1]^3 with walls 0.2 thick
        hi = np.ones(6)
        axis = k % 3
        sign = 1.0 if k < 3 else -1.0
        lo_face = axis + (3 if sign > 0 else 0)  # the slab's inner face
        hi[lo_face] = -0.8
        center = np.zeros(3)
        center[axis] = 0.9 * sign
        pieces.append(Piece(k, axes.copy(), hi.copy(), hi.copy(), center))
    welded = unite_pieces(pieces, 0.0)
    from o3dcage.mesh.topology import face_components

    assert np.isclose(mesh_volume(welded.vertices, welded.faces), 8.0)  # the void is filled: one solid box
    assert face_components(welded.faces).max() == 0  # no inner shell left


def test_weld_reuses_only_the_solids_of_unchanged_pieces(dumbbell):
    """A weld served from the solids of an earlier weld gives the union a fresh
    weld gives; a piece changed since (its offsets moved out) gets a new solid."""
    from o3dcage.inflate.parts import coarse_pieces, inflate_piece, unite_pieces
    from o3dcage.records import mesh_volume

    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    pieces = coarse_pieces(coarse.cage.vertices, coarse.cage.faces, coarse.cage.face_part, 16.0)
    assert len(pieces) >= 2
    fields = ("vertices", "faces", "face_part", "face_piece")
    cache: dict = {}
    first = unite_pieces(pieces, 0.0, False, cache)
    assert set(cache) == set(range(len(pieces)))
    plain = unite_pieces(pieces, 0.0)
    for name in fields:
        np.testing.assert_array_equal(getattr(first, name), getattr(plain, name))
    stale, kept = cache[0].solid, cache[1].solid
    inflate_piece(pieces[0], np.asarray(dumbbell.vertices), 0.05, inward=False)  # piece 0 grows
    again = unite_pieces(pieces, 0.0, False, cache)
    assert cache[0].solid is not stale and cache[1].solid is kept
    fresh = unite_pieces(pieces, 0.0)
    for name in fields:
        np.testing.assert_array_equal(getattr(again, name), getattr(fresh, name))
    assert mesh_volume(again.vertices, again.faces) > mesh_volume(first.vertices, first.faces)


def test_a_coarse_mesh_is_its_own_cage():
    """A low-poly mesh (a table of five boxes, < 160 faces) is offset by Δd."""
    top = m3d.Manifold.cube((2.0, 1.2, 0.1), center=True).translate((0.0, 0.0, 0.75))
    legs = [m3d.Manifold.cube((0.1, 0.1, 0.7), center=True).translate((x, y, 0.35))
            for x in (-0.9, 0.9) for y in (-0.5, 0.5)]
    shape = _unit_shape(m3d.Manifold.batch_boolean([top] + legs, m3d.OpType.Add), "table")
    assert len(shape.faces) <= 160
    labels = np.zeros(len(shape.vertices), dtype=np.int32)
    coarse = part_boxes_coarse(shape, labels, minor_shrink=0.6, major_grow=1.0)
    result = inflate_cage(shape, coarse, InflateConfig(), VerifyConfig())
    _check(shape, result)
    assert result.stats["method"] == "mesh"
    assert result.verification.faces == len(shape.faces)
    assert result.verification.volume_ratio < 1.3  # thin slabs and legs, Δd = 0.002 × diagonal


def test_a_flat_piece_stays_a_thin_slab():
    """A coarse piece whose corners are (nearly) coplanar leaves its merged
    planes open; its fallback hull must grow by the margin, not by
    margin / thickness (which would blow a thin piece up many times)."""
    from o3dcage.inflate.parts import Piece, piece_manifold, support_planes

    rng = np.random.default_rng(3)
    corners = np.concatenate([rng.uniform(-1, 1, (8, 2)), rng.uniform(0, 1e-7, (8, 1))], axis=1)
    planes = support_planes(corners, 10.0)
    assert planes is not None
    margin = 0.01
    piece = Piece(0, planes.normals, planes.offsets, planes.offsets.copy(), planes.center, corners, np.zeros((0, 3)),
                  margin)
    solid = piece_manifold(piece)
    mesh = solid.to_mesh64()
    hv = np.asarray(mesh.vert_properties)[:, :3]
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    assert np.all(hv >= lo - 2 * margin) and np.all(hv <= hi + 2 * margin)
    # it still holds every corner with the margin around it
    for c in corners:
        inside = m3d.Manifold.sphere(margin * 0.999, 16).translate(c)
        assert (inside - solid).volume() < 1e-12


def test_a_hopeless_competitor_stops_before_it_is_built(dumbbell):
    """The convex hull of a dumbbell is far looser than its split cage: the
    hull competitor is dropped before it is built (its cage would hold that
    convex hull), and the hull cage built alone is indeed looser still."""
    from scipy.spatial import ConvexHull

    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    cfg = InflateConfig(methods=[InflateMethod.split], compete=[InflateMethod.hull])
    result = inflate_cage(dumbbell, coarse, cfg, VerifyConfig())
    _check(dumbbell, result)
    hull = result.stats["hull"]
    assert result.stats["method"] == "split"
    assert "skipped" in hull and "decimate" not in hull and "faces_built" not in hull
    bound = ConvexHull(np.asarray(dumbbell.vertices)).volume / abs(dumbbell.volume)
    assert hull["convex_hull_ratio"] == pytest.approx(bound)
    assert bound >= result.verification.volume_ratio
    # the same hull when it is the only method: verified, and looser than the convex hull
    alone = inflate_cage(dumbbell, coarse, InflateConfig(methods=[InflateMethod.hull], compete=[]), VerifyConfig())
    _check(dumbbell, alone)
    assert alone.stats["hull"]["volume_ratio_built"] >= bound
    assert alone.verification.volume_ratio >= bound


def test_the_hull_competitor_is_built_where_the_convex_hull_does_not_lose(blob):
    """On a convex-ish blob the mesh's convex hull is tighter than the split
    cage: the hull competitor is built, decimated, and wins."""
    coarse = hull_coarse(blob, points=40, shrink=0.85)
    cfg = InflateConfig(methods=[InflateMethod.split], compete=[InflateMethod.hull])
    result = inflate_cage(blob, coarse, cfg, VerifyConfig())
    _check(blob, result)
    hull = result.stats["hull"]
    assert "convex_hull_ratio" not in hull and "skipped" not in hull and "decimate" in hull
    assert result.stats["method"] == "hull"
    assert result.verification.volume_ratio <= result.stats["split"]["volume_ratio"]


def test_collapses_against_the_mesh_keep_it_inside(dumbbell):
    """From a fine enclosing cage, collapses tested against the mesh (not the
    old cage) reach fewer faces; the cage still verifies and keeps half the
    clearance from every mesh point."""
    import open3d as o3d

    from o3dcage.geometry.distance_scene import distance_scene
    from o3dcage.inflate.mesh_collapse import collapse_against_mesh
    from o3dcage.inflate.shrink import MeshSide

    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    fine = inflate_cage(dumbbell, coarse, InflateConfig(methods=[InflateMethod.parts], max_faces=100000,
                                                        shrink=ShrinkConfig(sweeps=0), compete=[]), VerifyConfig()).cage
    mv, mf = np.asarray(dumbbell.vertices), np.asarray(dumbbell.faces)
    points, _ = surface_points(mv, mf, np.zeros(len(mv), np.int64), 0.01 * dumbbell.bbox_diagonal, 20000)
    clearance = 0.002 * dumbbell.bbox_diagonal
    collapsed = collapse_against_mesh(fine.vertices, fine.faces, MeshSide(mv, mf, points), 80, clearance)
    v, f = collapsed.vertices, collapsed.faces
    assert collapsed.facts.collapses > 0 and len(f) < len(fine.faces)
    check = verify_arrays(mv, mf, v, f, VerifyConfig())
    assert check.ok, check.to_dict()
    dist = distance_scene(v, f).compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()
    assert dist.min() >= 0.5 * clearance * (1 - 1e-4)


@pytest.mark.parametrize("family", ["humanoid", "hand", "quadruped", "octopus", "chair", "table", "airplane"])
def test_every_synthetic_family_is_enclosed(family):
    """The default inflation around a coarse cage cut on the ground-truth
    skeleton of one data_synth shape per family: watertight, enclosing, no
    self-intersection (re-measured), tighter than the hull baseline's cage."""
    from o3dcage.testing.synth_cases import from_synth

    from data_synth.families import make_shape
    from o3dcage.coarse.build import build_coarse_cage
    from o3dcage.config import SectionsConfig
    from o3dcage.sections.cut import cut_sections

    shape, skeleton, joints = from_synth(make_shape(family, 7))
    coarse = build_coarse_cage(shape, skeleton, cut_sections(shape, skeleton, joints, SectionsConfig()))
    result = inflate_cage(shape, coarse, InflateConfig(), VerifyConfig())
    _check(shape, result)
    assert len(result.cage.faces) <= 2 * InflateConfig().max_faces
    hull = inflate_cage(shape, coarse, InflateConfig(methods=[InflateMethod.hull], compete=[]), VerifyConfig())
    assert result.verification.volume_ratio <= hull.verification.volume_ratio + 1e-9


def _near_degenerate_point_sets() -> list[np.ndarray]:
    """Point sets on which a convex hull is numerically delicate: the octahedral
    offsets of a sliver hull's vertices (the fallback of a flat piece), and a
    cluster of near-duplicates with a few far points."""
    rng = np.random.default_rng(11)
    sliver = np.concatenate([rng.uniform(-0.05, 0.05, (60, 2)), rng.uniform(0, 2e-3, (60, 1))], axis=1)
    octa = (sliver[:, None, :] + 5e-3 * np.sqrt(3.0) * np.concatenate([np.eye(3), -np.eye(3)])[None]).reshape(-1, 3)
    cluster = np.concatenate([
        np.repeat(rng.uniform(-1, 1, (12, 3)), 8, axis=0) + rng.normal(scale=1e-12, size=(96, 3)),
        rng.uniform(-2, 2, (6, 3)),
    ])
    return [octa, cluster]


@pytest.mark.parametrize("case", range(2))
def test_robust_piece_hull_is_the_convex_hull_and_does_not_fold(case):
    from scipy.spatial import ConvexHull

    from o3dcage.inflate.parts import hull_manifold

    pts = _near_degenerate_point_sets()[case]
    solid = hull_manifold(pts, robust=True)
    assert solid.status() == m3d.Error.NoError and solid.genus() == 0
    ref = ConvexHull(pts)
    assert solid.volume() == pytest.approx(ref.volume, rel=1e-9)
    v, f = from_manifold(solid)
    assert len(cage_self_crossings(v, f)) == 0
    # it holds manifold3d's hull of the same points (and with it every point)
    assert (m3d.Manifold.hull_points(pts) - solid).volume() <= 1e-9 * ref.volume
    # every hull vertex of qhull's is one of its vertices (manifold3d merges near-duplicates)
    d = np.linalg.norm(pts[ref.vertices][:, None, :] - v[None, :, :], axis=2).min(axis=1)
    assert d.max() <= 1e-9 * np.ptp(pts, axis=0).max()


def test_a_split_cage_that_crosses_itself_is_rebuilt_with_robust_hulls(dumbbell):
    """manifold3d's hull can fold on near-degenerate points, leaving the union
    crossing itself; such a failing split cage is built again from qhull's
    hulls (here the split builder is wrapped so that its cages built with
    manifold3d's hulls cross: one vertex pushed through the far side), and
    that cage is verified."""
    from dataclasses import replace

    from o3dcage.inflate.methods import BUILDERS

    calls = []

    def crossing_split(inputs, cfg):
        built = BUILDERS[InflateMethod.split](inputs, cfg)
        calls.append(cfg.parts.robust_hulls)
        if cfg.parts.robust_hulls:
            return built
        v = np.array(built.cage.vertices, copy=True)
        k = int(np.argmax(v[:, 0]))  # the tip of one ball: pushed through to beyond the other one
        v[k, 0] -= 3.0 * float(np.ptp(v[:, 0]))
        return replace(built, cage=Cage(vertices=v, faces=built.cage.faces, face_part=built.cage.face_part))

    labels = (dumbbell.vertices[:, 0] > 0).astype(np.int32)
    coarse = part_boxes_coarse(dumbbell, labels, minor_shrink=0.6, major_grow=1.0)
    cfg = InflateConfig(methods=[InflateMethod.split], compete=[])
    builders = {**BUILDERS, InflateMethod.split: crossing_split}
    result = inflate_cage(dumbbell, coarse, cfg, VerifyConfig(), builders=builders)
    assert calls == [False, True]
    first = result.stats["split"]["first_try"]
    assert first["self_intersecting"] and not first["ok"]
    _check(dumbbell, result)


def _noisy_sphere(seed: int, resolution: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """A closed sphere mesh with jittered vertices (a few folds and crossings near the poles)."""
    import open3d as o3d

    sphere = o3d.geometry.TriangleMesh.create_sphere(radius=1.0, resolution=resolution)
    rng = np.random.default_rng(seed)
    v = np.asarray(sphere.vertices, dtype=np.float64)
    return v + rng.normal(scale=0.03, size=v.shape), np.asarray(sphere.triangles, dtype=np.int64)


@pytest.mark.parametrize("seed", range(3))
def test_compiled_collapse_set_and_stars_equal_the_python_reference(seed):
    """independent_collapses and apply_collapses (kernels) choose the same
    collapses and list the same stars as the plain-Python forms, in random orders."""
    from tests.reference import collapse as ref

    from o3dcage.inflate.decimate import apply_collapses, independent_collapses
    from o3dcage.mesh.topology import undirected_edges

    v, f = _noisy_sphere(seed)
    table = incident_table(f, len(v))
    edges, _, _ = undirected_edges(f)
    rng = np.random.default_rng(seed)
    for want in (1, 7, 10_000):
        order = rng.permutation(len(edges))
        chosen = independent_collapses(order, edges, f, table, want)
        assert chosen == ref.independent_collapses(order, edges, f, table, want)
        assert 0 < len(chosen) <= want
        pos = 0.5 * (v[edges[chosen, 0]] + v[edges[chosen, 1]])
        f2, v2, changed = apply_collapses(f, v, edges[chosen], pos, table)
        assert np.array_equal(v2[edges[chosen, 0]], pos) and len(f2) == len(f) - 2 * len(chosen)
        mapping = np.arange(len(v))
        mapping[edges[chosen, 1]] = edges[chosen, 0]
        g = mapping[f]
        alive = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 2] != g[:, 0])
        want_ = ref.star_pairs(edges[chosen], table, alive, np.cumsum(alive) - 1)
        assert len(changed) == len(want_) and all(np.array_equal(a, b) for a, b in zip(changed, want_))
        assert all(np.array_equal(f2[c[:, 0]], g[c[:, 1]]) for c in changed)  # each face keeps its slot
    assert independent_collapses(np.zeros(0, dtype=np.int64), edges, f, table, 3) == []
    order = np.arange(len(edges))
    assert independent_collapses(order, edges, f, table, 0) == ref.independent_collapses(order, edges, f, table, 0)


def test_nearest_face_pairs_report_any_point_ids():
    """(face, id) pairs for ids given with an offset (negative ones too) are the
    pairs for 0..n-1 with the ids moved by that offset."""
    from o3dcage.inflate.anchors import nearest_face_pairs

    v, f = _noisy_sphere(1, resolution=6)
    pts = np.random.default_rng(2).normal(size=(200, 3))
    base = nearest_face_pairs(v, f, pts)
    for shift in (-150, 0, 1000):
        got = nearest_face_pairs(v, f, pts, np.arange(len(pts)) + shift)
        assert np.array_equal(got, base + np.array([0, shift]))
    assert len(np.unique(base, axis=0)) == len(base) and set(base[:, 1].tolist()) == set(range(len(pts)))


def test_compiled_fold_and_crossing_test_equals_the_numpy_reference():
    """collapse._clear_of_others (a kernel) answers as the numpy form on every
    (vertex, neighbour) collapse of jittered spheres, where some fold or cross."""
    from tests.reference import collapse as ref

    from o3dcage.coarse.collapse import _clear_of_others, _Fans

    answers = []
    for seed in range(3):
        v, f = _noisy_sphere(seed, resolution=8)
        v[::7] *= 1.0 + 0.4 * np.random.default_rng(seed).random((len(v[::7]), 1))  # spikes
        fans = _Fans(v, f)
        alive = np.ones(len(f), dtype=bool)
        eps = 1e-9 * float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
        for i in range(len(v)):
            for t in sorted({x for face in fans.sets[i] for x in f[face].tolist()} - {i}):
                if not fans.sets[i] - fans.sets[t]:
                    continue
                got = _clear_of_others(v, f, alive, fans, i, t, eps)
                assert got == ref.clear_of_others(v, f, alive, fans, i, t, eps), (seed, i, t)
                answers.append(got)
    assert any(answers) and not all(answers)
