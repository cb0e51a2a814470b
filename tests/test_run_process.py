"""What a command-line run does to its process and its files: signals, output folders, limits.

Every case runs the console script in its own process, as a user would.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from o3dcage.testing.analytic_shapes import sphere_arrays

from o3dcage.mesh.io import write_mesh

pytestmark = pytest.mark.slow

GENERATE = [sys.executable, "-m", "o3dcage.apps.cli"]


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*GENERATE, *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def ball(tmp_path: Path) -> Path:
    v, f = sphere_arrays(1.0, 24)
    return write_mesh(tmp_path / "ball.obj", v, f)


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_ends_the_run_with_its_code_and_no_file(tmp_path, signum, code):
    out = tmp_path / "out"
    proc = subprocess.Popen([*GENERATE, f"output.dir={out}", "joints.helper=false"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # the built-in character's run takes several seconds more than this
    assert proc.poll() is None, "the run ended before the signal"
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code
    assert "no output written" in one_line(stderr)
    assert list(out.iterdir()) == []


def test_an_unwritable_output_folder_is_refused_before_any_work(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    r = run(f"input={ball(tmp_path)}", f"output.dir={blocker / 'out'}", cwd=tmp_path)
    assert r.returncode == 2
    assert "is not writable" in one_line(r.stderr)
    assert blocker.read_text() == "not a folder"


def test_a_full_disk_is_refused_before_any_work(tmp_path):
    out = tmp_path / "out"
    r = run(f"input={ball(tmp_path)}", f"output.dir={out}", "output.min_free_mb=1e15", cwd=tmp_path)
    assert r.returncode == 2
    assert "MB free" in one_line(r.stderr)
    report = json.loads((out / "report.json").read_text())
    assert report["error"]["type"] == "ResourceError" and report["error"]["facts"]["free_mb"] < 1e15
    assert not any(p.name.startswith("cage") for p in out.iterdir())


def test_the_input_is_never_overwritten(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    mesh = ball(out).rename(out / "cage.obj")
    before = mesh.read_bytes()
    r = run(f"input={mesh}", "cage=obb", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 2
    assert "refusing to overwrite the input" in one_line(r.stderr)
    assert mesh.read_bytes() == before


def test_a_rerun_replaces_the_files_and_leaves_no_temp_file(tmp_path):
    out = tmp_path / "out"
    mesh = ball(tmp_path)
    for offset in ("0.0", "0.05"):
        r = run(f"input={mesh}", "cage=obb", f"cage.offset={offset}", f"output.dir={out}", "output.html=false",
                cwd=tmp_path)
        assert r.returncode == 0, r.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["config"]["cage"]["offset"] == 0.05
    assert sorted(p.name for p in out.iterdir()) == ["cage.obj", "report.json", "report.md"]


def test_a_run_past_its_time_limit_stops_naming_the_stage(tmp_path):
    out = tmp_path / "out"
    r = run(f"input={ball(tmp_path)}", f"output.dir={out}", "run.timeout_s=1.5", "joints.helper=false", cwd=tmp_path)
    assert r.returncode == 1
    assert "stopped after run.timeout_s=1.5 s" in one_line(r.stderr)
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "failed" and report["error"]["type"] == "RunTimeoutError"
    assert report["error"]["facts"]["stage"]
    assert not any(p.name.startswith("cage") for p in out.iterdir())


def test_a_run_over_its_memory_limit_is_refused_before_the_heavy_stages(tmp_path):
    out = tmp_path / "out"
    r = run(f"input={ball(tmp_path)}", f"output.dir={out}", "run.max_memory_gb=0.05", cwd=tmp_path)
    assert r.returncode == 2
    assert "above run.max_memory_gb=0.05 GB" in one_line(r.stderr)
    facts = json.loads((out / "report.json").read_text())["error"]["facts"]
    assert facts["faces"] > 0 and facts["estimate_gb"] > facts["limit_gb"] == 0.05
