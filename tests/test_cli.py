"""End-to-end CLI runs: exit codes, outputs, one-line errors, no partial files."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays

from o3dcage.mesh.io import write_mesh


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "o3dcage.apps.cli", *args], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def run_verify(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    code = "import sys; from o3dcage.apps.cli import verify_main; sys.argv[0] = 'o3dcage-verify'; verify_main()"
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_cli_writes_verified_cage_and_report(tmp_path):
    v, f = sphere_arrays(1.0, 32)
    mesh = write_mesh(tmp_path / "ball.obj", v, f)
    out = tmp_path / "out"
    r = run(f"input={mesh}", "cage=obb", f"output.dir={out}", "output.format=ply", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "ok" and report["error"] is None
    assert report["cage"]["method"] == "obb" and report["cage"]["faces"] == 12
    ver = report["verification"]
    assert ver["watertight"] and ver["enclosing"] and not ver["self_intersecting"]
    assert ver["volume_ratio"] > 1.0
    assert report["input"]["vertices"] == len(v)
    assert set(report["timings"]) >= {"kernels", "load", "cage", "verify", "total"}
    assert (out / "cage.ply").exists() and (out / "report.md").exists()
    assert report["config"]["cage"]["method"] == "obb"


def test_cli_bad_input_one_line_exit_2_no_cage(tmp_path):
    v, f = box_arrays()
    mesh = write_mesh(tmp_path / "open.obj", v, f[2:])
    out = tmp_path / "out"
    r = run(f"input={mesh}", "input.mode=closed", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "boundary edges" in lines[0] and "Traceback" not in r.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "invalid_input" and report["error"]["facts"]["boundary_edges"] == 4
    assert sorted(p.name for p in out.iterdir()) == ["report.json", "report.md"]


def test_cli_missing_file_and_bad_config(tmp_path):
    r = run("input=/definitely/not/here.obj", f"output.dir={tmp_path / 'o'}", cwd=tmp_path)
    assert r.returncode == 2 and "file not found" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run("input=" + str(tmp_path / "*.nomatch"), cwd=tmp_path)
    assert r.returncode == 2 and "matches no file" in r.stderr


def test_cli_default_runs_on_builtin_character(tmp_path):
    pytest.importorskip("data_synth.character")
    out = tmp_path / "demo"
    r = run("cage=hull", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "ok" and report["input"]["path"] is None
    assert report["input"]["name"].startswith("tpose")


def test_verify_cli_exit_codes(tmp_path):
    mv, mf = sphere_arrays(1.0, 32)
    mesh = write_mesh(tmp_path / "ball.off", mv, mf)
    big = write_mesh(tmp_path / "big.obj", *box_arrays((2.5, 2.5, 2.5)))
    small = write_mesh(tmp_path / "small.obj", *box_arrays((1.5, 1.5, 1.5)))
    r = run_verify(f"input={mesh}", f"cage={big}", f"output.dir={tmp_path / 'v1'}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "deprecated" not in r.stderr
    rep = json.loads((tmp_path / "v1" / "report.json").read_text())
    assert rep["status"] == "ok" and rep["verification"]["enclosing"]
    assert rep["input"]["path"] == str(mesh)
    r = run_verify(f"input={mesh}", f"cage={small}", f"output.dir={tmp_path / 'v2'}", cwd=tmp_path)
    assert r.returncode == 1
    rep = json.loads((tmp_path / "v2" / "report.json").read_text())
    assert rep["status"] == "failed" and not rep["verification"]["enclosing"]
    assert rep["verification"]["outside_volume"] > 0
    r = run_verify(f"input={tmp_path / 'nope.obj'}", f"cage={big}", f"output.dir={tmp_path / 'v3'}", cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_verify_cli_old_mesh_key_prints_a_notice(tmp_path):
    """``mesh=`` is the old spelling of ``input=``: it still works, after one line on stderr."""
    mesh = write_mesh(tmp_path / "ball.off", *sphere_arrays(1.0, 32))
    big = write_mesh(tmp_path / "big.obj", *box_arrays((2.5, 2.5, 2.5)))
    r = run_verify(f"mesh={mesh}", f"cage={big}", f"output.dir={tmp_path / 'v'}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip().splitlines() == ["o3dcage-verify: 'mesh=' is deprecated; use 'input='"]
    rep = json.loads((tmp_path / "v" / "report.json").read_text())
    assert rep["status"] == "ok" and rep["input"]["path"] == str(mesh)
    missing = run_verify(f"cage={big}", f"output.dir={tmp_path / 'w'}", cwd=tmp_path)
    assert missing.returncode == 2 and "needs input=MESH and cage=CAGE" in missing.stderr


@pytest.mark.parametrize("override, words", [
    ("sampling.points=abc", "could not be converted to Integer"),
    ("cage=nope", "Could not find 'cage/nope'"),
    ("nosuchkey=3", "Key 'nosuchkey' not in 'Config'"),
])
def test_cli_bad_override_is_one_line_and_exit_2(tmp_path, override, words):
    """Hydra's own multi-line report of a bad override becomes one line and exit 2, nothing written."""
    out = tmp_path / "bad"
    r = run(override, f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("o3dcage: error: ") and words in lines[0], r.stderr
    assert not out.exists()
    rv = run_verify("input=m.obj", "cage=c.obj", "verify.volume_tolerance=abc", cwd=tmp_path)
    assert rv.returncode == 2 and len(rv.stderr.strip().splitlines()) == 1
    assert rv.stderr.startswith("o3dcage-verify: error: ")


def test_cli_default_mat_pipeline_with_debug_outputs(tmp_path):
    """The default run (cage=mat) on the built-in character: verified, coarse, every stage reported."""
    out = tmp_path / "mat"
    r = run(f"output.dir={out}", "output.debug=true", "joints.helper=true", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "ok" and report["cage"]["method"] == "mat"
    ver = report["verification"]
    assert ver["watertight"] and ver["enclosing"] and not ver["self_intersecting"]
    assert ver["volume_ratio"] < report_hull_ratio(tmp_path)  # tighter than the offset hull
    assert report["skeleton"]["leaf_nodes"] >= 5 and report["joints"]["count"] >= 1
    assert report["joints"]["helper"] is True  # the regressor ran in its helper process
    assert report["sections"]["count"] >= 5 and report["coarse_cage"]["faces"] > 0
    assert set(report["timings"]) >= {"sampling", "medial", "skeleton", "joints", "sections", "coarse", "inflate"}
    for name in ("medial.npz", "skeleton.npz", "skeleton.ply", "joints.npz", "sections.ply", "coarse_cage.obj"):
        assert (out / name).stat().st_size > 0, name
    import numpy as np

    sk = np.load(out / "skeleton.npz")
    assert sk["edges"].max() < len(sk["nodes"]) and len(sk["radii"]) == len(sk["nodes"])


def report_hull_ratio(tmp_path: Path) -> float:
    out = tmp_path / "hull"
    r = run("cage=hull", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "report.json").read_text())["verification"]["volume_ratio"]


def test_one_spelling_across_the_entry_points():
    """Every console script renames its old keys in the one shared place, with one notice per old key."""
    import io

    from data_synth.cli import SYNTH_COMMAND_LINE
    from o3dcage.apps.bench import BENCH_COMMAND_LINE
    from o3dcage.apps.cli import GENERATE_COMMAND_LINE, VERIFY_COMMAND_LINE
    from o3dcage.apps.overrides import rewrite_args

    def rewrite(command, *args):
        notices = io.StringIO()
        return rewrite_args(command, args, notices), notices.getvalue().splitlines()

    current = ("output.dir=o", "output.format=ply")
    assert rewrite(GENERATE_COMMAND_LINE, "input=m.obj", *current) == (["input.path=m.obj", *current], [])
    assert rewrite(VERIFY_COMMAND_LINE, "input=m.obj", "cage=c.obj", *current) == (
        ["input.path=m.obj", "cage_path=c.obj", *current], [])
    assert rewrite(VERIFY_COMMAND_LINE, "mesh=m.obj", "cage=c.obj") == (
        ["input.path=m.obj", "cage_path=c.obj"], ["o3dcage-verify: 'mesh=' is deprecated; use 'input='"])
    assert rewrite(BENCH_COMMAND_LINE, "input=d", *current) == (["input=d", *current], [])
    assert rewrite(BENCH_COMMAND_LINE, "meshes=d", "out=o", "jobs=2", "out=p") == (
        ["input=d", "output.dir=o", "jobs=2", "output.dir=p"],
        ["o3dcage-bench: 'meshes=' is deprecated; use 'input='",
         "o3dcage-bench: 'out=' is deprecated; use 'output.dir='"])
    assert rewrite(SYNTH_COMMAND_LINE, "out=o", "medial=false", "output.format=obj") == (
        ["output.dir=o", "medial.enabled=false", "output.format=obj"],
        ["o3dcage-synth: 'out=' is deprecated; use 'output.dir='"])
    # Hydra's prefixes stay; flags, their values and keys that only start like an old one are left alone
    assert rewrite(BENCH_COMMAND_LINE, "+out=o", "~meshes", "-m", "--cfg", "job", "outer=1", "out.x=2")[0] == [
        "+output.dir=o", "~input", "-m", "--cfg", "job", "outer=1", "out.x=2"]
