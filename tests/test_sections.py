"""Cutting planes, contour loops and SVD quads (o3dcage.sections.cut, o3dcage.geometry.slicing)."""
from __future__ import annotations

import manifold3d as m3d
import numpy as np
import pytest

from o3dcage.config import SectionsConfig
from o3dcage.errors import ConfigError, StageError
from o3dcage.records import Joints, NodeKind, Shape, Skeleton
from o3dcage.sections.cut import cut_sections, estimated_faces
from o3dcage.skeleton.paths import branch_paths
from o3dcage.geometry.slicing import fit_quad, loop_around, plane_basis, plane_loops
from o3dcage.testing.synth_cases import (
    _skeleton,
    capsule_case,
    capsule_solid,
    from_synth,
    l_case,
    manifold_shape,
    star_case,
    torus_case,
)


@pytest.fixture(scope="module")
def tpose():
    from data_synth.character import tpose_character

    return from_synth(tpose_character())


def _in_quad(points: np.ndarray, quad: np.ndarray, normal: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """(k,) whether in-plane points lie inside the rectangle ``quad`` (corners in cyclic order)."""
    o = quad[0]
    e1, e2 = quad[1] - quad[0], quad[3] - quad[0]
    rel = points - o
    a = rel @ e1 / (e1 @ e1)
    b = rel @ e2 / (e2 @ e2)
    off = np.abs(rel @ normal)
    scale = max(np.linalg.norm(e1), np.linalg.norm(e2))
    return (a >= -tol) & (a <= 1 + tol) & (b >= -tol) & (b <= 1 + tol) & (off <= tol * max(scale, 1.0))


# ---------------------------------------------------------------- slicing


def test_plane_loops_of_two_spheres_are_two_closed_loops():
    solid = m3d.Manifold.batch_boolean(
        [m3d.Manifold.sphere(0.3, 32).translate((-0.5, 0, 0)), m3d.Manifold.sphere(0.3, 32).translate((0.5, 0, 0))],
        m3d.OpType.Add,
    )
    shape, _ = manifold_shape(solid)
    points, edges, segments, loop = plane_loops(shape.vertices, shape.faces, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    assert loop.max() + 1 == 2
    assert np.allclose(points[:, 2], 0.0, atol=1e-12)
    # every crossing point is on exactly two segments: the loops are closed
    assert np.all(np.bincount(segments.ravel(), minlength=len(points)) == 2)
    # crossed edges really cross: negative end below, positive end on or above
    d = shape.vertices[:, 2]
    assert np.all(d[edges[:, 0]] < 0) and np.all(d[edges[:, 1]] >= 0)


def test_loop_around_picks_the_loop_containing_the_point():
    solid = m3d.Manifold.batch_boolean(
        [m3d.Manifold.sphere(0.3, 32).translate((-0.5, 0, 0)), m3d.Manifold.sphere(0.3, 32).translate((0.5, 0, 0))],
        m3d.OpType.Add,
    )
    shape, norm = manifold_shape(solid)
    right = norm.to_unit(np.array([0.5, 0.0, 0.0]))
    loop = loop_around(shape.vertices, shape.faces, right, np.array([0.0, 0.0, 1.0]))
    assert loop is not None
    assert np.all(loop.points[:, 0] > right[0] - 0.31 / norm.scale)
    assert np.all(loop.points[:, 0] < right[0] + 0.31 / norm.scale)
    # a plane that misses the mesh
    assert loop_around(shape.vertices, shape.faces, np.array([0, 0, 5.0]), np.array([0.0, 0.0, 1.0])) is None


def test_fit_quad_contains_points_and_is_in_plane():
    rng = np.random.default_rng(3)
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    u, w = plane_basis(n)
    o = rng.normal(size=3)
    pts = o + rng.normal(size=(200, 1)) * 0.7 * u + rng.normal(size=(200, 1)) * 0.2 * w
    quad = fit_quad(pts, o, n)
    assert np.allclose((quad - o) @ n, 0.0, atol=1e-12)
    assert _in_quad(pts, quad, n).all()
    # rectangle: right angles
    e = np.roll(quad, -1, axis=0) - quad
    assert abs(e[0] @ e[1]) < 1e-9 and abs(e[1] @ e[2]) < 1e-9
    # the long side follows the principal direction
    assert abs(e[0] / np.linalg.norm(e[0]) @ u) > 0.95 or abs(e[1] / np.linalg.norm(e[1]) @ u) > 0.95


# ---------------------------------------------------------------- sections


@pytest.mark.parametrize("case", ["capsule", "star3", "L", "torus", "tpose"])
def test_every_contour_point_inside_its_quad(case, tpose):
    shape, skel, joints = tpose if case == "tpose" else {
        "capsule": capsule_case, "star3": lambda: star_case(3), "L": l_case, "torus": torus_case
    }[case]()
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    assert len(sections) >= 3
    for s in sections:
        assert abs(np.linalg.norm(s.normal) - 1.0) < 1e-12
        assert np.allclose((s.quad - s.origin) @ s.normal, 0.0, atol=1e-12)
        loop = loop_around(shape.vertices, shape.faces, s.origin, s.normal)
        assert loop is not None
        assert _in_quad(loop.points, np.asarray(s.quad), np.asarray(s.normal)).all()


def test_tpose_sections_at_every_joint_and_leaf(tpose):
    shape, skel, joints = tpose
    sections = cut_sections(shape, skel, joints, SectionsConfig(max_faces=0))  # no face budget
    origins = np.array([s.origin for s in sections])
    d = np.linalg.norm(joints.centers[:, None] - origins[None], axis=2).min(axis=1)
    assert d.max() <= 0.05
    leaves = set(skel.leaf_nodes.tolist())
    leaf_sections = {s.node for s in sections if s.kind == NodeKind.LEAF}
    assert leaf_sections == leaves
    # normals follow the skeleton: the arm sections are cut across the arm (x axis)
    arm = [s for s in sections if abs(s.origin[0]) > 0.3 and s.origin[1] > 0.3]
    assert arm and all(abs(s.normal[0]) > 0.95 for s in arm)


def test_face_budget_gives_up_leaf_sections_but_no_joint_or_tube(tpose):
    shape, skel, joints = tpose
    full = cut_sections(shape, skel, joints, SectionsConfig(max_faces=0))
    cfg = SectionsConfig()
    assert estimated_faces(len(full)) > cfg.max_faces  # the T-pose with all 13 joints is over budget
    sections = cut_sections(shape, skel, joints, cfg)
    assert estimated_faces(len(sections)) <= cfg.max_faces
    origins = np.array([s.origin for s in sections])
    d = np.linalg.norm(joints.centers[:, None] - origins[None], axis=2).min(axis=1)
    assert d.max() <= 0.05  # every joint keeps its section
    dropped = {s.node for s in full if s.kind == NodeKind.LEAF} - {s.node for s in sections if s.kind == NodeKind.LEAF}
    assert dropped
    # mirror-image limbs go together: the dropped leaves mirrored in x = 0 are the dropped leaves
    leaf_pos = np.asarray(skel.nodes)[sorted(dropped)]
    mirrored = leaf_pos * np.array([-1.0, 1.0, 1.0])
    assert np.linalg.norm(mirrored[:, None] - leaf_pos[None], axis=2).min(axis=1).max() < 0.02
    for p in branch_paths(skel):
        # every branch keeps a tube: two sections, or one and a leaf given up (a tapered tube to its tip)
        on = sum(p.project(np.asarray(s.origin)[None])[1][0] < 1e-9 for s in sections)
        assert on >= 2 or (on == 1 and ({p.start, p.end} & dropped))


def test_close_joint_pairs_merge_into_one_section_within_budget(tpose):
    shape, skel, joints = tpose
    centers = np.asarray(joints.centers)
    # a second prediction 0.08 further along each leg below both knees and elbows (a predictor's
    # doubled joints): over budget, and no joint alone covers its twin (0.05)
    knees_elbows = np.argsort(centers[:, 1])[2:4].tolist() + np.argsort(np.abs(centers[:, 0]))[-4:-2].tolist()
    extra = []
    for k in knees_elbows:
        step = np.array([0.0, -0.08, 0.0]) if k in knees_elbows[:2] else np.sign(centers[k, 0]) * np.array([0.08, 0, 0])
        extra.append(centers[k] + step)
    more = np.concatenate([centers, np.array(extra)])
    cfg = SectionsConfig()
    sections = cut_sections(shape, skel, Joints(centers=more, radii=np.full(len(more), 0.03), source="manual"), cfg)
    assert estimated_faces(len(sections)) <= cfg.max_faces
    origins = np.array([s.origin for s in sections])
    d = np.linalg.norm(more[:, None] - origins[None], axis=2).min(axis=1)
    assert d.max() <= cfg.joint_cover + 1e-9  # every joint, twins included, keeps a section that close
    leaves_kept = {s.node for s in sections if s.kind == NodeKind.LEAF}
    for p in branch_paths(skel):  # two sections, or one and a leaf given up (a tapered tube)
        on = sum(p.project(np.asarray(s.origin)[None])[1][0] < 1e-9 for s in sections)
        ends = {p.start, p.end} & set(np.asarray(skel.leaf_nodes).tolist())
        assert on >= 2 or (on == 1 and ends and not ends & leaves_kept)


def test_short_branches_get_a_short_tube_not_absorbed():
    shape, skel, joints = star_case(4)
    # junction arms pushed past the leaves: every leaf branch is "too short" for its arm section
    sections = cut_sections(shape, skel, Joints.empty("manual"), SectionsConfig(junction_scale=50.0, arm_ratio=0.0))
    for p in branch_paths(skel):
        on = sorted(p.project(np.asarray(s.origin)[None])[0][0] for s in sections
                    if p.project(np.asarray(s.origin)[None])[1][0] < 1e-9)
        assert len(on) >= 2 and on[-1] - on[0] > 0
        from_leaf = np.array(on) if skel.degree[p.start] == 1 else p.length - np.array(on)
        assert from_leaf.max() <= 0.5 * p.length + 1e-9  # the short tube sits at the tip


def test_joint_on_a_link_too_short_for_arm_sections_gets_a_short_tube():
    """An H: two posts joined by a short rung, with a joint two thirds along it, inside
    the zone of the first junction and past the second one's arm section.  The joint
    takes the place of the first arm section, the second has no room beyond it: the rung still gets two sections (a short tube) around the joint,
    rather than none (its two junctions merged, the joint without a section)."""
    r = 0.12
    parts = [
        capsule_solid((-0.15, -0.8, 0), (-0.15, 0.8, 0), r),
        capsule_solid((0.15, -0.8, 0), (0.15, 0.8, 0), r),
        capsule_solid((-0.15, 0, 0), (0.15, 0, 0), 0.8 * r),
    ]
    shape, norm = manifold_shape(m3d.Manifold.batch_boolean(parts, m3d.OpType.Add), "H")
    nodes = [(-0.15, -0.8, 0), (-0.15, 0, 0), (-0.15, 0.8, 0), (0.15, -0.8, 0), (0.15, 0, 0), (0.15, 0.8, 0)]
    skel = _skeleton(shape, norm, nodes, [(0, 1), (1, 2), (3, 4), (4, 5), (1, 4)], subdivide=8)
    joint = norm.to_unit(np.array([[0.05, 0.0, 0.0]]))  # 2/3 along the rung
    joints = Joints(centers=joint, radii=np.array([0.8 * r / norm.scale]), source="manual")
    rung = next(p for p in branch_paths(skel) if {p.start, p.end} == {1, 4})
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    on = [s for s in sections if rung.project(np.asarray(s.origin)[None])[1][0] < 1e-9]
    assert len(on) == 2
    assert min(np.linalg.norm(s.origin - joint[0]) for s in on) <= 0.5 * SectionsConfig().short_tube_length * skel.radii.max()
    assert any(s.kind == NodeKind.JOINT for s in on)


def test_two_joints_closer_than_the_spacing_share_one_section_between_them():
    """Two joints 0.08 apart on a capsule (spacing: one radius, ~0.24): one section stands
    for both, halfway between them, within joint_cover (0.05) of each; joints further
    apart than 2 x joint_cover keep only the first one's section, as before."""
    shape, skel, _ = capsule_case()
    axis = skel.nodes[np.argmax(skel.nodes[:, 0])] - skel.nodes[np.argmin(skel.nodes[:, 0])]
    axis /= np.linalg.norm(axis)
    cfg = SectionsConfig()
    for spacing, covered in ((0.08, True), (0.12, False)):
        centers = np.stack([-0.5 * spacing * axis, 0.5 * spacing * axis])
        joints = Joints(centers=centers, radii=np.full(2, 0.2), source="manual")
        sections = cut_sections(shape, skel, joints, cfg)
        d = np.linalg.norm(centers[:, None] - np.array([s.origin for s in sections])[None], axis=2).min(axis=1)
        assert bool(np.all(d <= cfg.joint_cover)) is covered
        if covered:
            near = [s for s in sections if np.linalg.norm(s.origin) < 1e-6 + 0.5 * spacing]
            assert len(near) == 1 and np.linalg.norm(near[0].origin) < 1e-6 and near[0].kind == NodeKind.JOINT


def test_star_junction_gets_one_arm_section_per_branch():
    shape, skel, joints = star_case(4)
    cfg = SectionsConfig()
    sections = cut_sections(shape, skel, joints, cfg)
    paths = branch_paths(skel)
    center = skel.nodes[skel.branch_nodes[0]]
    # per branch: the section nearest to the junction is outside its ball and its plane faces the branch
    for p in paths:
        on = [s for s in sections if p.project(np.asarray(s.origin)[None])[1][0] < 1e-9]
        assert len(on) >= 2
        first = min(on, key=lambda s: np.linalg.norm(s.origin - center))
        assert np.linalg.norm(first.origin - center) >= cfg.junction_scale * skel.radii[skel.branch_nodes[0]] - 1e-9
        direction = p.points[-1] - p.points[0]
        assert abs(first.normal @ direction / np.linalg.norm(direction)) > 0.9
    # no section sits at the branch node itself
    assert all(s.node != int(skel.branch_nodes[0]) for s in sections)


def test_section_quad_is_the_local_limb_not_the_other_leg():
    """A U shape: a plane across one leg also cuts the other leg; only the own loop counts."""
    r = 0.12
    parts = [
        capsule_solid((-0.5, -0.8, 0), (-0.5, 0.6, 0), r),
        capsule_solid((0.5, -0.8, 0), (0.5, 0.6, 0), r),
        capsule_solid((-0.5, 0.6, 0), (0.5, 0.6, 0), r),
    ]
    shape, norm = manifold_shape(m3d.Manifold.batch_boolean(parts, m3d.OpType.Add), "U")
    skel = _skeleton(shape, norm, [(-0.5, -0.8, 0), (-0.5, 0.6, 0), (0.5, 0.6, 0), (0.5, -0.8, 0)],
                     [(0, 1), (1, 2), (2, 3)], subdivide=8)
    joints = Joints(centers=norm.to_unit(np.array([[-0.5, -0.2, 0.0]])), radii=np.array([r / norm.scale]), source="manual")
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    s = min(sections, key=lambda s: np.linalg.norm(s.origin - joints.centers[0]))
    assert np.linalg.norm(s.origin - joints.centers[0]) < 1e-6
    extent = np.ptp(s.quad, axis=0) * norm.scale
    assert extent.max() < 2.6 * r  # one leg wide, not both legs (1.0 + 2r)


def test_joint_inside_an_edge_is_snapped_onto_it():
    shape, skel, _ = capsule_case()
    paths = branch_paths(skel)
    # a point between two skeleton nodes, slightly off the axis
    mid = 0.37 * skel.nodes[paths[0].nodes[2]] + 0.63 * skel.nodes[paths[0].nodes[3]]
    joints = Joints(centers=(mid + np.array([0.0, 0.01, 0.0]))[None], radii=np.array([0.1]), source="manual")
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    d = [np.linalg.norm(s.origin - mid) for s in sections if s.kind == NodeKind.JOINT]
    assert d and min(d) < 1e-9


def test_cycle_gets_at_least_three_sections():
    shape, skel, joints = torus_case()
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    assert len(sections) >= 3
    angles = np.sort(np.arctan2([s.origin[1] for s in sections], [s.origin[0] for s in sections]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    assert gaps.max() < np.pi  # spread around the ring


def test_bend_sections_follow_a_curved_branch():
    shape, skel, _ = l_case()
    # without the corner joint, the bend rule must still put a section near the corner
    sections = cut_sections(shape, skel, Joints.empty("manual"), SectionsConfig())
    paths = branch_paths(skel)
    pts = paths[0].points
    chord = pts[-1] - pts[0]
    dev = np.linalg.norm(np.cross(pts - pts[0], chord), axis=1) / np.linalg.norm(chord)
    corner = pts[int(np.argmax(dev))]
    d = min(np.linalg.norm(s.origin - corner) for s in sections)
    assert d < 0.5 * float(paths[0].radius_at(paths[0].length / 2)) + 1e-9
    off = cut_sections(shape, skel, Joints.empty("manual"), SectionsConfig(bend_deviation=0.0))
    assert len(off) == 2  # only the two leaves


def test_deterministic(tpose):
    shape, skel, joints = tpose
    a = cut_sections(shape, skel, joints, SectionsConfig())
    b = cut_sections(shape, skel, joints, SectionsConfig())
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.node == y.node and x.kind == y.kind
        assert np.array_equal(x.quad, y.quad) and np.array_equal(x.normal, y.normal)


def test_errors():
    shape, skel, joints = capsule_case()
    with pytest.raises(ConfigError):
        cut_sections(shape, skel, joints, SectionsConfig(junction_scale=0.0))
    far = Skeleton(nodes=skel.nodes + 10.0, radii=skel.radii, edges=skel.edges)
    with pytest.raises(StageError):
        cut_sections(shape, far, Joints.empty("manual"), SectionsConfig())
    empty = Skeleton(nodes=np.zeros((0, 3)), radii=np.zeros(0), edges=np.zeros((0, 2), dtype=np.int32))
    with pytest.raises(StageError):
        cut_sections(shape, empty, joints, SectionsConfig())
    assert isinstance(shape, Shape)


def test_near_hull_margin_and_flat_sets():
    from o3dcage.sections.leaf_drop import near_hull

    cube = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
    assert near_hull(np.array([0.5, 0.5, 0.5]), cube, 0.0)
    assert not near_hull(np.array([1.3, 0.5, 0.5]), cube, 0.25)  # 0.3 outside a face
    assert near_hull(np.array([1.3, 0.5, 0.5]), cube, 0.5)
    flat = cube[cube[:, 2] == 0.0]  # a square: joggled into a thin hull
    assert near_hull(np.array([0.5, 0.5, 0.1]), flat, 0.25)
    assert not near_hull(np.array([0.5, 0.5, 1.0]), flat, 0.25)
    assert not near_hull(np.zeros(3), cube[:3], 1.0)  # fewer than four corners: no hull
