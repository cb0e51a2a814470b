"""The same input gives the same bytes, and ``ok`` is never wrong.

Determinism: two runs, with and without the joints helper process, and Hydra multiruns on one and
two joblib workers write byte-identical cage files. Honesty: an enclosure check that shares no
code with ``o3dcage.verify`` (winding numbers, ``tests/reference/winding.py``) agrees with the
verification of the default cage of every synthetic family, and both catch a cage made to leak.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tests.reference.winding import encloses
from tests.shared import shared_meshes

import o3dcage
from data_synth.families import FAMILIES, make_shape
from o3dcage.mesh.io import write_mesh

pytestmark = pytest.mark.slow

#: fewer samples than the default keep these whole-pipeline runs short; what they test holds for any count
FAST = "sampling.points=20000"
CLI = "import sys; from o3dcage.apps.cli import main; sys.argv[0] = 'o3dcage'; main()"


def o3dcage_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CLI, *args], cwd=cwd, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def two_shapes(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("shapes")
    return [write_mesh(folder / f"{family}.obj", *_arrays(make_shape(family, 3))) for family in ("hand", "table")]


def _arrays(synth) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(synth.vertices), np.asarray(synth.faces)


def test_runs_with_and_without_helper_and_on_one_or_two_workers_give_the_same_bytes(tmp_path, two_shapes):
    first = two_shapes[0]
    singles = {}
    for helper in ("false", "true"):
        out = tmp_path / f"helper_{helper}"
        r = o3dcage_cli(f"input={first}", FAST, f"joints.helper={helper}", f"output.dir={out}", "output.html=false",
                        cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        singles[helper] = (out / "cage.obj").read_bytes()
    assert singles["false"] == singles["true"]
    sweeps = {}
    for workers in (1, 2):
        sweep = tmp_path / f"sweep_{workers}"
        r = o3dcage_cli("-m", f"input={first},{two_shapes[1]}", FAST, "output.html=false", "hydra/launcher=joblib",
                        f"hydra.launcher.n_jobs={workers}", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        sweeps[workers] = [(sweep / str(k) / "cage.obj").read_bytes() for k in range(2)]
    assert sweeps[1] == sweeps[2]
    assert sweeps[1][0] == singles["false"]


@pytest.fixture(scope="module")
def family_cages() -> dict[str, tuple]:
    """The cage of seed 0 of every synthetic family (default config but for the sample count), with its mesh."""
    out = {}
    for family in FAMILIES:
        synth = make_shape(family, 0)
        result = o3dcage.generate_cage(_arrays(synth), overrides=[FAST, "joints.helper=false"])
        out[family] = (_arrays(synth), result)
    return out


def test_the_winding_check_agrees_with_the_verification_on_every_family(family_cages):
    for family, ((v, f), result) in family_cages.items():
        independent = encloses(result.cage.vertices, result.cage.faces, v, f)
        assert independent == result.verification.enclosing, family
        assert result.verification.ok, family


def test_a_cage_made_to_leak_fails_both_checks_and_the_verify_command(tmp_path, family_cages):
    (v, f), result = family_cages["humanoid"]
    cage_vertices = np.array(result.cage.vertices, dtype=np.float64)
    # the cage vertex nearest to the mesh, pushed to the mesh's centre: the mesh now pokes out
    nearest = int(np.argmin(np.min(np.linalg.norm(cage_vertices[:, None] - v[None, ::50], axis=2), axis=1)))
    cage_vertices[nearest] = v.mean(axis=0)
    assert not encloses(cage_vertices, result.cage.faces, v, f)
    facts = o3dcage.verify_cage((v, f), (cage_vertices, result.cage.faces))
    assert not facts.enclosing and not facts.ok
    mesh_path = write_mesh(tmp_path / "mesh.obj", v, f)
    cage_path = write_mesh(tmp_path / "leaky_cage.obj", cage_vertices, result.cage.faces)
    code = "import sys; from o3dcage.apps.cli import verify_main; sys.argv[0] = 'o3dcage-verify'; verify_main()"
    r = subprocess.run([sys.executable, "-c", code, f"input={mesh_path}", f"cage={cage_path}",
                        f"output.dir={tmp_path / 'check'}", "output.html=false"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "enclosing=False" in r.stdout


@pytest.mark.shared
@pytest.mark.parametrize("path", shared_meshes(), ids=lambda p: p.stem)
def test_the_winding_check_agrees_on_every_shared_mesh(path):
    result = o3dcage.generate_cage(path, overrides=["joints.helper=false"])
    shape = result.shape
    vertices = shape.input_vertices()
    assert encloses(result.cage.vertices, result.cage.faces, vertices, shape.faces) == result.verification.enclosing
    assert result.verification.ok
