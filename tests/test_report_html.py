"""report.html and the headless renders: images embedded, facts present, geometry drawn where it is."""
from __future__ import annotations

import base64
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays

from o3dcage.report import render
from o3dcage.mesh.io import write_mesh
from o3dcage.records import Cage, CageResult, Joints, NodeKind, Normalization, Section, Shape, Skeleton
from o3dcage.report.summary import build_report
from o3dcage.report.html import report_html, verification_result, write_report_html
from o3dcage.verify.checks import verify_arrays

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _cli(entry: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    code = f"import sys; from o3dcage.apps.cli import {entry}; sys.argv[0] = 'o3dcage'; {entry}()"
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def embedded_pngs(page: str) -> list[np.ndarray]:
    """Every data-URI PNG of an HTML page, decoded to (h, w, 4) float arrays."""
    from matplotlib.image import imread

    images = []
    for data in re.findall(r'<img [^>]*src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page):
        raw = base64.b64decode(data)
        assert raw.startswith(PNG_MAGIC)
        images.append(imread(io.BytesIO(raw), format="png"))
    return images


def assert_offline(page: str) -> None:
    """The page loads nothing: every script is inline, no stylesheet, frame or remote image or font."""
    scripts = re.findall(r"<script\b[^>]*>", page)
    assert scripts and not [tag for tag in scripts if "src=" in tag]
    for pattern in (r"<link\b", r"<iframe\b", r"<embed\b", r"<object\b", r'<img [^>]*src="(?!data:)',
                    r"@import", r"url\(\s*['\"]?https?:"):
        assert not re.search(pattern, page, re.IGNORECASE), pattern


def fact(page: str, key: str) -> str:
    match = re.search(rf'data-fact="{key}">(.*?)</td>', page)
    assert match, f"fact {key} missing"
    return re.sub(r"<[^>]+>", "", match.group(1))


def orange_pixels(image: np.ndarray) -> int:
    """Pixels with the cage's orange hue (red well above blue)."""
    r, b = image[..., 0], image[..., 2]
    return int(np.count_nonzero((r - b > 0.25) & (r > 0.5)))


def grey_blue_pixels(image: np.ndarray) -> int:
    """Pixels of the shaded grey-blue mesh (possibly behind the translucent cage): not background,
    low saturation."""
    rgb = image[..., :3]
    spread = rgb.max(axis=-1) - rgb.min(axis=-1)
    return int(np.count_nonzero((rgb.sum(axis=-1) < 2.6) & (rgb.max(axis=-1) > 0.2) & (spread < 0.2)))


def test_cli_run_writes_self_contained_report_html(tmp_path):
    mesh = write_mesh(tmp_path / "ball.obj", *sphere_arrays(1.0, 32))
    out = tmp_path / "out"
    r = _cli("main", f"input={mesh}", "cage=obb", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    report = json.loads((out / "report.json").read_text())
    page = (out / "report.html").read_text()
    assert_offline(page)  # nothing fetched: plotly.js is inline
    assert 'id="view3d"' in page and "Plotly.newPlot" in page
    images = embedded_pngs(page)
    assert len(images) == 2  # mesh + cage views, timing chart (no skeleton for obb)
    views, timing = images
    assert views.shape[1] > 2.5 * views.shape[0]  # three panels side by side
    assert orange_pixels(views) > 2000 and grey_blue_pixels(views) > 2000
    assert timing.std() > 0.05
    ver = report["verification"]
    assert fact(page, "watertight") == "yes" and fact(page, "enclosing") == "yes"
    assert fact(page, "self_intersecting") == "no"
    assert re.search(r'data-fact="self_intersecting"><span class="good">no', page)  # "no" is the good answer here
    assert re.search(r'data-fact="enclosing"><span class="good">yes', page)
    assert fact(page, "faces") == "12"
    assert float(fact(page, "volume_ratio")) == pytest.approx(ver["volume_ratio"], rel=1e-5)
    assert float(fact(page, "min_gap")) == pytest.approx(ver["min_gap"], rel=1e-5, abs=1e-12)
    assert float(fact(page, "outside_volume")) == pytest.approx(ver["outside_volume"], abs=1e-12)
    assert "method <b>obb</b> does not build them" in page
    for stage in report["timings"]:
        assert f"<td>{stage}</td>" in page


def test_cli_run_with_html_off_writes_no_page(tmp_path):
    mesh = write_mesh(tmp_path / "ball.obj", *sphere_arrays(1.0, 16))
    out = tmp_path / "out"
    r = _cli("main", f"input={mesh}", "cage=obb", f"output.dir={out}", "output.html=false", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (out / "report.json").is_file() and (out / "report.md").is_file()
    assert not (out / "report.html").exists()


def test_verify_cli_writes_report_html_for_external_cage(tmp_path):
    mesh = write_mesh(tmp_path / "ball.off", *sphere_arrays(1.0, 24))
    small = write_mesh(tmp_path / "small.obj", *box_arrays((1.5, 1.5, 1.5)))
    out = tmp_path / "v"
    r = _cli("verify_main", f"mesh={mesh}", f"cage={small}", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 1  # the box is too small: not enclosing
    page = (out / "report.html").read_text()
    assert fact(page, "enclosing") == "no" and 'class="status failed"' in page
    assert re.search(r'data-fact="enclosing"><span class="bad">no', page)
    assert "does not enclose" in page
    images = embedded_pngs(page)
    assert len(images) == 2 and orange_pixels(images[0]) > 1000


def _result_with_cage(mesh, cage, **extra) -> CageResult:
    v, f = mesh
    cv, cf = cage
    shape = Shape(vertices=v, faces=f, normalization=Normalization.identity(), name="test")
    ver = verify_arrays(v, f, cv, cf, _verify_cfg())
    return CageResult(cage=Cage.unlabelled(cv, cf), verification=ver, shape=shape, method="mat",
                      timings={"load": 0.1, "cage": 0.2, "verify": 0.3, "total": 0.6}, **extra)


def _verify_cfg():
    from o3dcage.config import VerifyConfig

    return VerifyConfig()


def test_report_html_draws_skeleton_joints_and_sections(tmp_path):
    mesh = sphere_arrays(0.5, 24)
    cage = box_arrays((1.2, 1.2, 1.2))
    nodes = np.array([[0.0, -0.4, 0.0], [0.0, 0.0, 0.0], [0.0, 0.4, 0.0], [0.3, 0.0, 0.0]])
    skeleton = Skeleton(nodes=nodes, radii=np.full(4, 0.1), edges=np.array([[0, 1], [1, 2], [1, 3]]))
    joints = Joints(centers=nodes[[1]], radii=np.array([0.15]), source="radius")
    quad = np.array([[-0.2, 0.2, -0.2], [0.2, 0.2, -0.2], [0.2, 0.2, 0.2], [-0.2, 0.2, 0.2]])
    sections = (Section(node=2, kind=NodeKind.LEAF, origin=[0, 0.2, 0], normal=[0, 1, 0], quad=quad),)
    result = _result_with_cage(mesh, cage, skeleton=skeleton, joints=joints, sections=sections)
    report = build_report(result=result, input_path="ball.obj")
    path = write_report_html(tmp_path / "report.html", report, result)
    page = path.read_text()
    assert "Skeleton, joints and sections" in page
    images = embedded_pngs(page)
    assert len(images) == 3
    skel = images[1]
    r, g, b = skel[..., 0], skel[..., 1], skel[..., 2]
    assert np.count_nonzero((g - r > 0.25) & (g - b > 0.25)) > 20  # green leaf nodes / leaf section
    assert np.count_nonzero((r - g > 0.4) & (r - b > 0.4)) > 10  # red branch node
    assert np.count_nonzero((b - r > 0.25) & (b > 0.35) & (g < 0.4)) > 100  # dark blue skeleton edges


def test_depth_map_hides_points_behind_the_mesh():
    v, f = sphere_arrays(1.0, 32)
    basis = render.VIEWS[0].basis()  # looks along -z: depth = z
    xy, depth = render._project(v, basis)
    dmap = render.DepthMap(xy, depth, f.astype(np.int64), xy.min(axis=0), 2.0 / 120)
    points = np.array([[0.0, 0.0, -1.5], [0.0, 0.0, 1.5], [0.3, -0.2, -0.5], [1.4, 0.0, -3.0]])
    pxy, pdepth = render._project(points, basis)
    hidden = dmap.hidden(pxy, pdepth, tolerance=1e-3)
    assert hidden.tolist() == [True, False, True, False]  # behind, in front, inside, beside the silhouette


def test_display_mesh_simplifies_big_meshes_and_keeps_their_extent():
    v, f = sphere_arrays(1.0, 256)
    assert len(f) > 30000
    dv, df = render.display_mesh(v, f, max_faces=4000)
    assert 800 <= len(df) <= 1.3 * 4000
    assert np.allclose(dv.min(axis=0), v.min(axis=0), atol=0.05) and np.allclose(dv.max(axis=0), v.max(axis=0), atol=0.05)
    small_v, small_f = box_arrays()
    sv, sf = render.display_mesh(small_v, small_f, max_faces=4000)
    assert len(sf) == len(small_f)


def test_cage_overlay_only_where_the_cage_is():
    mesh = sphere_arrays(0.5, 24)
    cage = box_arrays((1.2, 1.2, 1.2))
    from matplotlib.image import imread

    with_cage = imread(io.BytesIO(render.render_cage_views(*mesh, *cage)), format="png")
    without = imread(io.BytesIO(render.render_cage_views(*mesh)), format="png")
    assert orange_pixels(with_cage) > 3000 and orange_pixels(without) == 0
    assert grey_blue_pixels(without) > 3000


def test_pareto_front():
    faces = np.array([10, 20, 30, 20, 40, 10])
    cv = np.array([3.0, 2.0, 1.5, 2.5, 1.5, 3.0])
    # (20, 2.5) is dominated by (20, 2.0); (40, 1.5) by (30, 1.5); the two (10, 3.0) tie and both stay
    assert render.pareto_front(faces, cv).tolist() == [True, True, True, False, False, True]


def test_report_html_without_result_shows_error_and_no_images():
    from o3dcage.errors import InvalidMeshError

    report = build_report(error=InvalidMeshError("mesh has 4 boundary edges: not closed", boundary_edges=4),
                          input_path="<b>odd</b>.obj")
    page = report_html(report, None)
    assert "mesh has 4 boundary edges" in page and "&lt;b&gt;odd&lt;/b&gt;.obj" in page
    assert "data:image/png" not in page and 'class="status invalid_input"' in page


def test_verification_result_renders_like_a_run(tmp_path):
    mv, mf = sphere_arrays(1.0, 16)
    cv, cf = box_arrays((2.2, 2.2, 2.2))
    shape = Shape(vertices=mv, faces=mf, normalization=Normalization.identity(), name="ball")
    ver = verify_arrays(mv, mf, cv, cf, _verify_cfg())
    result = verification_result(shape, cv, cf, ver, {"load": 0.01, "verify": 0.02, "total": 0.03})
    assert result.method == "external" and len(result.cage.faces) == 12 and result.skeleton is None
    page = report_html({"status": "ok", "input": {"path": "ball"}, "verification": ver.to_dict(),
                        "timings": dict(result.timings)}, result)
    assert len(embedded_pngs(page)) == 2


# --------------------------------------------------------------------------- the interactive 3D view
def _traces_named(view, prefix: str) -> list:
    return [t for t in view.figure.data if t.name and t.name.startswith(prefix)]


def _finite_points(trace) -> np.ndarray:
    """(p, 3) float64 points of a trace, the NaN gap rows dropped."""
    xyz = np.stack([np.asarray(trace.x, dtype=np.float64), np.asarray(trace.y, dtype=np.float64),
                    np.asarray(trace.z, dtype=np.float64)], axis=1)
    return xyz[np.isfinite(xyz).all(axis=1)]


def _segment_key(a: np.ndarray, b: np.ndarray) -> tuple:
    """A segment's two ends (3,), rounded, in a fixed order: the same key for a-b and b-a."""
    return tuple(sorted([tuple(np.round(a, 5).tolist()), tuple(np.round(b, 5).tolist())]))


def _segments(trace) -> list[tuple]:
    """The :func:`_segment_key` of each line segment a line trace draws (consecutive points, not across a NaN gap)."""
    xyz = np.stack([np.asarray(trace.x, dtype=np.float64), np.asarray(trace.y, dtype=np.float64),
                    np.asarray(trace.z, dtype=np.float64)], axis=1)
    return [_segment_key(a, b) for a, b in zip(xyz[:-1], xyz[1:]) if np.isfinite(a).all() and np.isfinite(b).all()]


def _small_run(stats: dict) -> CageResult:
    """A ball in a box with a three-branch skeleton, one learned joint and two sections."""
    nodes = np.array([[0.0, -0.4, 0.0], [0.0, 0.0, 0.0], [0.0, 0.4, 0.0], [0.3, 0.0, 0.0]])
    skeleton = Skeleton(nodes=nodes, radii=np.full(4, 0.1), edges=np.array([[0, 1], [1, 2], [1, 3]]))
    joints = Joints(centers=nodes[[1]], radii=np.array([0.15]), source="pointnet2")
    square = np.array([[-0.2, 0.0, -0.2], [0.2, 0.0, -0.2], [0.2, 0.0, 0.2], [-0.2, 0.0, 0.2]])
    sections = (Section(node=2, kind=NodeKind.LEAF, origin=[0, 0.2, 0], normal=[0, 1, 0], quad=square + [0, 0.2, 0]),
                Section(node=0, kind=NodeKind.LEAF, origin=[0, -0.2, 0], normal=[0, 1, 0], quad=square - [0, 0.2, 0]))
    result = _result_with_cage(sphere_arrays(0.5, 24), box_arrays((1.2, 1.2, 1.2)), skeleton=skeleton, joints=joints,
                               sections=sections)
    result.stats.update(stats)
    return result


def test_view3d_draws_every_layer_and_colours_the_unringed_sections():
    from o3dcage.report import view3d

    result = _small_run({"sections": {"count": 2, "ringed": 1, "unringed": [1]}})
    view = view3d.build_view3d(result)
    data = view.figure.data
    mesh, shell, edges = data[view.moving.mesh], data[view.moving.cage_shell], data[view.moving.cage_edges]
    assert mesh.type == "mesh3d" and len(mesh.i) == len(result.shape.faces) and not view.mesh.simplified
    assert shell.type == "mesh3d" and len(shell.i) == 12 and shell.opacity < 0.5  # translucent box
    segments = _segments(edges)
    box_v, box_f = box_arrays((1.2, 1.2, 1.2))
    box_edges = {_segment_key(box_v[a], box_v[b]) for a, b in render.unique_edges(box_f).tolist()}
    assert len(segments) == 18 and set(segments) == box_edges  # each of the box's edges once
    assert len(np.asarray(edges.x)) < 2 * 18  # chained into strips: fewer points than two per edge
    (skeleton,) = _traces_named(view, "skeleton")
    assert len(_finite_points(skeleton)) == 2 * 3
    (joints,) = _traces_named(view, "joints: learned (PointNet++)")
    sphere_points = _finite_points(joints)
    assert np.allclose(np.linalg.norm(sphere_points - result.joints.centers[0], axis=1), 0.15, rtol=1e-5)
    (ringed,) = _traces_named(view, "sections ringed by the cage (1)")
    (unringed,) = _traces_named(view, "sections not ringed by the cage (1)")
    assert ringed.line.color == view3d.RINGED_COLOR and unringed.line.color == render.UNRINGED_COLOR
    assert ringed.line.color != unringed.line.color
    for trace, section in ((ringed, result.sections[0]), (unringed, result.sections[1])):
        points = _finite_points(trace)
        assert len(points) == 5 and np.allclose(points[:4], section.quad, atol=1e-6)  # closed quad
        assert np.allclose(points[4], points[0])
    legend = {t.legendgroup for t in data if t.showlegend is not False}
    assert len(legend) == len([t for t in data if t.showlegend is not False])  # one toggle per layer


def test_view3d_without_ring_test_draws_sections_in_one_colour():
    from o3dcage.report import view3d

    view = view3d.build_view3d(_small_run({}))
    (sections,) = _traces_named(view, "sections")
    assert "ring test not run" in sections.name and sections.line.color == view3d.SECTION_COLOR
    assert len(_finite_points(sections)) == 2 * 5


def test_report_page_embeds_the_3d_view_offline(tmp_path):
    result = _small_run({"sections": {"count": 2, "ringed": 1, "unringed": [1]}})
    page = write_report_html(tmp_path / "report.html", build_report(result=result, input_path="ball.obj"),
                             result).read_text()
    assert_offline(page)
    assert page.count('id="view3d"') == 1 and "Plotly.newPlot" in page
    assert len(page) > 3_000_000  # plotly.js itself is in the page
    assert "shown simplified" not in page
    assert page.index("<h2>3D view</h2>") < page.index("<h2>Mesh and cage</h2>")
    assert len(embedded_pngs(page)) == 3  # the PNG views stay


def test_report_page_of_a_100k_face_mesh_stays_under_15_mb(tmp_path):
    from o3dcage.records import Verification
    from o3dcage.report import view3d

    v, f = sphere_arrays(1.0, 448)
    assert len(f) >= 100_000
    cv, cf = box_arrays((2.2, 2.2, 2.2))
    shape = Shape(vertices=v, faces=f, normalization=Normalization.identity(), name="ball")
    verification = Verification(watertight=True, enclosing=True, self_intersecting=False, cage_volume=10.648,
                                mesh_volume=4.18, volume_ratio=2.547, faces=12, outside_volume=0.0,
                                max_outside_distance=0.0, min_gap=0.1, vertices=8)
    result = CageResult(cage=Cage.unlabelled(cv, cf), verification=verification, shape=shape, method="external",
                        timings={"total": 1.0})
    view = view3d.build_view3d(result)
    assert view.mesh.simplified and len(view.mesh.faces) <= 1.3 * view3d.VIEW3D_FACES
    assert np.allclose(np.linalg.norm(view.mesh.vertices, axis=1), 1.0, atol=0.02)  # still the sphere
    path = write_report_html(tmp_path / "report.html", build_report(result=result, input_path="ball.obj"), result)
    page = path.read_text()
    assert path.stat().st_size < 15_000_000
    assert f"shown simplified to {len(view.mesh.faces)} of its {len(f)} faces" in page
    assert_offline(page)
