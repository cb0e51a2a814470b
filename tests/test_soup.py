"""Triangle soups as input: the proxy, the verification on the input, and the input modes."""
from __future__ import annotations

import numpy as np
import pytest

from o3dcage.config import InputConfig, InputMode, ProxyConfig
from o3dcage.errors import InvalidMeshError, NotClosedError
from o3dcage.geometry.enclosure import enclosure
from o3dcage.geometry.manifold_ops import status_name, to_manifold
from o3dcage.mesh.input import load_arrays
from o3dcage.mesh.proxy import build_proxy
from o3dcage.mesh.soup import make_soup
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays
from o3dcage.testing.cages import winding_numbers
from o3dcage.verify.checks import verify_arrays, with_input_enclosure


def _soup_arrays() -> tuple[np.ndarray, np.ndarray]:
    """An open sphere (a cap cut off), a box through it, a copy of the box shifted by 1 %, and
    one lone triangle beside them: open, overlapping, doubled and with a flat sheet."""
    sv, sf = sphere_arrays(1.0, 24)
    centroids = sv[sf].mean(axis=1)
    sf = sf[centroids[:, 2] < 0.8]
    bv, bf = box_arrays((0.6, 0.6, 2.4))
    bv = bv + [0.0, 0.0, 0.9]
    lone = np.array([[2.0, 0.0, 0.0], [2.5, 0.2, 0.1], [2.1, 0.6, -0.3]])
    parts = [(sv, sf), (bv, bf), (bv * 1.01, bf), (lone, np.array([[0, 1, 2]]))]
    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    return np.vstack([v for v, _ in parts]), np.vstack([f + o for (_, f), o in zip(parts, offsets)])


def _triangle_points(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(7 m, 3) points of every triangle: its corners, edge midpoints and centroid."""
    tri = vertices[faces]
    mids = 0.5 * (tri + np.roll(tri, -1, axis=1))
    return np.concatenate([tri.reshape(-1, 3), mids.reshape(-1, 3), tri.mean(axis=1)])


def test_proxy_is_closed_and_contains_every_input_triangle():
    v, f = _soup_arrays()
    soup = make_soup(v, f, name="soup")
    proxy = build_proxy(soup, ProxyConfig(grid_points=60000))
    assert status_name(to_manifold(proxy.vertices, proxy.faces)) == "NoError"
    # an independent inside test: the proxy's winding number about points of every triangle
    winding = winding_numbers(proxy.vertices, proxy.faces, _triangle_points(soup.vertices, soup.faces))
    assert winding.min() > 0.99
    held = enclosure(proxy.vertices, proxy.faces, soup.vertices, soup.faces)
    assert held.encloses and held.crossing_pairs == 0
    # the enclosed space is filled, not a shell: the sphere's centre is inside the proxy
    assert winding_numbers(proxy.vertices, proxy.faces, np.zeros((1, 3)))[0] > 0.99
    # and the surface stays near the input: within margin + a grid cell of the lone triangle
    assert proxy.facts.margin < 0.2
    assert proxy.vertices[:, 0].max() < 2.5 + proxy.facts.margin + 2 * proxy.facts.edge_length


def test_verification_catches_a_cage_that_misses_one_input_triangle():
    v, f = _soup_arrays()
    lo, hi = v.min(axis=0) - 0.1, v.max(axis=0) + 0.1
    cv, cf = box_arrays(tuple(hi - lo))
    cv = cv + 0.5 * (lo + hi)
    base = verify_arrays(cv, cf, cv, cf)  # a watertight cage checked against itself
    assert with_input_enclosure(base, v, f, cv, cf).enclosing_input
    # shrink the box along x so that the lone triangle (x >= 2) is left out: three vertices outside
    short = cv.copy()
    short[:, 0] = np.minimum(short[:, 0], 1.9)
    missed = with_input_enclosure(verify_arrays(short, cf, short, cf), v, f, short, cf)
    assert not missed.enclosing_input and not missed.ok
    assert missed.details["input"]["outside_vertices"] == 3


def test_verification_catches_a_triangle_that_crosses_the_cage_with_its_vertices_inside():
    # an L-shaped cage (two boxes united) and one triangle reaching from one arm to the other
    # over the notch: all three vertices inside, the triangle crossing the cage
    import manifold3d as m3d

    from o3dcage.geometry.manifold_ops import from_manifold

    arm_x = m3d.Manifold.cube([4.0, 1.0, 1.0])
    arm_y = m3d.Manifold.cube([1.0, 4.0, 1.0])
    cv, cf = from_manifold(arm_x + arm_y)
    tri_v = np.array([[3.5, 0.5, 0.5], [0.5, 3.5, 0.5], [0.5, 0.5, 0.5]])
    tri_f = np.array([[0, 1, 2]])
    base = verify_arrays(cv, cf, cv, cf)
    checked = with_input_enclosure(base, tri_v, tri_f, cv, cf)
    assert checked.details["input"]["outside_vertices"] == 0
    assert checked.details["input"]["crossing_pairs"] > 0 and not checked.enclosing_input


def test_auto_mode_takes_a_closed_mesh_as_closed_and_an_open_one_as_a_soup():
    v, f = sphere_arrays(1.0, 20)
    closed = load_arrays(v, f, InputConfig())
    assert closed.mode == InputMode.closed and closed.soup is None
    assert len(closed.shape.faces) == len(f)
    opened = load_arrays(v, f[3:], InputConfig(proxy=ProxyConfig(grid_points=40000)))
    assert opened.mode == InputMode.soup and "boundary edges" in opened.soup.reason
    assert len(opened.soup.faces) == len(f) - 3
    assert opened.facts()["mode"] == "soup" and opened.facts()["proxy"]["faces"] == len(opened.shape.faces)
    with pytest.raises(NotClosedError, match="boundary edges"):
        load_arrays(v, f[3:], InputConfig(mode=InputMode.closed))
    forced = load_arrays(v, f, InputConfig(mode=InputMode.soup, proxy=ProxyConfig(grid_points=40000)))
    assert forced.mode == InputMode.soup and forced.soup.reason == "input.mode=soup"


def test_what_cannot_be_wrapped_still_raises():
    points = np.random.default_rng(0).normal(size=(50, 3))
    with pytest.raises(InvalidMeshError, match="point cloud"):
        load_arrays(points, np.zeros((0, 3), dtype=np.int64), InputConfig())
    line = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]])
    with pytest.raises(InvalidMeshError, match="no area") as caught:
        load_arrays(line, np.array([[0, 1, 2], [1, 2, 3]]), InputConfig(mode=InputMode.soup))
    assert not isinstance(caught.value, NotClosedError)
    bad = np.array([[0.0, 0, 0], [1.0, 0, 0], [np.nan, 1.0, 0]])
    with pytest.raises(InvalidMeshError, match="NaN"):
        load_arrays(bad, np.array([[0, 1, 2]]), InputConfig())


def test_a_soup_cage_is_verified_on_the_input():
    from o3dcage.pipeline import generate_cage
    from o3dcage.report.summary import build_report

    v, f = _soup_arrays()
    result = generate_cage((v, f), overrides=["cage=obb", "input.proxy.grid_points=40000"])
    assert result.input_facts["mode"] == "soup"
    ver = result.verification
    assert ver.enclosing_input and ver.ok
    held = enclosure(result.cage.vertices, result.cage.faces, v, f)
    assert held.encloses
    report = build_report(result=result)
    assert report["input"]["mode"] == "soup" and report["verification"]["enclosing_input"] is True


def test_the_shrink_toward_the_soup_keeps_every_triangle_inside_and_tightens():
    from o3dcage.config import InflateConfig
    from o3dcage.inflate.soup_shrink import shrink_to_soup
    from o3dcage.mesh.proxy import build_proxy
    from o3dcage.records import Cage, mesh_volume

    v, f = _soup_arrays()
    soup = make_soup(v, f)
    proxy = build_proxy(soup, ProxyConfig(grid_points=40000))
    # the proxy as the cage to shrink: it holds the soup a margin away
    cage = Cage.unlabelled(proxy.vertices, proxy.faces)
    shrunk = shrink_to_soup(cage, soup.vertices, soup.faces, InflateConfig())
    assert shrunk.facts["kept"]
    moved = shrunk.cage
    assert enclosure(moved.vertices, moved.faces, soup.vertices, soup.faces).encloses
    assert mesh_volume(moved.vertices, moved.faces) < mesh_volume(proxy.vertices, proxy.faces)
    assert status_name(to_manifold(moved.vertices, moved.faces)) == "NoError"


def test_o3dcage_verify_checks_an_external_cage_against_a_soup(tmp_path):
    import json
    import subprocess
    import sys

    from o3dcage import api
    from o3dcage.mesh.io import write_mesh

    v, f = _soup_arrays()
    lo, hi = v.min(axis=0) - 0.1, v.max(axis=0) + 0.1
    cv, cf = box_arrays(tuple(hi - lo))
    cv = cv + 0.5 * (lo + hi)
    mesh = write_mesh(tmp_path / "soup.obj", v, f)
    cage = write_mesh(tmp_path / "box.obj", cv, cf)
    assert api.verify_cage((v, f), (cv, cf), overrides=["input.proxy.grid_points=40000"]).ok
    short = cv.copy()
    short[:, 0] = np.minimum(short[:, 0], 1.9)  # leaves the lone triangle out
    assert not api.verify_cage((v, f), (short, cf), overrides=["input.proxy.grid_points=40000"]).enclosing_input
    code = "import sys; from o3dcage.apps.cli import verify_main; sys.argv[0] = 'o3dcage-verify'; verify_main()"
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-c", code, f"input={mesh}", f"cage={cage}", f"output.dir={out}",
                        "output.html=false", "input.proxy.grid_points=40000"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["input"]["mode"] == "soup" and report["verification"]["enclosing_input"] is True
