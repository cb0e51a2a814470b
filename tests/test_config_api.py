"""Config composition is shared by CLI and API; the public API works on arrays."""
from __future__ import annotations

import zipfile
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from o3dcage.testing.analytic_shapes import sphere_arrays
from tests.shared import REPO

import o3dcage
from o3dcage.config import CageMethod, compose, rewrite_overrides, to_object
from o3dcage.errors import ConfigError


def test_compose_and_overrides():
    cfg = to_object(compose(["cage=obb", "seed=3", "input=mesh.obj", "verify.volume_tolerance=0.5"]))
    assert cfg.cage.method == CageMethod.obb and cfg.seed == 3
    assert cfg.input.path == "mesh.obj" and cfg.verify.volume_tolerance == 0.5


def test_bad_config_raises_config_error():
    with pytest.raises(ConfigError):
        compose(["cage=nonexistent"])
    with pytest.raises(ConfigError):
        compose(["sampling.points=lots"])
    with pytest.raises(ConfigError, match="cage.offset"):
        to_object(compose(["cage.offset=-1"]))
    with pytest.raises(ConfigError, match="mesh_collapse_level"):
        to_object(compose(["inflate.mesh_collapse_level=9"]))  # above decimate_cap_levels: never reached
    with pytest.raises(ConfigError, match="decimate_cap_growth"):
        to_object(compose(["inflate.decimate_cap_growth=0.5"]))
    with pytest.raises(ConfigError, match="shrink_sweeps_between"):
        to_object(compose(["inflate.shrink_sweeps_between=5"]))  # more than shrink_sweeps (4)
    assert to_object(compose(["inflate.shrink_sweeps_between=0"])).inflate.shrink_sweeps_between == 0


def test_input_glob_rewrite(tmp_path):
    for name in ("b.obj", "a.obj", "c.ply"):
        (tmp_path / name).write_text("x")
    out = rewrite_overrides([f"input={tmp_path}/*.obj", "cage=obb"])
    assert out == [f"input.path={tmp_path}/a.obj,{tmp_path}/b.obj", "cage=obb"]


def test_api_generate_and_verify_on_arrays():
    v, f = sphere_arrays(2.0, 32)
    v = v + [5.0, 0.0, 0.0]
    result = o3dcage.generate_cage((v, f), overrides=["cage=hull"])
    assert result.verification.ok and result.method == "hull"
    # the result is in the input's own coordinates
    assert np.allclose(result.cage.vertices.mean(axis=0), [5.0, 0.0, 0.0], atol=0.1)
    assert result.verification.mesh_volume == pytest.approx(4 / 3 * np.pi * 8, rel=0.03)  # 32-segment polyhedron
    facts = o3dcage.verify_cage((v, f), result.cage)
    assert facts.ok and facts.faces == len(result.cage.faces)


def test_wheel_ships_the_config_tree(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path), str(REPO)],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    wheel = next(Path(tmp_path).glob("o3dcage-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "o3dcage/conf/config.yaml" in names and "o3dcage/conf/cage/hull.yaml" in names
    assert "o3dcage/conf/verify_app.yaml" in names and "data_synth/__init__.py" in names
