"""Verification on known enclosing / non-enclosing / self-intersecting pairs."""
from __future__ import annotations

import numpy as np
import pytest
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays

from o3dcage.geometry.intersect import self_intersecting_pairs, triangle_pairs_intersect
from o3dcage.verify.checks import verify_arrays


def test_enclosing_box_around_sphere():
    mv, mf = sphere_arrays(1.0)
    cv, cf = box_arrays((2.2, 2.2, 2.2))
    r = verify_arrays(mv, mf, cv, cf)
    assert r.ok and r.watertight and r.enclosing and not r.self_intersecting
    assert r.outside_volume == pytest.approx(0.0, abs=1e-12)
    assert r.max_outside_distance == 0.0
    assert r.min_gap == pytest.approx(0.1, abs=2e-3)
    assert r.volume_ratio == pytest.approx(2.2**3 / r.mesh_volume)
    assert r.faces == 12


def test_non_enclosing_box_reports_outside_part():
    mv, mf = sphere_arrays(1.0)
    cv, cf = box_arrays((2.2, 2.2, 1.6))  # the sphere's poles stick out by 0.2
    r = verify_arrays(mv, mf, cv, cf)
    assert r.watertight and not r.enclosing and not r.ok
    assert r.max_outside_distance == pytest.approx(0.2, abs=1e-2)
    # two spherical caps of height 0.2: 2 * pi h^2 (3 - h) / 3
    cap = 2 * np.pi * 0.2**2 * (3 * 1.0 - 0.2) / 3
    assert r.outside_volume == pytest.approx(cap, rel=0.05)


def test_open_cage_is_not_watertight():
    mv, mf = sphere_arrays(1.0)
    cv, cf = box_arrays((3, 3, 3))
    r = verify_arrays(mv, mf, cv, cf[1:])
    assert not r.watertight and not r.ok and r.details["boundary_edges"] == 3


def test_self_intersecting_cage_is_caught():
    mv, mf = sphere_arrays(0.2)
    a_v, a_f = box_arrays((1, 1, 1))
    b_v, b_f = box_arrays((1, 1, 1))
    # two overlapping boxes concatenated: closed and oriented per shell, but crossing
    cv = np.vstack([a_v, b_v + [0.5, 0.3, 0.2]])
    cf = np.vstack([a_f, b_f + len(a_v)])
    r = verify_arrays(mv, mf, cv, cf)
    assert r.self_intersecting and not r.ok


def test_touching_is_not_crossing():
    tri_a = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], dtype=float)
    touching = np.array([[[1, 0, 0], [2, 0, 0], [1, 0, 1]]], dtype=float)  # shares one vertex
    crossing = np.array([[[0.2, 0.2, -1], [0.3, 0.2, 1], [0.2, 0.3, 1]]], dtype=float)
    coplanar_overlap = np.array([[[0.1, 0.1, 0], [1, 0.1, 0], [0.1, 1, 0]]], dtype=float)
    coplanar_apart = np.array([[[2, 2, 0], [3, 2, 0], [2, 3, 0]]], dtype=float)
    got = triangle_pairs_intersect(
        np.repeat(tri_a, 4, axis=0), np.concatenate([touching, crossing, coplanar_overlap, coplanar_apart]), 1e-9
    )
    assert got.tolist() == [False, True, True, False]


def test_closed_convex_mesh_has_no_self_intersection():
    v, f = sphere_arrays(1.0, 32)
    assert len(self_intersecting_pairs(v, f, 1e-9)) == 0


def test_pair_test_agrees_with_the_full_separating_axis_set():
    """The early out on the two face normals changes nothing: compared with
    all eleven axes at once on random, vertex-sharing, coplanar and degenerate pairs."""
    from tests.reference.sat import overlap as _overlap
    from tests.reference.sat import unit as _unit

    def full(a, b, eps):
        ea, eb = np.roll(a, -1, axis=1) - a, np.roll(b, -1, axis=1) - b
        na, va = _unit(np.cross(ea[:, 0], ea[:, 1]))
        nb, vb = _unit(np.cross(eb[:, 0], eb[:, 1]))
        cu, cv = _unit(np.cross(ea[:, :, None, :], eb[:, None, :, :]).reshape(len(a), 9, 3))
        axes = np.concatenate([na[:, None], nb[:, None], cu], axis=1)
        valid = np.concatenate([va[:, None], vb[:, None], cv], axis=1)
        return _overlap(a, b, axes, valid).min(axis=1) > eps

    from tests.reference.sat import random_pairs

    k = 4000
    a, b, flat = random_pairs(k, 0, scale=0.3, share=0.5, flat=0.1, degenerate=0.02)
    for eps in (0.0, 1e-3):
        got = triangle_pairs_intersect(a, b, eps)
        assert 0 < got.sum() < k
        # non-coplanar pairs: exactly the eleven-axis answer (coplanar ones get the in-plane test)
        na = np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])
        nb = np.cross(b[:, 1] - b[:, 0], b[:, 2] - b[:, 0])
        skew = ~flat & (np.abs(np.einsum("kd,kd->k", na, nb)) < 0.999 * np.linalg.norm(na, axis=1) * np.linalg.norm(nb, axis=1))
        assert np.array_equal(got[skew], full(a, b, eps)[skew])


def test_status_name_is_the_enum_member_name():
    """``status_name`` gives the member's name whatever str() of the status
    spells (manifold3d 3.x: ``Error.NoError``; 4.x: the message ``No error``)."""
    from o3dcage.geometry.manifold_ops import status_name, to_manifold

    cv, cf = box_arrays((1.0, 1.0, 1.0))
    assert status_name(to_manifold(cv, cf)) == "NoError"
    assert status_name(to_manifold(cv, cf[1:])) == "NotManifold"  # an open box
