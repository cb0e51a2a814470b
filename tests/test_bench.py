"""o3dcage-bench: every method on every mesh, failures recorded, the result files, the benchmarks page."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays

from o3dcage.apps import bench
from o3dcage.apps.bench import (
    BenchConfig, BenchMethod, BenchOutputConfig, RunOptions, SyntheticSetConfig, resolve_methods, run_bench,
)
from o3dcage.apps.bench_docs import benchmarks_markdown, portable_results, resolve_target
from o3dcage.mesh.io import read_mesh, write_mesh

BENCH = "import sys; from o3dcage.apps.bench import main; sys.argv[0] = 'o3dcage-bench'; main()"


@pytest.fixture
def mesh_folder(tmp_path) -> Path:
    folder = tmp_path / "meshes"
    write_mesh(folder / "ball.obj", *sphere_arrays(1.0, 20))
    write_mesh(folder / "brick.off", *box_arrays((1.0, 2.0, 4.0)))
    (folder / "cloud.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")  # no faces: invalid input
    (folder / "notes.txt").write_text("not a mesh")
    return folder


def test_bench_runs_every_method_and_records_the_broken_mesh(tmp_path, mesh_folder):
    out = tmp_path / "out"
    cfg = BenchConfig(input=str(mesh_folder), output=BenchOutputConfig(dir=str(out)),
                      methods=[BenchMethod.default, BenchMethod.obb], progress=False, docs=None, history=None)
    results = run_bench(cfg)
    methods, default = resolve_methods(cfg.methods)
    assert results["methods"] == methods and results["default_method"] == default
    assert results["mesh_names"] == ["ball", "brick", "cloud"]  # notes.txt is not a mesh
    rows = {(r["mesh"], r["method"]): r for r in results["rows"]}
    assert len(rows) == 3 * len(methods)
    for method in methods:
        broken = rows[("cloud", method)]
        assert broken["status"] == "invalid_input" and "point cloud" in broken["error"]["message"]
        for mesh in ("ball", "brick"):
            r = rows[(mesh, method)]
            assert r["status"] == "ok" and r["watertight"] and r["enclosing"] and not r["self_intersecting"]
            assert r["cv"] == pytest.approx(r["c"] / r["v"], rel=1e-9) and r["cv"] > 1.0
            assert r["timings"]["total"] >= r["timings"]["load"] + r["timings"]["kernels"]
            cage_v, cage_f = read_mesh(out / "cages" / f"{mesh}.{method}.obj")
            assert Path(r["cage_path"]) == out / "cages" / f"{mesh}.{method}.obj" and len(cage_f) == r["f"]
    assert rows[("brick", "obb")]["f"] == 12
    # the oriented box of a box is the box plus the offset: c/v close to 1
    assert rows[("brick", "obb")]["cv"] < 1.1
    # unit-sphere normalisation: the brick's volume there is its volume / scale^3
    half_diag = (1 + 4 + 16) ** 0.5 / 2
    assert rows[("brick", "obb")]["v"] == pytest.approx(8.0 / half_diag**3, rel=1e-6)

    saved = json.loads((out / "results.json").read_text())
    assert saved["summary"]["obb"]["ok"] == 2 and saved["summary"]["obb"]["failed"] == 1
    assert saved["records"] == {"docs": None, "history": None}
    assert saved["stamp"]["loop_s_start"] > 0 and saved["stamp"]["loop_s_end"] > 0
    md = (out / "results.md").read_text()
    assert re.search(r"\| mesh \| method \| v \| c \| c/v \| f \| T kernels \| T load \|.*\| T total \| watertight \| enclosing \| "
                     r"self-intersecting \| status \|", md)
    assert "cloud / obb: invalid_input" in md
    page = (out / "results.html").read_text()
    for method in methods:
        assert page.count(f'alt="ball {method} thumbnail"') == 1 and page.count(f'alt="brick {method} thumbnail"') == 1
        assert f'alt="cloud {method} thumbnail"' not in page
    assert "point cloud" in page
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
    cfg = BenchConfig(output=BenchOutputConfig(dir=str(tmp_path / "out"), format=None), methods=[BenchMethod.obb],
                      thumbnails=False, progress=False, docs=None, history=None,
                      synthetic=SyntheticSetConfig(families=["table"], seeds=1, character=False))
    results = run_bench(cfg)
    assert results["meshes"] == str(tmp_path / "out" / "synthetic")
    assert len(results["rows"]) == 1 and results["rows"][0]["status"] == "ok"
    v, f = read_mesh(tmp_path / "out" / "synthetic" / f"{results['mesh_names'][0]}.obj")
    assert len(f) > 100
    assert not (tmp_path / "out" / "cages").exists()  # output.format=null: no cage files


def test_console_script_composes_bench_yaml(tmp_path, mesh_folder):
    """The new keys, the benchmarks page and the history copy of a small run."""
    out, docs, history = tmp_path / "cli_out", tmp_path / "docs" / "benchmarks.md", tmp_path / "history"
    r = subprocess.run([sys.executable, "-c", BENCH, f"input={mesh_folder}", f"output.dir={out}", "output.format=ply",
                        "methods=[obb,hull]", "limit=2", "thumbnails=false", f"docs={docs}", f"history={history}"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "o3dcage-bench" in r.stderr and "deprecated" not in r.stderr  # the tqdm bar, no notice
    results = json.loads((out / "results.json").read_text())
    assert results["mesh_names"] == ["ball", "brick"] and results["methods"] == ["obb", "hull"]
    assert all(row["status"] == "ok" for row in results["rows"])
    assert (out / "results.md").exists() and (out / "results.html").exists()
    assert sorted(p.name for p in (out / "cages").iterdir()) == [
        "ball.hull.ply", "ball.obb.ply", "brick.hull.ply", "brick.obb.ply"]
    assert "| obb | 2 / 2 |" in r.stdout
    stamp = results["stamp"]
    copies = list(history.iterdir())
    assert [p.name for p in copies] == [f"{stamp['started_utc'][:10]}_{stamp['short_commit']}.json"]
    kept = json.loads(copies[0].read_text())
    assert kept == portable_results(results)
    assert kept["meshes"] == mesh_folder.name and [row["path"] for row in kept["rows"]] == [
        f"{row['mesh']}{Path(row['path']).suffix}" for row in results["rows"]]
    page = docs.read_text()
    assert page == benchmarks_markdown(results, history_dir=str(history))
    assert f"| ball | {results['rows'][0]['cv']:.3f} | 12 | yes |" in page
    assert "| obb | 2 / 2 |" in page and f"`{history}/`" in page


def test_console_script_old_spellings_print_a_notice(tmp_path):
    """``meshes=`` and ``out=`` still work (here: the missing folder is reported) after one notice each."""
    out = tmp_path / "cli_out"
    bad = subprocess.run([sys.executable, "-c", BENCH, f"meshes={tmp_path / 'none'}", f"out={out}", "docs=null",
                          "history=null"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    lines = bad.stderr.strip().splitlines()
    assert lines[:2] == ["o3dcage-bench: 'meshes=' is deprecated; use 'input='",
                         "o3dcage-bench: 'out=' is deprecated; use 'output.dir='"]
    assert bad.returncode == 2 and "does not exist" in bad.stderr and str(tmp_path / "none") in bad.stderr
    assert out.is_dir()  # out= reached output.dir


def _fake_results() -> dict:
    def row(mesh, method, cv, f, total, status="ok"):
        return {"mesh": mesh, "method": method, "status": status, "cv": cv, "f": f, "timings": {"total": total},
                "error": None if status == "ok" else {"type": "VerificationFailed", "message": "m"}}

    rows = [row("a", "mat", 1.2, 100, 10.0), row("a", "hull", 1.5, 400, 1.0), row("a", "obb", 2.0, 12, 0.5),
            row("b", "mat", 1.4, 80, 20.0, status="failed"), row("b", "hull", 1.6, 300, 2.0),
            {"mesh": "b", "method": "obb", "status": "failed", "seconds": 900.0,
             "error": {"type": "Timeout", "message": "stopped after 900 s"}}]
    methods = ["mat", "hull", "obb"]
    stamp = {"commit": "f" * 40, "short_commit": "fffffff", "dirty": False, "started_utc": "2024-01-02T03:04:05Z",
             "python": "3.11.0", "packages": {"numpy": "2.0.0", "torch": "not installed"}, "cpu_model": "Test CPU",
             "cpu_cores": 2, "loop_s_start": 0.5, "loop_s_end": 0.75}
    return {"meshes": "/somewhere/meshes", "mesh_names": ["a", "b"], "methods": methods, "default_method": "mat",
            "overrides": [], "rows": rows, "summary": bench.summarize(rows, methods), "seconds": 42.0,
            "config": {"jobs": 2}, "stamp": stamp}


def test_benchmarks_page_of_a_fake_run():
    page = benchmarks_markdown(_fake_results())
    assert page.startswith("# Benchmarks\n") and "do not edit by hand" in page
    for fact in ("| commit | `fffffff` |", "| started (UTC) | 2024-01-02T03:04:05Z |", "| meshes | 2 from `meshes/` |",
                 "| CPU | Test CPU, 2 cores |", "| loop figure | 0.50 s at the start, 0.75 s at the end |",
                 "python 3.11.0, numpy 2.0.0, torch not installed", "| wall time | 42.0 s, 2 runs at once |",
                 "| methods | mat (default), hull, obb |"):
        assert fact in page, fact
    # summary: means over the verified runs, ratios to the hull over the meshes where both verified
    assert "| mat (default) | 1 / 2 | 1.200 | 100.0 | 10.00 | 0.800 | 0.250 | 10.000 |" in page
    assert "| hull | 2 / 2 | 1.550 | 350.0 | 1.50 | – | – | – |" in page
    assert "| obb | 1 / 2 | 2.000 | 12.0 | 0.50 | 1.333 | 0.030 | 0.500 |" in page
    # per mesh: c/v, faces, verified, seconds of every method; a lost run shows its error
    assert "| a | 1.200 | 100 | yes | 10.00 | 1.500 | 400 | yes | 1.00 | 2.000 | 12 | yes | 0.50 |" in page
    assert "| b | 1.400 | 80 | no | 20.00 | 1.600 | 300 | yes | 2.00 | – | – | Timeout | 900.00 |" in page
    assert "| mean | 1.200 | 100.0 | 1 / 2 | 10.00 | 1.550 | 350.0 | 2 / 2 | 1.50 | 2.000 | 12.0 | 1 / 2 | 0.50 |" in page
    assert "| ÷ hull | 0.800 | 0.250 |  | 10.000 | – | – |  | – | 1.333 | 0.030 |  | 0.500 |" in page
    assert "`benchmarks/history/`" in page and "/somewhere" not in page
    dirty = _fake_results()
    dirty["stamp"]["dirty"] = True
    assert "| commit | `fffffff` with uncommitted changes |" in benchmarks_markdown(dirty)


def test_docs_and_history_targets(tmp_path):
    assert resolve_target(None, "docs/benchmarks.md", tmp_path) is None
    assert resolve_target("auto", "docs/benchmarks.md", tmp_path) == tmp_path / "docs" / "benchmarks.md"
    assert resolve_target("auto", "docs/benchmarks.md", None) is None  # not run from a checkout
    assert resolve_target("x/page.md", "docs/benchmarks.md", tmp_path) == Path("x/page.md")
    assert BenchConfig().docs == "auto" and BenchConfig().history == "auto"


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
    tasks = [(mesh_folder / "ball.obj", "obb"), (mesh_folder / "brick.off", "obb"), (mesh_folder / "cloud.obj", "obb")]
    done = []
    outcomes = bench.run_isolated(tasks, RunOptions(), jobs=2, timeout_s=3.0, on_done=done.append)
    rows = [row for row, _ in outcomes]
    assert [r["mesh"] for r in rows] == ["ball", "brick", "cloud"] and len(done) == 3
    assert rows[0]["error"]["type"] == "Timeout" and rows[0]["seconds"] >= 3.0
    assert rows[1]["error"]["type"] == "WorkerCrashed" and "exit code 7" in rows[1]["error"]["message"]
    assert rows[2]["status"] == "ok"


def test_stamp_facts(tmp_path):
    from o3dcage.apps import stamp

    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: X\nmodel name\t: Test CPU 9000 @ 3.0GHz\n\nprocessor\t: 1\n"
                       "model name\t: Test CPU 9000 @ 3.0GHz\n")
    assert stamp.cpu_model(cpuinfo) == "Test CPU 9000 @ 3.0GHz"
    assert stamp.git_commit(None) == ("unknown", "unknown", False)  # outside a checkout
    assert stamp.git_commit(tmp_path) == ("unknown", "unknown", False)  # not a git repository
    versions = stamp.package_versions()
    assert list(versions) == ["numpy", "numba", "open3d", "manifold3d", "torch", "scipy"]
    assert versions["numpy"] == np.__version__
    made = stamp.make_stamp("2024-01-02T03:04:05Z", 0.5, None).to_dict()
    assert made["commit"] == "unknown" and made["loop_s_start"] == 0.5 and made["loop_s_end"] > 0
    assert made["cpu_cores"] >= 1 and made["python"].count(".") == 2
