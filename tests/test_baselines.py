"""Baseline cages enclose strictly and verify."""
from __future__ import annotations

import pytest
from o3dcage.testing.analytic_shapes import box_arrays, manifold_arrays

from o3dcage.baselines import hull_cage, obb_cage
from o3dcage.mesh.shape import make_shape
from o3dcage.verify.checks import verify_arrays


def _l_shape():
    import manifold3d as m3d

    a = m3d.Manifold.cube([3.0, 1.0, 1.0])
    b = m3d.Manifold.cube([1.0, 3.0, 1.0])
    c = m3d.Manifold.sphere(0.6, 32).translate([3.0, 0.5, 0.5])
    return manifold_arrays(m3d.Manifold.batch_boolean([a, b, c], m3d.OpType.Add))


@pytest.mark.parametrize("builder", [hull_cage, obb_cage])
def test_baseline_encloses_with_gap(builder):
    v, f = _l_shape()
    shape = make_shape(v, f)
    offset = 0.01 * shape.bbox_diagonal
    cage = builder(shape, offset)
    r = verify_arrays(shape.vertices, shape.faces, cage.vertices, cage.faces)
    assert r.ok
    assert r.min_gap >= 0.999 * offset
    assert r.volume_ratio > 1.0


def test_obb_of_rotated_box_is_tight():
    import numpy as np
    from scipy.spatial.transform import Rotation

    v, f = box_arrays((1.0, 2.0, 4.0))
    v = v @ Rotation.from_euler("xyz", [30, 20, 10], degrees=True).as_matrix().T
    shape = make_shape(v, f)
    cage = obb_cage(shape, 0.0)
    r = verify_arrays(shape.vertices, shape.faces, cage.vertices, cage.faces)
    assert r.enclosing and len(cage.faces) == 12
    assert r.volume_ratio == pytest.approx(1.0, abs=1e-3)
    assert np.isfinite(r.cage_volume)
