"""Validation errors name what was measured; repairs are real; normalisation round trips."""
from __future__ import annotations

import numpy as np
import pytest

from o3dcage.config import ComponentsPolicy, InputConfig
from o3dcage.errors import InvalidMeshError
from o3dcage.records import mesh_volume
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays
from tests.shared import bad_meshes, shared_meshes
from o3dcage.mesh.topology import undirected_edges
from o3dcage.mesh.shape import load_shape, make_shape


def test_normalisation_round_trip_and_unit_sphere():
    v, f = box_arrays((2.0, 4.0, 6.0))
    v = v * 3.0 + np.array([10.0, -5.0, 2.0])
    s = make_shape(v, f)
    assert np.linalg.norm(s.vertices, axis=1).max() == pytest.approx(1.0)
    back = s.input_vertices()
    assert np.allclose(back[np.lexsort(back.T)], v[np.lexsort(v.T)], atol=1e-9)
    n = s.normalization
    x = np.random.default_rng(0).normal(size=(10, 3))
    assert np.allclose(n.from_unit(n.to_unit(x)), x)
    assert s.volume * n.scale**3 == pytest.approx(48.0 * 27.0)


def test_no_faces_nan_and_out_of_range():
    v, f = box_arrays()
    with pytest.raises(InvalidMeshError, match="no triangle faces"):
        make_shape(v, np.zeros((0, 3), dtype=int))
    bad = v.copy()
    bad[0, 1] = np.nan
    with pytest.raises(InvalidMeshError, match="1 vertex with NaN/Inf"):
        make_shape(bad, f)
    with pytest.raises(InvalidMeshError, match="outside 0"):
        make_shape(v, np.vstack([f, [[0, 1, len(v) + 3]]]))


def test_open_mesh_names_boundary_edges():
    v, f = sphere_arrays()
    with pytest.raises(InvalidMeshError, match=r"mesh has 3 boundary edges in 1 loops: not closed"):
        make_shape(v, f[1:])


def test_nonmanifold_edge():
    # two unit cubes that share exactly one edge: that edge has four faces
    v, f = box_arrays((1.0, 1.0, 1.0))
    v = v + 0.5
    v2 = np.vstack([v, v + [1.0, 1.0, 0.0]])
    f2 = np.vstack([f, f + len(v)])
    with pytest.raises(InvalidMeshError, match="mesh has 1 non-manifold edges"):
        make_shape(v2, f2)


def test_weld_degenerate_duplicates_and_repair_switch():
    v, f = box_arrays()
    # explode: every face gets its own vertices (like STL)
    v3 = v[f].reshape(-1, 3)
    f3 = np.arange(len(v3)).reshape(-1, 3)
    s = make_shape(v3, f3)
    assert len(s.vertices) == 8 and any("welded" in r for r in s.repairs)
    with pytest.raises(InvalidMeshError, match="duplicate vertices"):
        make_shape(v3, f3, InputConfig(repair=False))
    f_deg = np.vstack([f, [[0, 0, 1]]])
    s = make_shape(v, f_deg)
    assert len(s.faces) == len(f) and any("degenerate" in r for r in s.repairs)
    with pytest.raises(InvalidMeshError, match="degenerate faces"):
        make_shape(v, f_deg, InputConfig(repair=False))
    f_dup = np.vstack([f, f[:2]])
    s = make_shape(v, f_dup)
    assert len(s.faces) == len(f) and any("duplicate faces" in r for r in s.repairs)


def test_inside_out_and_inconsistent_orientation_are_fixed():
    v, f = box_arrays()
    s = make_shape(v, f[:, ::-1])
    assert s.volume > 0 and any("inside-out" in r for r in s.repairs)
    with pytest.raises(InvalidMeshError, match="inside-out"):
        make_shape(v, f[:, ::-1], InputConfig(repair=False))
    f_mixed = f.copy()
    f_mixed[::3] = f_mixed[::3, ::-1]
    s = make_shape(v, f_mixed)
    assert s.volume * s.normalization.scale**3 == pytest.approx(6.0)
    assert any("reoriented" in r for r in s.repairs)


def test_pinched_vertex_is_split():
    # two tetrahedra sharing exactly one vertex
    t = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    tf = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    v = np.vstack([t, -t[1:]])
    f2 = tf.copy()
    f2 = np.where(f2 == 0, 0, f2 + 3)
    f = np.vstack([tf, f2[:, ::-1]])
    s = make_shape(v, f)
    assert len(s.vertices) == 8 and any("pinched" in r for r in s.repairs)
    with pytest.raises(InvalidMeshError, match="pinched"):
        make_shape(v, f, InputConfig(repair=False))


def test_components_policies():
    v1, f1 = box_arrays((1, 1, 1))
    v2, f2 = box_arrays((2, 2, 2))
    v = np.vstack([v1, v2 + [5.0, 0, 0]])
    f = np.vstack([f1, f2 + len(v1)])
    s = make_shape(v, f)  # union of disjoint parts keeps both
    assert s.volume * s.normalization.scale**3 == pytest.approx(9.0, rel=1e-6)
    s = make_shape(v, f, InputConfig(components=ComponentsPolicy.largest))
    assert s.volume * s.normalization.scale**3 == pytest.approx(8.0, rel=1e-6)
    with pytest.raises(InvalidMeshError, match="2 components"):
        make_shape(v, f, InputConfig(components=ComponentsPolicy.error))
    # overlapping parts: union removes the overlap
    v = np.vstack([v2, v2 + [1.0, 0, 0]])
    f = np.vstack([f2, f2 + len(v2)])
    s = make_shape(v, f)
    assert s.volume * s.normalization.scale**3 == pytest.approx(12.0, rel=1e-6)


def test_flat_mesh_is_rejected():
    v, f = box_arrays((1.0, 1.0, 3e-7))
    with pytest.raises(InvalidMeshError, match="near zero"):
        make_shape(v, f)


def test_back_to_back_fin_is_dropped():
    v, f = box_arrays()
    fin = np.array([[0, 1, 2]])
    s = make_shape(v, np.vstack([f, fin, fin[:, ::-1]]))
    assert len(s.faces) == len(f) and any("back-to-back" in r for r in s.repairs)


@pytest.mark.shared
@pytest.mark.parametrize("path", shared_meshes(), ids=lambda p: p.name)
def test_every_shared_mesh_loads(path):
    s = load_shape(path)
    assert s.volume > 0 and np.linalg.norm(s.vertices, axis=1).max() == pytest.approx(1.0)


@pytest.mark.shared
@pytest.mark.parametrize("path", bad_meshes(), ids=lambda p: p.name)
def test_bad_meshes_fail_clearly_or_repair(path):
    try:
        s = load_shape(path)
    except InvalidMeshError as e:
        assert len(str(e).splitlines()) == 1 and any(ch.isdigit() for ch in str(e)) or "empty" in str(e)
    else:
        assert s.repairs, f"{path.name} loaded with no repair listed"
        assert s.volume > 0


def test_zero_area_face_that_closes_the_mesh_is_kept():
    """A sliver (vertex exactly on the opposite edge) left by a boolean: dropping it would cut a hole."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0, 0]], dtype=float)
    # a tetrahedron whose edge 0-1 is split by vertex 4 on one side only; (4, 0, 1) closes the seam
    f = np.array([[0, 2, 1], [0, 4, 3], [4, 1, 3], [0, 3, 2], [1, 2, 3], [4, 0, 1]])
    shape = make_shape(v, f, InputConfig(), name="sliver")
    assert len(shape.faces) == 6
    assert any("zero-area" in r for r in shape.repairs)
    _, counts, _ = undirected_edges(np.asarray(shape.faces))
    assert np.all(counts == 2)
    assert np.isclose(abs(mesh_volume(np.asarray(shape.vertices), np.asarray(shape.faces))), 1 / 6 / shape.normalization.scale**3)


def test_zero_area_face_on_an_open_seam_is_still_dropped():
    """Without the sliver's neighbours closing it, a zero-area face is dropped as before."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0, 0]], dtype=float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3], [4, 0, 1]])  # closed tetra + a stray sliver
    shape = make_shape(v, f, InputConfig(), name="stray")
    assert len(shape.faces) == 4
