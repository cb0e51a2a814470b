"""Rings kept through the inflation: the guard, the cuts at the section planes, the face budget."""
import numpy as np
import pytest

from o3dcage.config import InflateConfig, SectionsConfig, VerifyConfig
from o3dcage.inflate.ring_budget import dropped_sections, release_order, ring_capacity
from o3dcage.inflate.ring_guard import RingGuard
from o3dcage.inflate.section_cuts import cut_at_sections
from o3dcage.records import Cage, NodeKind, Section, mesh_volume
from o3dcage.verify.rings import RingRule, check_rings, section_frame


def _section(z: float, half: float = 0.4, kind: NodeKind = NodeKind.JOINT, tilt: float = 0.0) -> Section:
    normal = np.array([0.0, np.sin(tilt), np.cos(tilt)])
    quad = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    return Section(node=0, kind=kind, origin=np.array([0.0, 0.0, z]), normal=normal, quad=quad)


def _box_cage(height: float = 4.0) -> Cage:
    """A closed box 1 x 1 x height about the origin (12 triangles, outward)."""
    import manifold3d as m3d

    mesh = m3d.Manifold.cube([1.0, 1.0, height], True).to_mesh()
    v = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    f = np.asarray(mesh.tri_verts, dtype=np.int64)
    return Cage(vertices=v, faces=f, face_part=np.zeros(len(f), dtype=np.int32))


def _guard(sections, rule=RingRule()) -> RingGuard:
    return RingGuard.of([section_frame(s) for s in sections], rule=rule)


def test_cuts_put_a_ring_on_every_plane_and_keep_the_surface():
    from o3dcage.geometry.manifold_ops import to_manifold, status_name

    cage = _box_cage()
    sections = [_section(-1.0), _section(0.3, tilt=0.2), _section(1.2)]
    assert not check_rings(cage.vertices, sections).ringed.any()  # a box has corners at its ends only
    cut = cut_at_sections(cage, _guard(sections))
    assert check_rings(cut.vertices, sections).ringed.all()
    assert mesh_volume(cut.vertices, cut.faces) == pytest.approx(mesh_volume(cage.vertices, cage.faces), rel=1e-12)
    solid = to_manifold(cut.vertices, cut.faces)
    assert status_name(solid) == "NoError" and solid.genus() == 0
    assert len(cut.face_part) == len(cut.faces)
    # every new vertex lies on the box's surface: on a face plane |x| = 0.5 or |y| = 0.5
    on_side = np.isclose(np.abs(cut.vertices[:, :2]), 0.5).any(axis=1) | np.isclose(np.abs(cut.vertices[:, 2]), 2.0)
    assert on_side.all()


def test_a_collapse_that_breaks_a_ring_is_refused():
    angles = 2.0 * np.pi * np.arange(7) / 7  # gaps of 51 degrees
    ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(7)])
    far = np.array([[0.0, 0.0, 3.0], [0.2, 0.0, 3.5], [0.0, 0.2, 4.0]])
    v = np.vstack([ring, far])
    guard = _guard([_section(0.0, half=0.6)])
    assert guard.ringed(v).all()
    # ring vertices 0, 1, 2 each moved up out of the slab, merged with a far vertex
    edges = np.array([[0, 7], [1, 8], [2, 9]])
    positions = far + np.array([0.0, 0.0, 1.0])
    # with 0 and 1 gone the largest gap is 154 degrees; without 2 as well it is 206: refused
    assert guard.admissible_collapses(v, edges, positions, [0, 1, 2]) == [0, 1]
    assert guard.admissible_collapses(v, edges, positions, [2]) == [2]  # alone it leaves a ring
    assert guard.admissible_collapses(v, edges, positions, [2, 1, 0]) == [2, 1]
    # a collapse that keeps its vertex in the plane never breaks it
    assert guard.admissible_collapses(v, edges, ring[:3] * 0.9, [0, 1, 2]) == [0, 1, 2]


def test_lost_vertices_name_the_ring_a_move_breaks():
    angles = 2.0 * np.pi * np.arange(3) / 3
    v = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])
    guard = _guard([_section(0.0, half=0.6)])
    used = np.ones(3, dtype=bool)
    inward = v * 0.9
    assert len(guard.lost_vertices(v, inward, used)) == 0  # towards the axis: still a ring
    lifted = v.copy()
    lifted[0, 2] = 1.0
    assert sorted(guard.lost_vertices(v, lifted, used).tolist()) == [0, 1, 2]


def test_release_order_overlaps_then_leaves_then_closest_pairs():
    sections = [_section(0.0), _section(0.1, kind=NodeKind.JUNCTION_ARM), _section(3.0, kind=NodeKind.LEAF),
                _section(6.0), _section(7.5, kind=NodeKind.JUNCTION_ARM), _section(12.0)]
    order = release_order(sections)
    assert [r.index for r in order][:3] == [1, 2, 4]  # the overlapping arm, the leaf, the closer arm
    assert sorted(r.index for r in order) == list(range(6))
    assert "overlaps section 0" in order[0].reason and "leaf" in order[1].reason
    gone = dropped_sections(sections, order, [1, 2, 4], np.array([True, True, False, True, False, True]))
    assert [(d.index, d.kind) for d in gone] == [(2, "leaf"), (4, "junction_arm")]  # 1 is still ringed: kept


def test_ring_capacity_counts_the_vertices_of_a_budget():
    assert ring_capacity(160, 0, 4.0) == 20  # 82 vertices
    assert ring_capacity(160, 2, 4.0) == 19  # two handles cost 8 faces
    assert ring_capacity(10, 0, 4.0) == 1


def _inflate(case, max_faces: int = 160):
    from o3dcage.coarse.build import build_coarse_cage
    from o3dcage.inflate.driver import inflate_cage
    from o3dcage.sections.cut import cut_sections

    shape, skeleton, joints = case
    sections = cut_sections(shape, skeleton, joints, SectionsConfig())
    coarse = build_coarse_cage(shape, skeleton, sections)
    result = inflate_cage(shape, coarse, InflateConfig(max_faces=max_faces), VerifyConfig(), sections=sections)
    return sections, result


@pytest.mark.slow
def test_a_capsule_chain_keeps_a_ring_at_every_joint():
    from o3dcage.testing.synth_cases import chain_case

    sections, result = _inflate(chain_case())
    assert result.verification.ok and result.verification.faces <= 160
    assert not result.dropped
    joints = [s for s in sections if s.kind is NodeKind.JOINT]
    assert len(joints) == 2
    assert check_rings(result.cage.vertices, joints).ringed.all()
    assert check_rings(result.cage.vertices, sections).fraction == 1.0


@pytest.mark.slow
def test_the_face_budget_is_kept_and_what_it_drops_is_reported():
    from o3dcage.testing.synth_cases import star_case

    sections, result = _inflate(star_case(arms=6), max_faces=60)
    assert result.verification.ok
    assert result.verification.faces <= 60
    assert result.dropped  # six arms do not fit 60 faces with every ring
    ringed = check_rings(result.cage.vertices, sections).ringed
    for d in result.dropped:
        assert not ringed[d.index] and d.reason and d.kind == sections[d.index].kind.value
    kept = [s for k, s in enumerate(sections) if k not in {d.index for d in result.dropped}]
    assert check_rings(result.cage.vertices, kept).ringed_count >= 0.75 * len(kept)


@pytest.mark.slow
def test_the_pipeline_reports_the_sections_it_dropped():
    import o3dcage

    result = o3dcage.generate_cage(None, overrides=["inflate.max_faces=80", "joints=radius"])
    sections = result.stats["sections"]
    assert result.verification.ok and result.verification.faces <= 80
    assert sections["dropped"]  # 80 faces cannot hold a ring at every section of a character
    assert sections["planned"] == sections["count"] + len(sections["dropped"]) == len(result.sections) + len(
        sections["dropped"])
    for dropped in sections["dropped"]:
        assert dropped["reason"] and dropped["kind"] in {kind.value for kind in NodeKind}
    # the ring figures are those of the sections kept
    assert sections["ringed"] == check_rings(result.cage.vertices, result.sections).ringed_count
