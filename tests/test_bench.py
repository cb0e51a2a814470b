"""o3dcage-bench: every method on every mesh, failures recorded, the three result files."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays

from o3dcage.apps import bench
from o3dcage.apps.bench import BenchConfig, BenchMethod, SyntheticSetConfig, resolve_methods, run_bench
from o3dcage.mesh.io import read_mesh, write_mesh


@pytest.fixture
def mesh_folder(tmp_path) -> Path:
    folder = tmp_path / "meshes"
    write_mesh(folder / "ball.obj", *sphere_arrays(1.0, 20))
    write_mesh(folder / "brick.off", *box_arrays((1.0, 2.0, 4.0)))
    v, f = box_arrays()
    write_mesh(folder / "open.obj", v, f[2:])  # 4 boundary edges: invalid input
    (folder / "notes.txt").write_text("not a mesh")
    return folder


def test_bench_runs_every_method_and_records_the_broken_mesh(tmp_path, mesh_folder):
    out = tmp_path / "out"
    cfg = BenchConfig(meshes=str(mesh_folder), out=str(out), methods=[BenchMethod.default, BenchMethod.obb],
                      progress=False)
    results = run_bench(cfg)
    methods, default = resolve_methods(cfg.methods)
    assert results["methods"] == methods and results["default_method"] == default
    assert results["mesh_names"] == ["ball", "brick", "open"]  # notes.txt is not a mesh
    rows = {(r["mesh"], r["method"]): r for r in results["rows"]}
    assert len(rows) == 3 * len(methods)
    for method in methods:
        broken = rows[("open", method)]
        assert broken["status"] == "invalid_input" and "boundary edges" in broken["error"]["message"]
        for mesh in ("ball", "brick"):
            r = rows[(mesh, method)]
            assert r["status"] == "ok" and r["watertight"] and r["enclosing"] and not r["self_intersecting"]
            assert r["cv"] == pytest.approx(r["c"] / r["v"], rel=1e-9) and r["cv"] > 1.0
            assert r["timings"]["total"] >= r["timings"]["load"] + r["timings"]["kernels"]
    assert rows[("brick", "obb")]["f"] == 12
    # the oriented box of a box is the box plus the offset: c/v close to 1
    assert rows[("brick", "obb")]["cv"] < 1.1
    # unit-sphere normalisation: the brick's volume there is its volume / scale^3
    half_diag = (1 + 4 + 16) ** 0.5 / 2
    assert rows[("brick", "obb")]["v"] == pytest.approx(8.0 / half_diag**3, rel=1e-6)

    saved = json.loads((out / "results.json").read_text())
    assert saved["summary"]["obb"]["ok"] == 2 and saved["summary"]["obb"]["failed"] == 1
    md = (out / "results.md").read_text()
    assert re.search(r"\| mesh \| method \| v \| c \| c/v \| f \| T kernels \| T load \|.*\| T total \| watertight \| enclosing \| "
                     r"self-intersecting \| status \|", md)
    assert "open / obb: invalid_input" in md
    page = (out / "results.html").read_text()
    for method in methods:
        assert page.count(f'alt="ball {method} thumbnail"') == 1 and page.count(f'alt="brick {method} thumbnail"') == 1
        assert f'alt="open {method} thumbnail"' not in page
    assert "boundary edges" in page
    assert 'alt="c/v versus faces scatter plot"' in page


def test_ratios_to_baselines():
    rows = [
        {"mesh": "a", "method": "mat", "status": "ok", "cv": 2.0, "f": 100, "timings": {"total": 1.0}},
        {"mesh": "a", "method": "hull", "status": "ok", "cv": 4.0, "f": 500, "timings": {"total": 0.5}},
        {"mesh": "b", "method": "mat", "status": "ok", "cv": 3.0, "f": 120, "timings": {"total": 2.0}},
        {"mesh": "b", "method": "hull", "status": "failed", "error": {"type": "X", "message": "m"}},
    ]
    summary = bench.summarize(rows, ["mat", "hull"])
    assert summary["mat"]["cv_ratio_to_hull"] == pytest.approx(0.5) and summary["mat"]["cv_ratio_to_hull_meshes"] == 1
    assert summary["mat"]["mean_cv"] == pytest.approx(2.5) and summary["hull"]["failed"] == 1


def test_default_method_resolves_and_duplicates_run_once():
    names, default = resolve_methods([BenchMethod.default, BenchMethod.hull, BenchMethod.obb])
    assert names[0] == default and len(names) == len(set(names)) and {"hull", "obb"} <= set(names)


def test_synthetic_set_when_no_folder(tmp_path, monkeypatch):
    pytest.importorskip("data_synth.families")
    monkeypatch.setattr(bench, "default_mesh_dir", lambda: None)
    cfg = BenchConfig(out=str(tmp_path / "out"), methods=[BenchMethod.obb], thumbnails=False, progress=False,
                      synthetic=SyntheticSetConfig(families=["table"], seeds=1, character=False))
    results = run_bench(cfg)
    assert results["meshes"] == str(tmp_path / "out" / "synthetic")
    assert len(results["rows"]) == 1 and results["rows"][0]["status"] == "ok"
    v, f = read_mesh(tmp_path / "out" / "synthetic" / f"{results['mesh_names'][0]}.obj")
    assert len(f) > 100


def test_console_script_composes_bench_yaml(tmp_path, mesh_folder):
    out = tmp_path / "cli_out"
    code = "import sys; from o3dcage.apps.bench import main; sys.argv[0] = 'o3dcage-bench'; main()"
    r = subprocess.run([sys.executable, "-c", code, f"meshes={mesh_folder}", f"out={out}", "methods=[obb]", "limit=2",
                        "thumbnails=false"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "o3dcage-bench" in r.stderr  # the tqdm bar
    results = json.loads((out / "results.json").read_text())
    assert results["mesh_names"] == ["ball", "brick"] and results["methods"] == ["obb"]
    assert all(row["status"] == "ok" for row in results["rows"])
    assert (out / "results.md").exists() and (out / "results.html").exists()
    assert "| obb | 2 / 2 |" in r.stdout
    bad = subprocess.run([sys.executable, "-c", code, f"meshes={tmp_path / 'none'}", f"out={out}"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "does not exist" in bad.stderr


def _misbehaving_run(path, method, overrides):
    """Stands in for bench.run_one in forked workers: hangs on 'ball', crashes on 'brick'."""
    import os
    import time as _time

    if path.stem == "ball":
        _time.sleep(60)
    if path.stem == "brick":
        os._exit(7)
    return {"mesh": path.stem, "path": str(path), "method": method, "status": "ok", "error": None}, None


def test_isolated_runs_survive_hangs_and_crashes(tmp_path, mesh_folder, monkeypatch):
    import multiprocessing as mp

    if "fork" not in mp.get_all_start_methods():
        pytest.skip("needs the fork start method to hand the stand-in run to the workers")
    monkeypatch.setattr(bench, "run_one", _misbehaving_run)
    tasks = [(mesh_folder / "ball.obj", "obb"), (mesh_folder / "brick.off", "obb"), (mesh_folder / "open.obj", "obb")]
    done = []
    outcomes = bench.run_isolated(tasks, [], thumbnail=False, jobs=2, timeout_s=3.0, on_done=done.append)
    rows = [row for row, _ in outcomes]
    assert [r["mesh"] for r in rows] == ["ball", "brick", "open"] and len(done) == 3
    assert rows[0]["error"]["type"] == "Timeout" and rows[0]["seconds"] >= 3.0
    assert rows[1]["error"]["type"] == "WorkerCrashed" and "exit code 7" in rows[1]["error"]["message"]
    assert rows[2]["status"] == "ok"
