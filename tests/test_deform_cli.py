"""``o3dcage-deform`` and ``o3dcage-bend`` end to end: outputs, exactness, one-line errors, no partial files."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import manifold3d as m3d
import numpy as np
import pytest

from o3dcage.apps.bend_cli import rewrite_bend_overrides
from o3dcage.deform.rigid import rigid_fit
from o3dcage.mesh.io import read_mesh, write_mesh
from o3dcage.testing.analytic_shapes import box_arrays, capsule_solid, manifold_arrays, sphere_arrays


def _run(prog: str, module: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    code = f"import sys; from {module} import main; sys.argv[0] = {prog!r}; main()"
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def run_deform(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return _run("o3dcage-deform", "o3dcage.apps.deform_cli", *args, cwd=cwd)


def run_bend(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return _run("o3dcage-bend", "o3dcage.apps.bend_cli", *args, cwd=cwd)


def _one_line_exit_2(r: subprocess.CompletedProcess, words: str) -> None:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in r.stderr, r.stderr


@pytest.fixture()
def ball_in_box(tmp_path: Path) -> tuple[Path, Path, np.ndarray, np.ndarray]:
    """A ball mesh (vertex order shuffled) in a box cage: (mesh path, cage path, mesh vertices, cage vertices)."""
    v, f = sphere_arrays(1.0, 16)
    order = np.random.default_rng(0).permutation(len(v))
    inverse = np.argsort(order)
    v, f = v[order], inverse[f]
    cv, cf = box_arrays((3.0, 3.0, 3.0))
    return write_mesh(tmp_path / "ball.obj", v, f), write_mesh(tmp_path / "box.obj", cv, cf), v, cv


# ----------------------------------------------------------------------------- o3dcage-deform
def test_deform_writes_an_affine_image_in_the_input_order(tmp_path, ball_in_box):
    mesh, cage, v, cv = ball_in_box
    a, t = np.array([[1.2, 0.3, 0.0], [0.0, 0.8, 0.1], [0.2, 0.0, 1.5]]), np.array([0.5, -1.0, 2.0])
    _, cf = read_mesh(cage)
    moved = write_mesh(tmp_path / "moved.obj", cv @ a.T + t, cf)
    out = tmp_path / "out"
    r = run_deform(f"mesh={mesh}", f"cage={cage}", f"deformed_cage={moved}", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "before_after.png", "binding.npz", "deformed.obj", "deformed_cage.obj", "report.json"]
    dv, df = read_mesh(out / "deformed.obj")
    assert np.array_equal(df, read_mesh(mesh)[1])
    assert np.abs(dv - (v @ a.T + t)).max() < 1e-9
    report = json.loads((out / "report.json").read_text())
    assert report["deform"]["method"] == "mvc" and report["mesh"]["vertices"] == len(v)
    assert (out / "before_after.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_deform_green_and_a_reused_binding(tmp_path, ball_in_box):
    mesh, cage, v, cv = ball_in_box
    _, cf = read_mesh(cage)
    angle = np.radians(30.0)
    rot = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    first = write_mesh(tmp_path / "rotated.obj", 2.0 * cv @ rot.T, cf)
    out = tmp_path / "green"
    r = run_deform(f"input={mesh}", f"cage={cage}", f"deformed_cage={first}", "deform=green", "output.format=ply",
                   "output.html=false", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert np.abs(read_mesh(out / "deformed.ply")[0] - 2.0 * v @ rot.T).max() < 1e-6  # ply stores float32
    second = write_mesh(tmp_path / "shifted.obj", cv + [0.0, 0.0, 1.0], cf)
    again = tmp_path / "again"
    r = run_deform(f"mesh={mesh}", f"cage={cage}", f"deformed_cage={second}", f"binding={out / 'binding.npz'}",
                   "output.html=false", f"output.dir={again}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads((again / "report.json").read_text())["deform"]["method"] == "green"  # the binding's own
    assert np.abs(read_mesh(again / "deformed.obj")[0] - (v + [0.0, 0.0, 1.0])).max() < 1e-9


def test_deform_errors_are_one_line_exit_2_and_write_nothing(tmp_path, ball_in_box):
    mesh, cage, v, cv = ball_in_box
    cv, cf = read_mesh(cage)
    other = write_mesh(tmp_path / "other.obj", cv * 1.1, cf)
    reordered = write_mesh(tmp_path / "reordered.obj", cv, np.roll(cf, 1, axis=0))
    open_cage = write_mesh(tmp_path / "open.obj", cv, cf[1:])
    out = tmp_path / "out"
    r = run_deform(f"mesh={mesh}", f"cage={cage}", f"output.dir={out}", cwd=tmp_path)
    _one_line_exit_2(r, "needs mesh=PATH, cage=PATH and deformed_cage=PATH")
    r = run_deform(f"mesh={mesh}", f"cage={cage}", f"deformed_cage={reordered}", f"output.dir={out}", cwd=tmp_path)
    _one_line_exit_2(r, "are not the rest cage's 12 faces in the same order")
    r = run_deform(f"mesh={mesh}", f"cage={open_cage}", f"deformed_cage={open_cage}", f"output.dir={out}", cwd=tmp_path)
    _one_line_exit_2(r, "cage is not closed")
    first = tmp_path / "first"
    assert run_deform(f"mesh={mesh}", f"cage={cage}", f"deformed_cage={other}", "output.html=false",
                      f"output.dir={first}", cwd=tmp_path).returncode == 0
    r = run_deform(f"mesh={mesh}", f"cage={other}", f"deformed_cage={other}", f"binding={first / 'binding.npz'}",
                   f"output.dir={out}", cwd=tmp_path)
    _one_line_exit_2(r, "was bound to the cage")
    r = run_deform(f"mesh={mesh}", f"cage={cage}", f"deformed_cage={other}", "deform=harmonic", cwd=tmp_path)
    _one_line_exit_2(r, "harmonic")
    assert not out.exists()


# ----------------------------------------------------------------------------- o3dcage-bend
def test_cage_means_a_method_or_a_file():
    assert rewrite_bend_overrides(["cage=hull", "cage=my.obj", "input=m.obj", "joint=2"]) == [
        "cage=hull", "cage_path=my.obj", "input.path=m.obj", "joint=2"]


@pytest.fixture(scope="module")
def l_shape(tmp_path_factory) -> tuple[Path, np.ndarray, np.ndarray]:
    """An L of two capsules (radius 0.2) meeting at the origin: arms along +y and +x."""
    folder = tmp_path_factory.mktemp("bend")
    solid = m3d.Manifold.batch_boolean(
        [capsule_solid((0, 1, 0), (0, 0, 0), 0.2, 24), capsule_solid((0, 0, 0), (1, 0, 0), 0.2, 24)], m3d.OpType.Add)
    v, f = manifold_arrays(solid)
    return write_mesh(folder / "L.obj", v, f), v, f


#: a manual joint at the L's corner, a fast pipeline: sampling as small as allowed
JOINT_AT_CORNER = ("joints=manual", "joints.points=[[0,0,0]]", "sampling.points=4000", "skeleton_metrics=false")


@pytest.fixture(scope="module")
def bent_l(l_shape, tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    mesh, _, _ = l_shape
    out = tmp_path_factory.mktemp("bent") / "out"
    r = run_bend(f"input={mesh}", "joint=0", "angle=30", "cage=hull", *JOINT_AT_CORNER, f"output.dir={out}",
                 cwd=out.parent)
    return out, r


def test_bend_rotates_the_distal_arm_and_keeps_the_rest(l_shape, bent_l):
    mesh, v, f = l_shape
    out, r = bent_l
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "before_after.png", "binding.npz", "cage.obj", "deformed.obj", "deformed_cage.obj", "report.html",
        "report.json"]
    dv, df = read_mesh(out / "deformed.obj")
    assert np.array_equal(df, f) and dv.shape == v.shape
    report = json.loads((out / "report.json").read_text())
    page = (out / "report.html").read_text()
    assert 'id="bend-note"' in page and '"name":"joint0+60"' in page  # a slider for the joint
    assert "sliders failed" not in page
    assert report["files"]["report_html"] == str(out / "report.html")
    bone = np.asarray(report["joint"]["bone"])
    arm = int(np.abs(bone).argmax())
    assert arm in (0, 1) and bone[arm] > 0.99  # along one of the two arms
    distal = np.flatnonzero(v[:, arm] > 0.5)  # that arm, away from the blend zone at the corner
    proximal = np.flatnonzero(v[:, 1 - arm] > 0.5)  # the other arm
    fit = rigid_fit(v[distal], dv[distal])
    assert 20.0 < fit.angle_deg < 35.0  # a hull cage follows the bend only roughly
    assert np.linalg.norm(dv[proximal] - v[proximal], axis=1).max() < 0.1 * np.linalg.norm(np.ptp(v, axis=0))
    assert report["bend"]["moved_cage_vertices"] > 0 and report["cage"]["method"] == "hull"
    assert report["measures"]["fitted_angle_deg"] == pytest.approx(fit.angle_deg, abs=3.0)


def test_bend_reuses_a_cage_file(l_shape, bent_l, tmp_path):
    mesh, v, _ = l_shape
    out, _ = bent_l
    again = tmp_path / "again"
    r = run_bend(f"input={mesh}", "joint=[0.1,0.1,0]", "angle=30", f"cage={out / 'cage.obj'}", *JOINT_AT_CORNER,
                 "output.html=false", f"output.dir={again}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    report = json.loads((again / "report.json").read_text())
    assert report["cage"]["built"] is False and report["cage"]["path"] == str(out / "cage.obj")
    assert "cage.obj" not in {p.name for p in again.iterdir()}
    assert np.abs(read_mesh(again / "deformed.obj")[0] - read_mesh(out / "deformed.obj")[0]).max() < 1e-9


def test_bend_errors_are_one_line_exit_2_and_write_nothing(l_shape, bent_l, tmp_path):
    mesh, _, _ = l_shape
    out, _ = bent_l
    target = tmp_path / "nothing"
    cage = f"cage={out / 'cage.obj'}"
    _one_line_exit_2(run_bend(f"input={mesh}", "joint=0", "angle=400", f"output.dir={target}", cwd=tmp_path),
                     "angle must be in [-180, 180], got 400")
    _one_line_exit_2(run_bend(f"input={mesh}", "joint=0", "deform=harmonic", cwd=tmp_path), "harmonic")
    _one_line_exit_2(run_bend(f"input={mesh}", "joint=3", cage, *JOINT_AT_CORNER, f"output.dir={target}",
                              cwd=tmp_path), "joint=3 but 1 joints were found (0..0)")
    _one_line_exit_2(run_bend(f"input={mesh}", "joint=[1,2]", f"output.dir={target}", cwd=tmp_path),
                     "joint=[x,y,z] needs three finite numbers, got [1, 2]")
    _one_line_exit_2(run_bend(f"input={mesh}", "joint=-1", f"output.dir={target}", cwd=tmp_path),
                     "joint must be an index >= 0 or [x,y,z], got -1")
    _one_line_exit_2(run_bend(f"input={mesh}", f"output.dir={target}", cwd=tmp_path), "needs joint=K")
    _one_line_exit_2(run_bend("input=/not/here.obj", "joint=0", f"output.dir={target}", cwd=tmp_path),
                     "file not found")
    assert not target.exists()
