"""Tests of the procedural shape generator (data_synth)."""
from __future__ import annotations

import hashlib

import numpy as np
import pytest

from data_synth.character import tpose_character
from data_synth.labels import check_shape, is_valid, winding_numbers
from o3dcage.geometry.manifold_ops import status_name, to_manifold


def _digest(shape) -> str:
    h = hashlib.sha256()
    for arr in (shape.vertices, shape.faces, shape.joints, shape.joint_radii, shape.face_part,
                shape.skeleton_nodes, shape.skeleton_edges):
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_tpose_closed_genus0_joints_inside(seed: int) -> None:
    s = tpose_character(seed)
    man = to_manifold(s.vertices, s.faces)
    assert status_name(man) == "NoError"
    assert len(man.decompose()) == 1
    assert man.genus() == 0
    assert man.volume() > 0
    w = winding_numbers(s.vertices, s.faces, s.joints)
    assert np.all(w > 0.99), w
    facts = check_shape(s)
    assert is_valid(facts), facts
    # every labelled joint ball stays (almost) inside: clearance ~ radius
    assert facts["min_joint_clearance"] > 0.9
    assert 3000 <= len(s.faces) <= 20000
    height = s.vertices[:, 1].max() - s.vertices[:, 1].min()
    assert 1.4 < height < 2.2
    assert set(s.joint_types) == {"neck", "shoulder", "elbow", "wrist", "hip", "knee", "ankle"}
    assert len(s.joints) == 13
    assert s.face_part.min() >= 0 and s.face_part.max() < len(s.part_names)
    # every part contributes faces
    assert np.all(np.bincount(s.face_part, minlength=len(s.part_names)) > 0)


def test_tpose_arms_straight_out() -> None:
    s = tpose_character(0)
    idx = {n: k for k, n in enumerate(s.joint_names)}
    for side in ("left", "right"):
        sh, el, wr = (s.joints[idx[f"{side}_{n}"]] for n in ("shoulder", "elbow", "wrist"))
        assert abs(sh[1] - el[1]) < 1e-9 and abs(el[1] - wr[1]) < 1e-9
        assert np.sign(wr[0] - sh[0]) == (1.0 if side == "left" else -1.0)


def test_tpose_deterministic_bytes() -> None:
    assert _digest(tpose_character(5)) == _digest(tpose_character(5))
    assert _digest(tpose_character(5)) != _digest(tpose_character(6))


def test_outward_orientation_and_records_readonly() -> None:
    s = tpose_character(0)
    # outward faces: the winding number far outside is 0 and volume positive
    far = winding_numbers(s.vertices, s.faces, np.array([[10.0, 10.0, 10.0]]))
    assert abs(far[0]) < 1e-9
    with pytest.raises(ValueError):
        s.vertices[0, 0] = 1.0


# --------------------------------------------------------------------------- families
from data_synth.families import FAMILIES, make_shape  # noqa: E402
from data_synth.rig import PoseError, Rig  # noqa: E402

EXPECTED_TYPES = {
    "humanoid": {"neck", "shoulder", "elbow", "wrist", "hip", "knee", "ankle"},
    "hand": {"wrist", "knuckle"},
    "quadruped": {"neck", "shoulder", "hip", "knee", "ankle", "hock", "tail_root", "tail"},
    "octopus": {"arm_root", "arm_bend"},
    "chair": {"leg_seat", "back_seat"},
    "table": {"leg_seat"},
    "airplane": {"wing_root", "fin_root"},
}


def _assert_valid_labelled(s) -> None:
    man = to_manifold(s.vertices, s.faces)
    assert status_name(man) == "NoError"
    assert len(man.decompose()) == 1 and man.genus() == 0 and man.volume() > 0
    assert np.all(winding_numbers(s.vertices, s.faces, s.joints) > 0.99)
    assert np.all(winding_numbers(s.vertices, s.faces, s.skeleton_nodes) > 0.5)
    assert np.all(s.joint_radii > 0)
    # skeleton: a tree over all nodes, joints are nodes at the labelled positions
    q = len(s.skeleton_nodes)
    assert len(s.skeleton_edges) == q - 1
    assert np.all(np.bincount(s.skeleton_edges.ravel(), minlength=q) > 0)
    np.testing.assert_allclose(s.skeleton_nodes[s.joint_nodes], s.joints)
    counts = np.bincount(s.face_part, minlength=len(s.part_names))
    assert s.face_part.min() >= 0 and np.all(counts > 0)


@pytest.mark.parametrize("family", FAMILIES)
def test_family_valid_and_labelled(family: str) -> None:
    for seed in (0, 1):
        s = make_shape(family, seed)
        _assert_valid_labelled(s)
        assert s.family == family and s.seed == seed
        assert set(s.joint_types) <= EXPECTED_TYPES[family]
        assert len(s.joints) >= 4
        assert 2000 <= len(s.faces) <= 20000


@pytest.mark.parametrize("family", FAMILIES)
def test_family_deterministic_and_varied(family: str) -> None:
    a, b, c = make_shape(family, 3), make_shape(family, 3), make_shape(family, 4)
    assert _digest(a) == _digest(b)
    assert _digest(a) != _digest(c)


def test_rotation_and_pose_change_geometry_not_topology() -> None:
    rest = make_shape("humanoid", 2, rotate=False, pose=0.0)
    posed = make_shape("humanoid", 2, rotate=False, pose=1.0)
    turned = make_shape("humanoid", 2, rotate=True, pose=1.0)
    for s in (rest, posed, turned):
        _assert_valid_labelled(s)
    # the same bones keep their lengths under bends and rotation
    def bone_lengths(s):
        e = s.skeleton_edges
        return np.linalg.norm(s.skeleton_nodes[e[:, 0]] - s.skeleton_nodes[e[:, 1]], axis=1)

    np.testing.assert_allclose(bone_lengths(rest), bone_lengths(posed), rtol=1e-9, atol=1e-12)
    assert np.abs(rest.joints - posed.joints).max() > 0.05
    # rest humanoid: the elbows lie on the straight shoulder-wrist line
    idx = {n: k for k, n in enumerate(rest.joint_names)}
    sh, el, wr = (rest.joints[idx[f"left_{n}"]] for n in ("shoulder", "elbow", "wrist"))
    assert np.linalg.norm(np.cross(el - sh, wr - sh)) < 1e-9


def test_unknown_family_raises() -> None:
    with pytest.raises(ValueError, match="unknown family"):
        make_shape("dragon", 0)


def test_colliding_parts_raise_pose_error() -> None:
    from data_synth.primitives import rounded_box

    rig = Rig()
    root = rig.node("root", [0.0, 0.0, 0.0], None, 0.1)
    rig.solid("body", rounded_box([0, 0, 0], [0.2, 0.2, 0.2], 0.05), root)
    a = rig.node("a", [0.15, 0.0, 0.0], root, 0.05)
    a2 = rig.node("a2", [0.6, 0.0, 0.0], a, 0.05)
    b = rig.node("b", [-0.15, 0.0, 0.0], root, 0.05)
    b2 = rig.node("b2", [-0.6, 0.0, 0.0], b, 0.05)
    rig.limb("arm_a", a, a2)
    rig.limb("arm_b", b, b2)
    s = rig.build("ok", "test", 0)
    _assert_valid_labelled_no_joints(s)
    # fold arm a back over the body onto arm b: a handle -> PoseError
    rig.bend(a, [0.0, 0.0, 1.0], np.pi * 0.98)
    with pytest.raises(PoseError):
        rig.build("bad", "test", 0)


def _assert_valid_labelled_no_joints(s) -> None:
    man = to_manifold(s.vertices, s.faces)
    assert status_name(man) == "NoError" and man.genus() == 0 and len(man.decompose()) == 1
    assert len(s.joints) == 0 and len(s.skeleton_edges) == len(s.skeleton_nodes) - 1


# --------------------------------------------------------------------------- dataset + CLI
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from data_synth.config import SynthConfig, SynthOutputConfig, rewrite_overrides  # noqa: E402
from data_synth.dataset import shape_plan, write_dataset  # noqa: E402
from o3dcage.mesh.io import read_mesh  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _medial_available() -> bool:
    try:
        import o3dcage.medial.shrinking_ball  # noqa: F401
        import o3dcage.mesh.sampling  # noqa: F401
    except ImportError:
        return False
    return hasattr(o3dcage.medial.shrinking_ball, "compute_medial_axis") and hasattr(o3dcage.mesh.sampling, "sample_surface")


def _check_dataset(out: Path, n: int) -> dict:
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["count"] == n == len(manifest["shapes"])
    for entry in manifest["shapes"]:
        v, f = read_mesh(out / entry["mesh"])
        man = to_manifold(v, f)
        assert status_name(man) == "NoError", entry["name"]
        assert len(man.decompose()) == 1 and man.genus() == 0 and man.volume() > 0
        lab = np.load(out / entry["labels_npz"])
        assert len(lab["face_part"]) == len(f)
        assert np.all(winding_numbers(v, f, lab["joints"]) > 0.99), entry["name"]
        # unit coordinates = the normalisation applied to input coordinates
        center, scale = lab["norm_center"], float(lab["norm_scale"])
        np.testing.assert_allclose(lab["joints_unit"], (lab["joints"] - center) / scale, atol=1e-12)
        np.testing.assert_allclose(lab["joint_radii_unit"], lab["joint_radii"] / scale, atol=1e-12)
        assert np.linalg.norm((v - center) / scale, axis=1).max() == pytest.approx(1.0, abs=1e-6)
        doc = json.loads((out / entry["labels_json"]).read_text())
        assert doc["family"] == entry["family"] and len(doc["joints"]) == len(lab["joints"])
        np.testing.assert_allclose([j["center_unit"] for j in doc["joints"]], lab["joints_unit"], atol=1e-12)
        assert doc["checks"]["genus"] == 0
    return manifest


def test_shape_plan_round_robin() -> None:
    plan = shape_plan(5, ["hand", "chair"], 10)
    assert plan == [("hand", 10), ("chair", 11), ("hand", 12), ("chair", 13), ("hand", 14)]


def test_rewrite_medial_flag() -> None:
    assert rewrite_overrides(["medial=false", "n=3", "medial.keep=5"]) == ["medial.enabled=false", "n=3", "medial.keep=5"]
    assert rewrite_overrides(["medial=default"]) == ["medial=default"]


def test_write_dataset_valid_and_deterministic(tmp_path: Path) -> None:
    cfg = SynthConfig(n=len(FAMILIES), output=SynthOutputConfig(dir=str(tmp_path / "a")), progress=False)
    cfg.medial.enabled = False
    manifest = write_dataset(cfg)
    _check_dataset(tmp_path / "a", len(FAMILIES))
    assert set(manifest["families"]) == set(FAMILIES)
    cfg2 = SynthConfig(n=3, output=SynthOutputConfig(dir=str(tmp_path / "b")), progress=False)
    cfg2.medial.enabled = False
    write_dataset(cfg2)
    for entry in manifest["shapes"][:3]:
        for key in ("mesh", "labels_json", "labels_npz"):
            assert (tmp_path / "a" / entry[key]).read_bytes() == (tmp_path / "b" / entry[key]).read_bytes()


def test_cli_writes_valid_dataset(tmp_path: Path) -> None:
    out = tmp_path / "synth"
    n = 4
    proc = subprocess.run(
        [sys.executable, "-m", "data_synth.cli", f"n={n}", f"output.dir={out}", "output.format=obj", "medial=false",
         "progress=false", "seed=100"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "deprecated" not in proc.stderr
    manifest = _check_dataset(out, n)
    assert [e["seed"] for e in manifest["shapes"]] == list(range(100, 100 + n))
    assert all(e["mesh"] == f"meshes/{e['name']}.obj" for e in manifest["shapes"])
    assert manifest["config"]["output"] == {"format": "obj"}
    # nothing but the dataset in the output directory
    assert sorted(p.name for p in out.iterdir()) == ["labels", "manifest.json", "meshes"]


def test_cli_bad_family_exits_2(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "data_synth.cli", "n=2", f"out={tmp_path / 'x'}", "families=[dragon]", "medial=false"],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert "unknown families" in proc.stderr and "Traceback" not in proc.stderr
    # ``out=`` is the old spelling of ``output.dir=``: one notice, then the run goes on to its config error
    assert proc.stderr.splitlines()[0] == "o3dcage-synth: 'out=' is deprecated; use 'output.dir='"
    proc = subprocess.run(
        [sys.executable, "-m", "data_synth.cli", "n=2", f"output.dir={tmp_path / 'y'}", "output.format=stl"],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2 and "output.format must be one of ['ply', 'obj', 'off']" in proc.stderr


@pytest.mark.skipif(not _medial_available(), reason="o3dcage.medial.shrinking_ball / o3dcage.mesh.sampling not available")
def test_dataset_medial_balls_inside(tmp_path: Path) -> None:
    cfg = SynthConfig(n=1, families=["humanoid"], output=SynthOutputConfig(dir=str(tmp_path)), progress=False)
    cfg.sampling.points = 4000
    cfg.medial.keep = 500
    manifest = write_dataset(cfg)
    entry = manifest["shapes"][0]
    lab = np.load(tmp_path / entry["labels_npz"])
    c, r = lab["medial_centers"].astype(np.float64), lab["medial_radii"].astype(np.float64)
    assert len(r) == 500 and entry["medial_balls"] == 500 and np.all(r > 0)
    v, f = read_mesh(tmp_path / entry["mesh"])
    vu = (v - lab["norm_center"]) / float(lab["norm_scale"])
    assert np.all(winding_numbers(vu, f, c) > 0.5)
    # the balls are medial: radius ~ distance from the centre to the surface
    # (certified against 4000 samples only, so allow a little oversize)
    from data_synth.labels import surface_distance

    rel = (r - surface_distance(vu, f, c)) / r
    assert np.median(np.abs(rel)) < 0.05 and np.quantile(rel, 0.95) < 0.2
