"""The ring test on analytic tube cages whose rings are known."""
import numpy as np
import pytest

from o3dcage.records import NodeKind, Section
from o3dcage.verify.rings import RingRule, check_rings, is_ringed, largest_angular_gap


def _tube_cage(ring_heights: list[float], radius: float = 1.0, sides: int = 4) -> np.ndarray:
    """The vertices (k, 3) of a closed prism cage along z: one ring of ``sides`` vertices per height."""
    angles = 2.0 * np.pi * np.arange(sides) / sides
    rings = [np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.full(sides, z)])
             for z in ring_heights]
    return np.vstack(rings)


def _section(z: float, half: float = 0.7, normal=(0.0, 0.0, 1.0)) -> Section:
    quad = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    return Section(node=0, kind=NodeKind.JOINT, origin=np.array([0.0, 0.0, z]), normal=np.array(normal), quad=quad)


def test_a_ring_at_the_section_rings_it():
    cage = _tube_cage([0.0, 2.0, 4.0])
    assert is_ringed(cage, _section(2.0))
    # the quad's radius is 0.7 * sqrt(2) = 0.99; the slab reaches 0.35 of it, so a ring 0.3 off still counts
    assert is_ringed(cage, _section(2.3))


def test_a_spindle_without_a_ring_at_the_elbow_does_not():
    cage = _tube_cage([0.0, 4.0])  # one long spindle: vertices only at the ends
    assert not is_ringed(cage, _section(2.0))
    assert is_ringed(cage, _section(0.0)) and is_ringed(cage, _section(4.0))


def test_ring_vertices_beyond_the_slab_or_the_reach_do_not_count():
    cage = _tube_cage([0.0, 2.5, 4.0])
    radius = 0.7 * np.sqrt(2.0)
    assert not is_ringed(cage, _section(2.5 - 0.36 * radius))  # just outside the slab
    assert is_ringed(cage, _section(2.5 - 0.34 * radius))  # just inside
    wide = _tube_cage([0.0, 2.0, 4.0], radius=2.6 * radius)  # ring farther than 2.5 r in the plane
    assert not is_ringed(wide, _section(2.0))


def test_vertices_on_one_side_do_not_surround_the_axis():
    # five vertices in the slab, all within a half-plane: the largest gap is over 180 degrees
    angles = np.deg2rad([10.0, 40.0, 80.0, 120.0, 160.0])
    one_side = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(5)])
    assert not is_ringed(one_side, _section(0.0))
    three_round = np.column_stack([np.cos(np.deg2rad([0, 120, 240])), np.sin(np.deg2rad([0, 120, 240])), np.zeros(3)])
    assert is_ringed(three_round, _section(0.0))
    assert not is_ringed(three_round[:2], _section(0.0))  # two are fewer than three


def test_largest_gap_of_regular_directions():
    normal = np.array([0.0, 0.0, 1.0])
    for k in (3, 4, 7):
        a = 2.0 * np.pi * np.arange(k) / k
        radial = np.column_stack([np.cos(a), np.sin(a), np.zeros(k)])
        assert largest_angular_gap(radial, normal) == pytest.approx(2.0 * np.pi / k)
    assert largest_angular_gap(np.zeros((2, 3)), normal) == pytest.approx(2.0 * np.pi)


def test_check_rings_counts_a_tilted_chain():
    # a tube bent at 30 degrees: rings at the root, the elbow and the tip; a fourth section mid-forearm
    rot = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(0.5), -np.sin(0.5)], [0.0, np.sin(0.5), np.cos(0.5)]])
    upper = _tube_cage([0.0, 2.0])
    forearm = _tube_cage([1.0, 3.0]) @ rot.T + np.array([0.0, 0.0, 2.0]) - rot @ np.array([0.0, 0.0, 1.0]) * 1.0
    cage = np.vstack([upper, forearm])
    tilted = rot @ np.array([0.0, 0.0, 1.0])
    elbow = _section(2.0)
    mid = Section(node=1, kind=NodeKind.JOINT, origin=np.zeros(3), normal=tilted,
                  quad=_section(0.0).quad @ rot.T + np.array([0.0, 0.0, 2.0]) + tilted * 1.0)
    check = check_rings(cage, [_section(0.0), elbow, mid])
    assert check.ringed.tolist() == [True, True, False]
    assert check.count == 3 and check.ringed_count == 2 and check.fraction == pytest.approx(2 / 3)
    assert check.to_dict()["unringed"] == [2]
    strict = RingRule(min_vertices=9)
    assert not check_rings(cage, [elbow], strict).ringed[0]
