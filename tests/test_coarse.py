"""The coarse cage: one closed, crossing-free 2-manifold with part labels (o3dcage.coarse.build)."""
from __future__ import annotations

import numpy as np
import pytest

from o3dcage.coarse.build import build_coarse_cage, plan_parts
from o3dcage.config import SectionsConfig
from o3dcage.errors import StageError
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.geometry.manifold_ops import status_name, to_manifold
from o3dcage.records import NodeKind, mesh_volume
from o3dcage.sections.cut import cut_sections
from o3dcage.skeleton.paths import branch_paths
from o3dcage.mesh.topology import undirected_edges
from o3dcage.testing.synth_cases import capsule_case, from_synth, l_case, square_section, star_case, torus_case
from tests.shared import needs_shared, shared_meshes

CASES = {
    "capsule": capsule_case,
    "star3": lambda: star_case(3),
    "star5": lambda: star_case(5),
    "L": l_case,
    "torus": torus_case,
}


@pytest.fixture(scope="module")
def buried_quadruped():
    """(shape, skeleton, sections) of quadruped seed 20 on its ground-truth skeleton:
    one branch's tube lies inside the junction hulls beside it."""
    from data_synth.families import make_shape

    shape, skel, joints = from_synth(make_shape("quadruped", 20))
    return shape, skel, cut_sections(shape, skel, joints, SectionsConfig())


@pytest.fixture(scope="module")
def tpose():
    from data_synth.character import tpose_character

    return from_synth(tpose_character())


def _case(name, tpose):
    return tpose if name == "tpose" else CASES[name]()


def _check_cage(shape, skel, sections, coarse, genus: int):
    cage = coarse.cage
    v, f = np.asarray(cage.vertices), np.asarray(cage.faces)
    m = to_manifold(v, f)
    assert status_name(m) == "NoError"
    assert m.volume() > 0 and mesh_volume(v, f) > 0
    assert len(m.decompose()) == 1  # one shell
    assert m.genus() == genus
    _, counts, _ = undirected_edges(f)
    assert np.all(counts == 2)
    assert len(self_intersecting_pairs(v, f, eps=1e-9)) == 0
    # labels
    parts = plan_parts(skel, sections)
    assert len(coarse.part_kind) == len(parts)
    assert set(coarse.part_kind) <= {"tube", "junction", "cap"}
    assert cage.face_part.min() >= 0 and cage.face_part.max() < len(parts)
    assert len(coarse.vertex_part) == len(shape.vertices)
    assert coarse.vertex_part.min() >= 0 and coarse.vertex_part.max() < len(parts)
    # every mesh vertex belongs to a part that has cage faces
    assert set(np.unique(coarse.vertex_part)) <= set(np.unique(cage.face_part))
    # one tube per branch that carries sections
    alive = set(np.unique(cage.face_part).tolist())
    tube_branches = {p.branch for pid, p in enumerate(parts) if p.kind == "tube" and pid in alive}
    return tube_branches


@pytest.mark.parametrize("name,genus", [("capsule", 0), ("star3", 0), ("star5", 0), ("L", 0), ("torus", 1), ("tpose", 0)])
def test_closed_manifold_without_crossings(name, genus, tpose):
    shape, skel, joints = _case(name, tpose)
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    coarse = build_coarse_cage(shape, skel, sections)
    tube_branches = _check_cage(shape, skel, sections, coarse, genus)
    if name != "tpose":  # every branch of these skeletons is long enough for a tube
        assert tube_branches == {p.index for p in branch_paths(skel)}
    # roughly follows the shape: volume of the same order, vertices near the surface
    ratio = mesh_volume(coarse.cage.vertices, coarse.cage.faces) / shape.volume
    assert 0.5 < ratio < 2.0
    from o3dcage.testing.synth_cases import surface_distance

    d = surface_distance(shape.vertices, shape.faces, coarse.cage.vertices)
    assert d.max() < 0.6 * float(skel.radii.max()) + 0.02


def test_tpose_face_budget_and_parts(tpose):
    shape, skel, joints = tpose
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    coarse = build_coarse_cage(shape, skel, sections)
    assert len(coarse.cage.faces) <= 150
    parts = plan_parts(skel, sections, shape=shape)
    # every leaf is closed once: by a cap, or by the tip of a tapered tube (a leaf branch left with one section)
    tapered = [p for p in parts if p.kind == "tube" and p.apexes]
    assert sum(p.kind == "cap" for p in parts) + len(tapered) == len(skel.leaf_nodes)
    assert sum(p.kind == "junction" for p in parts) >= 1
    tube_branches = _check_cage(shape, skel, sections, coarse, 0)
    # every branch has its own tube (the torso included)
    assert tube_branches == {p.index for p in branch_paths(skel)}
    # the face budget gave up leaf sections: those branches end in tip pyramids inside the shape
    from data_synth.labels import winding_numbers

    tips = [p for p in parts if p.apexes and p.kind in ("cap", "tube")]
    assert len(tips) == len(skel.leaf_nodes) - sum(s.kind == NodeKind.LEAF for s in sections) > 0
    apexes = np.array([p.apexes[0][1] for p in tips])
    assert np.all(winding_numbers(shape.vertices, shape.faces, apexes) > 0.5)


def test_merging_coplanar_triangles_never_adds_faces(tpose):
    shape, skel, joints = star_case(5)
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    merged = build_coarse_cage(shape, skel, sections)
    raw = build_coarse_cage(shape, skel, sections, merge_tolerance=0.0)
    assert len(merged.cage.faces) <= len(raw.cage.faces)


def test_vertex_parts_follow_the_section_planes():
    shape, skel, joints = capsule_case()
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    coarse = build_coarse_cage(shape, skel, sections)
    parts = plan_parts(skel, sections)
    v = np.asarray(shape.vertices)
    for pid, p in enumerate(parts):
        mine = v[coarse.vertex_part == pid]
        assert len(mine) > 0
        for i, side in p.borders:
            d = side * ((mine - sections[i].origin) @ sections[i].normal)
            assert d.min() > -1e-9  # each part's vertices lie on its side of its bounding planes
    # the cap faces are the leaf quads, the tube faces the rest
    caps = [pid for pid, p in enumerate(parts) if p.kind == "cap"]
    assert set(np.unique(coarse.cage.face_part)) == set(range(len(parts)))
    assert np.isin(coarse.cage.face_part, caps).sum() == 2 * len(caps)


def test_pyramid_caps_stay_inside_the_shape():
    shape, skel, joints = star_case(3)
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    coarse = build_coarse_cage(shape, skel, sections, cap_height=0.5)
    _check_cage(shape, skel, sections, coarse, 0)
    parts = plan_parts(skel, sections, cap_height=0.5)
    from data_synth.labels import winding_numbers

    apexes = np.array([p.apexes[0][1] for p in parts if p.kind == "cap"])
    assert len(apexes) == 3
    assert np.all(winding_numbers(shape.vertices, shape.faces, apexes) > 0.5)  # inside the tips


def test_deterministic(tpose):
    shape, skel, joints = tpose
    sections = cut_sections(shape, skel, joints, SectionsConfig())
    a = build_coarse_cage(shape, skel, sections)
    b = build_coarse_cage(shape, skel, sections)
    assert np.array_equal(a.cage.vertices, b.cage.vertices) and np.array_equal(a.cage.faces, b.cage.faces)
    assert np.array_equal(a.cage.face_part, b.cage.face_part) and np.array_equal(a.vertex_part, b.vertex_part)


def test_no_sections_is_an_error():
    shape, skel, _ = capsule_case()
    with pytest.raises(StageError):
        build_coarse_cage(shape, skel, ())


def _small_shared_mesh():
    small = [p for p in shared_meshes() if p.name == "vhacd_pig.off"]
    return small or shared_meshes()[:1]


@needs_shared
@pytest.mark.parametrize("path", _small_shared_mesh(), ids=lambda p: p.name)
def test_shared_mesh_with_the_project_skeleton(path):
    skeleton_stage = pytest.importorskip("o3dcage.skeleton.reeb")
    from o3dcage.config import Config
    from o3dcage.joints import predict_joints
    from o3dcage.medial.shrinking_ball import compute_medial_axis
    from o3dcage.mesh.sampling import sample_surface
    from o3dcage.mesh.shape import load_shape

    cfg = Config()
    cfg.sampling.points = 10000
    shape = load_shape(path, cfg.input)
    samples = sample_surface(shape, cfg.sampling, cfg.seed)
    medial = compute_medial_axis(shape, samples, cfg.medial)
    skel = skeleton_stage.build_skeleton(medial, shape, cfg.skeleton, cfg.seed)
    joints, skel = predict_joints(shape, skel, medial, cfg.joints, cfg.seed)
    sections = cut_sections(shape, skel, joints, cfg.sections)
    # the face budget, or the floor under it: two sections per branch, one per joint and isolated node
    floor = 2 * len(branch_paths(skel)) + len(joints.centers) + int((skel.degree == 0).sum())
    assert len(sections) <= max((cfg.sections.max_faces + 4) // 8, floor)
    coarse = build_coarse_cage(shape, skel, sections)
    m = to_manifold(coarse.cage.vertices, coarse.cage.faces)
    assert status_name(m) == "NoError" and m.volume() > 0
    assert len(self_intersecting_pairs(coarse.cage.vertices, coarse.cage.faces, eps=1e-9)) == 0
    assert len(coarse.cage.faces) <= 8 * len(sections) + 4 * 8  # the union added (almost) no vertex
    assert len(coarse.vertex_part) == len(shape.vertices)


def test_collapse_removes_union_vertices_and_keeps_protected_ones():
    import manifold3d as m3d

    from o3dcage.coarse.collapse import collapse_unprotected
    from o3dcage.geometry.manifold_ops import from_manifold

    a = m3d.Manifold.cube((1.0, 1.0, 1.0), True)
    b = m3d.Manifold.cube((0.6, 0.6, 1.6), True).rotate((0.0, 0.0, 30.0)).translate((0.5, 0.2, 0.1))
    v, f = from_manifold(a + b)
    corners = np.concatenate([from_manifold(a)[0], from_manifold(b)[0]])
    protected = (np.linalg.norm(v[:, None] - corners[None], axis=2) < 1e-12).any(axis=1)
    assert (~protected).sum() > 0  # the union made new vertices
    cv, cf = collapse_unprotected(v, f, protected)
    m = to_manifold(cv, cf)
    assert status_name(m) == "NoError" and m.genus() == 0
    assert len(self_intersecting_pairs(cv, cf, eps=1e-9)) == 0
    assert len(cf) < len(f)
    kept = (np.linalg.norm(v[protected][:, None] - cv[None], axis=2) < 1e-15).any(axis=1)
    assert kept.all()  # every protected vertex survives, unmoved


def test_tapered_tubes_when_the_budget_takes_two_section_leaf_sections():
    """A star whose arms carry only their junction and leaf sections: under a tight face
    budget the leaf sections go, and every arm becomes one tapered tube (its junction quad
    up to a tip apex inside the arm) that keeps faces of its own in the welded cage."""
    from dataclasses import replace as dc_replace

    from data_synth.labels import winding_numbers
    from o3dcage.records import Joints

    shape, skel, _ = star_case(5)
    none = Joints.empty("manual")
    full = cut_sections(shape, skel, none, SectionsConfig(max_faces=0))
    tight = cut_sections(shape, skel, none, dc_replace(SectionsConfig(), max_faces=60))
    assert sum(s.kind == NodeKind.LEAF for s in full) == 5
    assert sum(s.kind == NodeKind.LEAF for s in tight) < 5
    coarse = build_coarse_cage(shape, skel, tight)
    tube_branches = _check_cage(shape, skel, tight, coarse, 0)
    assert tube_branches == {p.index for p in branch_paths(skel)}  # every arm keeps a tube
    assert len(coarse.cage.faces) < len(build_coarse_cage(shape, skel, full).cage.faces)
    parts = plan_parts(skel, tight, shape=shape)
    tapered = [(pid, p) for pid, p in enumerate(parts) if p.kind == "tube" and p.apexes]
    assert len(tapered) == 5 - sum(s.kind == NodeKind.LEAF for s in tight)
    v, f = np.asarray(coarse.cage.vertices), np.asarray(coarse.cage.faces)
    for pid, p in tapered:
        apex = p.apexes[0][1]
        k = int(np.argmin(np.linalg.norm(v - apex, axis=1)))
        assert np.linalg.norm(v[k] - apex) < 1e-9  # the tip is a cage vertex
        assert winding_numbers(shape.vertices, shape.faces, apex[None])[0] > 0.5  # inside the arm
        # the tube's faces lie beyond its junction quad, towards the tip
        (i, side), _ = p.apexes[0]
        mine = v[f[coarse.cage.face_part == pid]].mean(axis=1)
        assert len(mine) >= 3
        assert np.all(side * ((mine - tight[i].origin) @ tight[i].normal) > -1e-9)


def test_union_slivers_on_an_intersection_curve_are_collapsed_away():
    """A synthetic table (seed 332) through the pipeline's own stages: the union of its
    parts has zero-length-edge slivers along an intersection curve that manifold3d accepts
    but that cross (exact test); the corner-preserving collapses remove them, so the coarse
    cage is built instead of failing."""
    from data_synth.families import make_shape as synth_shape
    from o3dcage.config import compose, to_object
    from o3dcage.joints import predict_joints
    from o3dcage.medial.shrinking_ball import compute_medial_axis
    from o3dcage.mesh.sampling import sample_surface
    from o3dcage.mesh.shape import make_shape
    from o3dcage.skeleton.reeb import build_skeleton
    from o3dcage.symmetry.detect import detect_plane, symmetrize

    cfg = to_object(compose([]))
    synth = synth_shape("table", 332)
    shape = make_shape(synth.vertices, synth.faces, cfg.input, name=synth.name)
    medial = compute_medial_axis(shape, sample_surface(shape, cfg.sampling, cfg.seed), cfg.medial)
    skel = build_skeleton(medial, shape, cfg.skeleton, cfg.seed)
    joints, skel = predict_joints(shape, skel, medial, cfg.joints, cfg.seed)
    sections = cut_sections(shape, skel, joints, cfg.sections)
    plane = detect_plane(shape, cfg.symmetry, cfg.seed)
    if plane is not None:
        sections = symmetrize(sections, plane, skel)
    coarse = build_coarse_cage(shape, skel, sections, cfg.cage)
    _check_cage(shape, skel, sections, coarse, 0)


def test_cone_junction_keeps_a_section_the_hull_would_swallow_outside():
    """A T junction (arms +x, -x, +y) and a small section between the +x and +y arms:
    the hull of the three quads holds it, the union of cones does not, and keeps each
    quad's centre on its surface."""
    import manifold3d as m3d

    from o3dcage.coarse.junctions import cone_junction, swallows
    from o3dcage.coarse.parts import Part
    from o3dcage.coarse.solids import hull_mesh, valid

    arms = [square_section(c, c, 0.2) for c in ((1, 0, 0), (-1, 0, 0), (0, 1, 0))]  # centre = normal here
    foreign = square_section((0.5, 0.5, 0.0), (1, 1, 0), 0.03)
    sections = (*arms, foreign)
    part = Part("junction", np.concatenate([s.quad for s in arms]), ((0, -1), (1, -1), (2, -1)),
                nodes=(0,), center=np.zeros(3))
    assert swallows(part, sections)
    assert not swallows(part, tuple(arms))  # nothing else to swallow

    def holds(mesh, point) -> bool:
        probe = m3d.Manifold.cube((1e-3, 1e-3, 1e-3), True).translate(tuple(point))
        return (to_manifold(*mesh) ^ probe).volume() > 0.5e-9

    hull, cones = hull_mesh(part.points), cone_junction(part, sections)
    assert cones is not None and valid(cones)
    assert all(holds(hull, p) for p in foreign.quad)
    assert not any(holds(cones, p) for p in foreign.quad)
    # every quad lies on the cones' surface: its centre is within a hair inside and not deeper
    for s in arms:
        inner = np.asarray(s.origin) - 2e-3 * np.asarray(s.normal)
        outer = np.asarray(s.origin) + 2e-3 * np.asarray(s.normal)
        assert holds(cones, inner) and not holds(cones, outer)
    assert mesh_volume(*cones) < 0.5 * mesh_volume(*hull)


def test_clipped_junction_stays_on_its_side_of_the_cut_quad_planes():
    """A T junction whose +y arm is wide (half 1.4) bulges past the +x arm's plane
    x = 1, over the tube beyond it.  Clipped by that plane it ends ``overlap`` past
    it, is valid, smaller than the hull and still reaches ``overlap`` into every
    tube; sparing the planes that cut another quad leaves that bulge (the +y quad's
    corners are beyond x = 1), and only the quads' push into their tubes."""
    import manifold3d as m3d

    from o3dcage.coarse.junctions import clipped_junction
    from o3dcage.coarse.parts import Part
    from o3dcage.coarse.solids import hull_mesh, valid

    sections = (square_section((1, 0, 0), (1, 0, 0), 0.2), square_section((-1, 0, 0), (-1, 0, 0), 0.2),
                square_section((0, 1, 0), (0, 1, 0), 1.4))
    part = Part("junction", np.concatenate([s.quad for s in sections]), ((0, -1), (1, -1), (2, -1)),
                nodes=(0,), center=np.zeros(3))
    overlap = 1e-3

    def holds(mesh, point) -> bool:
        probe = m3d.Manifold.cube((1e-4, 1e-4, 1e-4), True).translate(tuple(point))
        return (to_manifold(*mesh) ^ probe).volume() > 0.5e-12

    hull = hull_mesh(part.points)
    clipped = clipped_junction(part, sections, only={0}, overlap=overlap, spare_quads=False)
    assert clipped is not None and valid(clipped)
    assert clipped[0][:, 0].max() <= 1 + overlap + 1e-9
    assert hull[0][:, 0].max() == pytest.approx(1.4)
    assert mesh_volume(*clipped) < mesh_volume(*hull)
    for s in sections:  # every quad's centre pushed half the overlap into its tube is inside
        assert holds(clipped, np.asarray(s.origin) + 0.5 * overlap * np.asarray(s.normal))
    # the -x side was not asked for: the hull's bulge past x = -1 stays
    assert clipped[0][:, 0].min() == pytest.approx(-1.4)
    everywhere = clipped_junction(part, sections, only=None, overlap=overlap, spare_quads=False)
    assert everywhere is not None and np.abs(everywhere[0][:, 0]).max() <= 1 + overlap + 1e-9
    # sparing: the x = 1 cut would cut the +y quad's corners off, so it is not made
    spared = clipped_junction(part, sections, only={0}, overlap=overlap, spare_quads=True)
    assert spared is not None and valid(spared)
    assert spared[0][:, 0].max() == pytest.approx(1.4)
    assert spared[0][:, 1].max() == pytest.approx(1 + overlap)  # the +y quad pushed into its tube


def test_buried_tube_is_exposed_by_clipping_its_junctions(monkeypatch, buried_quadruped):
    """A quadruped (seed 20, ground-truth skeleton) whose short branch's tube lies
    inside the junction hulls next to it: without the clipped-junction rebuild that
    branch owns no face; with it every branch keeps a tube, and the cage is still
    one closed shell without crossings."""
    from o3dcage.coarse import build as coarse_module

    shape, skel, sections = buried_quadruped
    every = {p.index for p in branch_paths(skel)}
    exposed = build_coarse_cage(shape, skel, sections)
    assert _check_cage(shape, skel, sections, exposed, 0) == every
    with monkeypatch.context() as m:
        m.setattr(coarse_module, "expose_buried_tubes", lambda *args: None)
        plain = build_coarse_cage(shape, skel, sections)
    assert _check_cage(shape, skel, sections, plain, 0) < every


def test_buried_tube_rebuild_clips_cone_junctions_last_when_they_would_swallow(monkeypatch, buried_quadruped):
    """A junction of ``keep`` (a cone junction) is clipped in the first round of
    trials only where its clipped hull swallows no section, in the last round
    anyway.  With every junction kept and every clipped hull swallowing, the first
    round has nothing to try and the last one is the plain rebuild, trial for trial."""
    from o3dcage.coarse import build as coarse_module
    from o3dcage.coarse import buried as buried_module

    shape, skel, sections = buried_quadruped
    calls = []
    real = buried_module.expose_buried_tubes

    def spy(*args):
        calls.append(args)
        return real(*args)

    monkeypatch.setattr(coarse_module, "expose_buried_tubes", spy)
    build_coarse_cage(shape, skel, sections)
    assert len(calls) == 1
    parts, meshes, secs, merge_tolerance, jitter, buried, keep = calls[0]
    assert buried and keep == set()  # no cone junction in this cage
    junctions = {k for k, p in enumerate(parts) if p.kind == "junction"}

    unions, events = [], []
    real_unite = buried_module.unite

    def unite(parts_, trial, *args):
        unions.append([trial[k] for k in sorted(junctions)])
        events.append("unite")
        return real_unite(parts_, trial, *args)

    def swallows(*args):
        events.append("swallows")
        return True

    monkeypatch.setattr(buried_module, "unite", unite)
    plain = real(parts, meshes, secs, merge_tolerance, jitter, buried, set())
    plain_unions, unions[:] = list(unions), []
    assert "swallows" not in events  # nothing kept: never asked
    events.clear()
    monkeypatch.setattr(buried_module, "swallows", swallows)
    kept = real(parts, meshes, secs, merge_tolerance, jitter, buried, junctions)
    assert plain is not None and kept is not None
    # the first round asks and builds nothing; the last one builds without asking
    first = events.index("unite")
    assert first > 0 and set(events[:first]) == {"swallows"} and set(events[first:]) == {"unite"}
    assert len(unions) == len(plain_unions) > 0
    for a, b in zip(unions, plain_unions):
        assert all(np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1]) for x, y in zip(a, b))
    assert np.array_equal(kept.vertices, plain.vertices) and np.array_equal(kept.faces, plain.faces)
    # the junctions it clipped are new meshes; every other part's mesh is the one it was given
    clipped = {k for k, (a, b) in enumerate(zip(meshes, kept.meshes)) if a is not b}
    assert clipped and clipped <= junctions
