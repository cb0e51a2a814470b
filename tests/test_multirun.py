"""Hydra multirun: batches over meshes with the joblib and submitit_local launchers, the sweep
summary callback, the Pareto plot of a parameter sweep, and the cluster presets composing."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays

from o3dcage.mesh.io import write_mesh
from o3dcage.apps.sweep import summarize_sweep


def o3dcage(*args: str, cwd: Path, timeout: int = 300) -> subprocess.CompletedProcess:
    code = "import sys; from o3dcage.apps.cli import main; sys.argv[0] = 'o3dcage'; main()"
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture
def batch(tmp_path) -> Path:
    """Four good meshes and one broken one (vertices, no faces)."""
    folder = tmp_path / "in"
    write_mesh(folder / "a_ball.obj", *sphere_arrays(1.0, 16))
    write_mesh(folder / "b_brick.obj", *box_arrays((1.0, 2.0, 3.0)))
    write_mesh(folder / "c_ball.obj", *sphere_arrays(2.0, 12))
    write_mesh(folder / "d_slab.obj", *box_arrays((3.0, 1.0, 0.5)))
    (folder / "e_cloud.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    return folder


def _reports(sweep: Path) -> dict[str, dict]:
    return {d.name: json.loads((d / "report.json").read_text()) for d in sorted(sweep.iterdir())
            if (d / "report.json").exists()}


def test_joblib_multirun_over_a_glob_with_a_broken_file(tmp_path, batch):
    sweep = tmp_path / "sweep"
    r = o3dcage("-m", f"input={batch}/*.obj", "cage=obb", "output.html=false", "hydra/launcher=joblib",
                "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    reports = _reports(sweep)
    assert sorted(reports) == ["0", "1", "2", "3", "4"]
    names = {k: rep["input"]["path"] for k, rep in reports.items()}
    assert sorted(Path(p).name for p in names.values()) == sorted(p.name for p in batch.iterdir())
    good = [k for k, rep in reports.items() if rep["status"] == "ok"]
    assert len(good) == 4
    for k in good:
        assert (sweep / k / "cage.obj").exists() and (sweep / k / "report.md").exists()
        assert reports[k]["verification"]["enclosing"]
    summary = json.loads((sweep / "sweep_summary.json").read_text())
    assert summary["ok"] == 4 and summary["failed"] == 1 and len(summary["jobs"]) == 5
    broken = [j for j in summary["jobs"] if j["status"] != "ok"]
    assert len(broken) == 1 and broken[0]["input"].endswith("e_cloud.obj")
    assert broken[0]["status"] == "invalid_input" and "point cloud" in broken[0]["error"]["message"]
    md = (sweep / "sweep_summary.md").read_text()
    assert "4 verified, 1 failed" in md and "e_cloud.obj): invalid_input" in md
    assert "job 4 (" in r.stdout or "e_cloud" in r.stdout  # the broken one is reported on the console


def test_submitit_local_runs_two_jobs(tmp_path, batch):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep = tmp_path / "sweep"
    inputs = f"{batch / 'a_ball.obj'},{batch / 'b_brick.obj'}"
    r = o3dcage("-m", f"input={inputs}", "cage=obb", "output.html=false", "hydra/launcher=submitit_local",
                "hydra.launcher.timeout_min=5",
                f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    reports = _reports(sweep)
    assert sorted(reports) == ["0", "1"] and all(rep["status"] == "ok" for rep in reports.values())
    assert any((sweep / ".submitit").iterdir())  # the jobs went through submitit
    summary = json.loads((sweep / "sweep_summary.json").read_text())
    assert summary["ok"] == 2


def test_parameter_sweep_writes_a_pareto_plot(tmp_path, batch):
    sweep = tmp_path / "sweep"
    r = o3dcage("-m", f"input={batch / 'a_ball.obj'}", "cage=hull,obb", "cage.offset=0.0,0.05",
                "output.html=false", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    summary = json.loads((sweep / "sweep_summary.json").read_text())
    assert summary["ok"] == 4 and set(summary["swept"]) == {"cage", "cage.offset"}
    assert summary["pareto_plot"] and Path(summary["pareto_plot"]).read_bytes().startswith(b"\x89PNG")
    by = {(j["params"]["cage"], float(j["params"]["cage.offset"])): j for j in summary["jobs"]}
    # same faces (12), larger c/v: the offset box is dominated by the tight one
    assert by[("obb", 0.05)]["f"] == by[("obb", 0.0)]["f"] == 12
    assert by[("obb", 0.05)]["cv"] > by[("obb", 0.0)]["cv"]
    assert by[("obb", 0.0)]["pareto"] and not by[("obb", 0.05)]["pareto"]
    assert by[("hull", 0.0)]["cv"] < by[("obb", 0.0)]["cv"] and by[("hull", 0.0)]["pareto"]


def test_summary_of_a_job_without_report(tmp_path):
    job = tmp_path / "sweep" / "0" / ".hydra"
    job.mkdir(parents=True)
    (job / "overrides.yaml").write_text("- input.path=x.obj\n- inflate.delta=0.02\n")
    summary = summarize_sweep(tmp_path / "sweep")
    assert summary["failed"] == 1 and summary["jobs"][0]["error"]["type"] == "MissingReport"
    assert summary["jobs"][0]["params"] == {"inflate.delta": "0.02"} and summary["pareto_plot"] is None


@pytest.mark.parametrize("preset,target", [
    ("slurm", "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"),
    ("ray_cluster", "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"),
])
def test_cluster_presets_compose(tmp_path, preset, target):
    plugin = "hydra_plugins.hydra_submitit_launcher" if preset == "slurm" else "hydra_plugins.hydra_ray_launcher"
    if importlib.util.find_spec(plugin) is None:
        pytest.skip(f"{plugin} is not installed (pip install {plugin.split('.')[-1].replace('_', '-')})")
    r = o3dcage("--cfg", "job", f"hydra/launcher={preset}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "cage:" in r.stdout
    r = o3dcage("--cfg", "hydra", f"hydra/launcher={preset}", "--resolve", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"_target_: {target}" in r.stdout
    if preset == "slurm":
        assert "cpus_per_task: 2" in r.stdout and "mem_gb: 8" in r.stdout
    else:
        assert "num_cpus: 2" in r.stdout
