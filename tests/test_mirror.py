"""Exact mirror images (o3dcage.symmetry.mirror) and the symmetry chain of o3dcage.coarse.plan."""
from __future__ import annotations

import manifold3d as m3d
import numpy as np
import pytest

from o3dcage.coarse.plan import sections_and_coarse
from o3dcage.config import CageConfig, SectionsConfig, SymmetryConfig, SymmetryMode
from o3dcage.errors import StageError
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.geometry.manifold_ops import from_manifold, status_name, to_manifold
from o3dcage.symmetry.mirror import _self_symmetric, mirror_glue, mirror_half, mirror_mismatch, mirror_sections
from o3dcage.records import Joints, NodeKind, Section, Skeleton, mesh_volume
from o3dcage.symmetry.detect import reflect
from o3dcage.testing.synth_cases import cage_asymmetry, from_synth, mirror_exact, section_asymmetry

#: a plane that is not a coordinate plane: x + 2y - z = 0.1 (unit normal)
TILTED = np.array([1.0, 2.0, -1.0, 0.1 * np.sqrt(6.0)]) / np.sqrt(6.0)


def test_glued_half_is_its_own_mirror_image_vertex_for_vertex():
    solid = m3d.Manifold.cube((1.0, 0.7, 0.5), center=True).rotate((20.0, 35.0, 10.0)).translate((0.3, 0.1, 0.0))
    solid = solid + m3d.Manifold.sphere(0.4, 24).translate((0.6, 0.5, -0.2))
    v, f = from_manifold(solid)
    gv, gf = mirror_glue(v, f, TILTED)
    assert status_name(to_manifold(gv, gf)) == "NoError"
    # every vertex has a mirror image among the vertices, and the glued solid is twice the kept half
    assert np.linalg.norm(reflect(gv, TILTED)[:, None] - gv[None], axis=2).min(axis=1).max() < 1e-12
    half = solid.trim_by_plane(tuple(TILTED[:3]), float(TILTED[3]))
    assert mesh_volume(gv, gf) == pytest.approx(2.0 * half.volume(), rel=1e-9)
    assert len(self_intersecting_pairs(gv, gf, eps=1e-9)) == 0
    assert mirror_mismatch(_shape(gv, gf), TILTED) < 1e-12
    assert mirror_mismatch(_shape(v, f), TILTED) > 1e-2


def test_glue_refuses_a_mesh_off_the_plane():
    v, f = from_manifold(m3d.Manifold.cube((1.0, 1.0, 1.0)).translate((-2.0, 0.0, 0.0)))
    with pytest.raises(StageError, match="empty"):
        mirror_glue(v, f, np.array([1.0, 0.0, 0.0, 0.0]))
    with pytest.raises(StageError, match="2 shells"):  # all on the positive side: it and its image apart
        mirror_glue(v, f, np.array([-1.0, 0.0, 0.0, 0.0]))


def _shape(v, f):
    from o3dcage.records import Normalization, Shape

    return Shape(vertices=v, faces=f, normalization=Normalization(center=np.zeros(3), scale=1.0), name="s")


def _square(center, normal, half, node=0, kind=NodeKind.JOINT):
    from o3dcage.testing.synth_cases import square_section

    sec = square_section(center, normal, half, node)
    return Section(node=node, kind=kind, origin=sec.origin, normal=sec.normal, quad=sec.quad)


def test_mirror_sections_keeps_the_positive_half_and_its_mirror_image():
    plane = np.array([1.0, 0.0, 0.0, 0.0])
    nodes = np.array([[0.0, 0.0, 0.0], [0.5, 0.1, 0.0], [-0.5, 0.1, 0.0], [0.0, 0.5, 0.0]])
    skel = Skeleton(nodes=nodes, radii=np.full(4, 0.1), edges=np.array([[0, 1], [0, 2], [0, 3]]))
    sections = (
        _square([0.5, 0.1, 0.0], [1.0, 0.1, 0.0], 0.1, node=1),
        _square([-0.47, 0.12, 0.01], [-1.0, 0.2, 0.0], 0.13, node=2),  # the other side: different
        _square([0.0, 0.5, 0.0], [0.0, 1.0, 0.0], 0.1, node=3),
    )
    assert section_asymmetry(sections, plane) > 1e-2
    out = mirror_sections(sections, skel, plane)
    assert len(out) == 3 and section_asymmetry(out, plane) < 1e-15
    assert sorted(s.node for s in out) == [1, 2, 3]  # the mirror image sits on the twin node
    twin = next(s for s in out if s.node == 2)
    assert np.allclose(twin.quad, reflect(sections[0].quad, plane))
    assert np.allclose(twin.normal, [-1.0, 0.1, 0.0] / np.linalg.norm([1.0, 0.1, 0.0]))


def test_a_section_on_the_plane_but_beside_it_covers_both_sides():
    plane = np.array([1.0, 0.0, 0.0, 0.0])
    # origin on the plane, normal in it, quad all on the negative side (one of two mirrored loops)
    quad = np.array([[-0.30, 0.0, -0.1], [-0.05, 0.0, -0.1], [-0.05, 0.0, 0.1], [-0.30, 0.0, 0.1]])
    sec = Section(node=0, kind=NodeKind.LEAF, origin=np.zeros(3), normal=np.array([0.1, 1.0, 0.0]) / np.sqrt(1.01),
                  quad=quad)
    out = _self_symmetric(sec, plane)
    assert section_asymmetry((out,), plane) < 1e-15
    assert abs(out.normal @ plane[:3]) < 1e-15
    # its box (in its plane) holds the old corners and their mirror images, projected onto that plane
    pts = np.concatenate([quad, reflect(quad, plane)])
    pts = pts - ((pts - out.origin) @ out.normal)[:, None] * out.normal
    u, w = out.quad[1] - out.quad[0], out.quad[3] - out.quad[0]
    cu = (pts - out.quad[0]) @ u / (u @ u)
    cw = (pts - out.quad[0]) @ w / (w @ w)
    assert cu.min() > -1e-12 and cu.max() < 1 + 1e-12 and cw.min() > -1e-12 and cw.max() < 1 + 1e-12


def test_mirror_half_skeleton_and_joints_are_symmetric():
    plane = np.array([1.0, 0.0, 0.0, 0.0])
    nodes = np.array([[0.02, 0.0, 0.0], [0.4, 0.0, 0.0], [0.8, 0.1, 0.0], [-0.45, 0.0, 0.0], [0.0, 0.6, 0.0]])
    skel = Skeleton(nodes=nodes, radii=np.full(5, 0.1), edges=np.array([[0, 1], [1, 2], [0, 3], [0, 4]]))
    joints = Joints(centers=np.array([[0.4, 0.0, 0.0], [-0.3, 0.0, 0.0]]), radii=np.full(2, 0.1), source="manual")
    s2, j2 = mirror_half(skel, joints, plane)
    mirrored = reflect(s2.nodes, plane)
    assert np.linalg.norm(mirrored[:, None] - s2.nodes[None], axis=2).min(axis=1).max() < 1e-15
    twin = np.linalg.norm(mirrored[:, None] - s2.nodes[None], axis=2).argmin(axis=1)
    edges = {tuple(sorted(e)) for e in s2.edges.tolist()}
    assert {tuple(sorted((twin[a], twin[b]))) for a, b in edges} == edges
    # the centre and the top on the plane, the two-node left arm and its mirror image (the right arm is gone)
    assert len(s2.nodes) == 6 and len(edges) == 5
    mj = reflect(j2.centers, plane)
    assert np.linalg.norm(mj[:, None] - j2.centers[None], axis=2).min(axis=1).max() < 1e-15
    assert len(j2.centers) == 2  # the positive side's joint and its mirror image; the other side's is gone


@pytest.fixture(scope="module")
def mirrored_tpose():
    """An exactly mirror-symmetric T-pose and a skeleton whose two sides differ in
    their nodes and joints (the right arm jittered, one joint on the left only)."""
    from data_synth.character import tpose_character

    shape, skel, joints = from_synth(tpose_character())
    shape = mirror_exact(shape)
    rng = np.random.default_rng(3)
    nodes = np.array(skel.nodes)
    right = nodes[:, 0] < -0.05
    nodes[right] += rng.normal(scale=0.015, size=(int(right.sum()), 3))
    skel = Skeleton(nodes=nodes, radii=skel.radii, edges=skel.edges)
    keep = joints.centers[:, 0] <= 0.05
    keep[np.flatnonzero(~keep)[0]] = True  # of the left side's joints, the first only
    joints = Joints(centers=joints.centers[keep], radii=joints.radii[keep], source="manual")
    return shape, skel, joints


def test_the_chain_makes_an_exact_mirror_symmetric_and_off_does_not(mirrored_tpose):
    shape, skel, joints = mirrored_tpose
    on = sections_and_coarse(shape, skel, joints, SectionsConfig(), SymmetryConfig(), CageConfig(), 0)
    off = sections_and_coarse(shape, skel, joints, SectionsConfig(), SymmetryConfig(mode=SymmetryMode.off),
                              CageConfig(), 0)
    assert on.facts["exact_mirror"] and on.facts["coarse_mirrored"] and on.facts["mirror_mismatch"] < 1e-6
    plane = on.plane
    assert section_asymmetry(on.sections, plane) <= 1e-6
    cage = on.coarse.cage
    assert cage_asymmetry(cage, plane) <= 1e-6
    assert status_name(to_manifold(cage.vertices, cage.faces)) == "NoError"
    assert mesh_volume(cage.vertices, cage.faces) > 0
    assert len(self_intersecting_pairs(cage.vertices, cage.faces, eps=1e-9)) == 0
    # the faces of each side keep parts of their own side: left and right arm tubes stay apart
    centroid_x = cage.vertices[cage.faces].mean(axis=1) @ plane[:3] - plane[3]
    left = set(cage.face_part[centroid_x > 0.2].tolist())
    right = set(cage.face_part[centroid_x < -0.2].tolist())
    assert left and right and not left & right
    assert not off.facts["exact_mirror"] and off.plane is None
    assert section_asymmetry(off.sections, plane) > 1e-3
    assert cage_asymmetry(off.coarse.cage, plane) > 1e-3


def test_a_mesh_that_is_nearly_its_mirror_image_is_not_mirrored():
    from data_synth.character import tpose_character

    shape, skel, joints = from_synth(tpose_character())  # symmetric by design, not vertex for vertex
    plan = sections_and_coarse(shape, skel, joints, SectionsConfig(), SymmetryConfig(), CageConfig(), 0)
    assert plan.plane is not None and plan.facts["mirror_mismatch"] > 1e-3
    assert not plan.facts["exact_mirror"] and not plan.facts["coarse_mirrored"]
    assert plan.skeleton is skel


def _moved(skel, moves):
    """The skeleton with the junction nodes of ``moves`` {rank by height: x in radii} moved in x."""
    nodes = np.array(skel.nodes)
    junctions = np.flatnonzero(skel.degree >= 3)
    junctions = junctions[np.argsort(nodes[junctions, 1])]  # pelvis first, then the chest
    for rank, x in moves.items():
        k = junctions[rank]
        nodes[k, 0] = x * skel.radii[k]
    return Skeleton(nodes=nodes, radii=skel.radii, edges=skel.edges)


def test_a_half_skeleton_that_falls_apart_gives_way_to_the_other_half():
    from data_synth.character import tpose_character

    shape, skel, joints = from_synth(tpose_character())
    shape = mirror_exact(shape)
    # the pelvis (the one node joining spine and legs) off the plane, on the negative side: the
    # positive half keeps no link between the spine and the legs, the negative half does
    skel = _moved(skel, {0: -3.0})
    plan = sections_and_coarse(shape, skel, joints, SectionsConfig(), SymmetryConfig(), CageConfig(), 0)
    assert plan.facts["exact_mirror"] and plan.facts["coarse_mirrored"]
    assert section_asymmetry(plan.sections, plan.plane) <= 1e-6
    assert cage_asymmetry(plan.coarse.cage, plan.plane) <= 1e-6


def test_a_skeleton_whose_halves_both_fall_apart_is_not_mirrored():
    from data_synth.character import tpose_character

    shape, skel, joints = from_synth(tpose_character())
    shape = mirror_exact(shape)
    skel = _moved(skel, {0: -3.0, 1: 3.0})  # the pelvis on one side, the chest on the other
    plan = sections_and_coarse(shape, skel, joints, SectionsConfig(), SymmetryConfig(), CageConfig(), 0)
    assert plan.facts["mirror_mismatch"] < 1e-6
    assert not plan.facts["exact_mirror"] and not plan.facts["coarse_mirrored"]
    assert "falls apart" in plan.facts["mirror_refused"]
    assert plan.skeleton is skel  # the chain ran on the skeleton as given
    cage = plan.coarse.cage
    solid = to_manifold(cage.vertices, cage.faces)
    assert status_name(solid) == "NoError" and len(solid.decompose()) == 1
    assert len(self_intersecting_pairs(cage.vertices, cage.faces, eps=1e-9)) == 0
