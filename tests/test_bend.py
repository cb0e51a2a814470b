"""Bending a cage at a joint (o3dcage.deform.bend, joint_branch, joint_bend, bend_test) and the bench section."""
from __future__ import annotations

import numpy as np
import pytest

from o3dcage.apps.bench_bend import BendBenchConfig, bend_markdown, check_bend_config
from o3dcage.coarse.build import build_coarse_cage
from o3dcage.config import SectionsConfig
from o3dcage.deform import bind, measure_bend, rigid_fit, rotation_matrix
from o3dcage.deform.bend_summary import summarise, verdict
from o3dcage.deform.bend_test import JointRow, joint_rows
from o3dcage.deform.ground_truth import face_segments, subtree, truth_sides
from o3dcage.deform.joint_bend import bend_at_joint, edge_length_change, measure_joint_bend
from o3dcage.deform.joint_branch import DEFAULT_HINT, joint_branch
from o3dcage.errors import ConfigError, InvalidMeshError
from o3dcage.records import Skeleton
from o3dcage.sections.cut import cut_sections
from o3dcage.testing.synth_cases import l_case


def test_rigid_fit_recovers_a_rotation():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(50, 3))
    rotation = rotation_matrix([1.0, 2.0, -0.5], 37.0)
    fit = rigid_fit(points, points @ rotation.T + [1.0, -2.0, 0.5])
    assert fit.rms < 1e-12 and fit.angle_deg == pytest.approx(37.0, abs=1e-9)
    assert np.allclose(fit.rotation, rotation, atol=1e-12)
    assert rigid_fit(points, points @ rotation_matrix([0, 0, 1], 179.0).T).angle_deg == pytest.approx(179.0)


def test_measures_of_an_exact_bend_and_of_a_stretch():
    rng = np.random.default_rng(1)
    rest = rng.uniform(-1.0, 1.0, size=(400, 3))
    distal, proximal = rest[:, 0] > 0.2, rest[:, 0] < -0.2
    bent = rest.copy()
    bent[distal] = rest[distal] @ rotation_matrix([0, 0, 1], 45.0).T
    m = measure_bend(rest, bent, distal, proximal, np.zeros(3), 0.05, 45.0)
    assert m.rigidity < 1e-12 and m.leak == 0.0 and m.angle_error_deg < 1e-9
    assert m.distal == distal.sum() and m.proximal == proximal.sum()
    stretched = bent.copy()
    stretched[distal] *= [1.1, 1.0, 1.0]
    stretched[proximal] += [0.0, 0.01, 0.0]
    m = measure_bend(rest, stretched, distal, proximal, np.zeros(3), 0.05, 45.0)
    assert m.rigidity > 0.01 and m.leak == pytest.approx(0.01 / np.linalg.norm(np.ptp(rest, axis=0)), rel=1e-9)
    with pytest.raises(InvalidMeshError, match="distal part has no vertex"):
        measure_bend(rest, bent, np.zeros(400, dtype=bool), proximal, np.zeros(3), 0.05, 45.0)


def _arm_skeleton(bent_deg: float) -> Skeleton:
    """A thin arm along +x from the origin (nodes 0-6, bent by ``bent_deg`` about z at node 3, x = 0.3)
    and a thick trunk along -y from the origin (nodes 7-13)."""
    trunk = [[0.0, -0.1 * k, 0.0] for k in range(1, 8)]
    turn = rotation_matrix([0, 0, 1], bent_deg)
    arm = [[0.1 * k, 0.0, 0.0] for k in range(4)] + [list(np.array([0.3, 0, 0]) + turn @ [0.1 * k, 0, 0])
                                                    for k in range(1, 4)]
    nodes = np.array(arm + trunk)
    edges = [(k, k + 1) for k in range(6)] + [(0, 7)] + [(7 + k, 8 + k) for k in range(6)]
    radii = np.r_[np.full(7, 0.03), np.full(7, 0.2)]
    return Skeleton(nodes=nodes, radii=radii, edges=np.array(edges))


def test_joint_branch_takes_the_light_side_as_distal():
    straight = joint_branch(_arm_skeleton(0.0), [0.3, 0.0, 0.0], 0.04)
    assert straight.node == 3 and len(straight.distal_nodes) == 3 and np.all(straight.distal_nodes[:, 0] > 0.35)
    assert np.allclose(straight.bone, [1, 0, 0]) and np.allclose(straight.parent, [1, 0, 0])
    assert np.allclose(straight.axis_hint(), DEFAULT_HINT)
    bent = joint_branch(_arm_skeleton(40.0), [0.31, 0.01, 0.0], 0.04)
    assert bent.node == 3 and np.degrees(np.arccos(bent.bone @ bent.parent)) == pytest.approx(40.0, abs=1e-9)
    assert np.allclose(bent.axis_hint(), [0, 0, 1]) and np.allclose(bent.axis_hint([1, 0, 0]), [1, 0, 0])
    shoulder = joint_branch(_arm_skeleton(0.0), [0.0, 0.0, 0.0], 0.04)  # the arm is lighter than the trunk
    assert len(shoulder.distal_nodes) == 6 and np.allclose(shoulder.bone, [1, 0, 0])
    with pytest.raises(InvalidMeshError, match="1 side"):
        joint_branch(_arm_skeleton(0.0), [0.6, 0.0, 0.0], 0.04)  # a leaf: nothing beyond it


@pytest.fixture(scope="module")
def l_coarse():
    """The coarse cage of an L (arms along +y and +x) on its skeleton, with its joint at the corner."""
    shape, skel, joints = l_case()
    coarse = build_coarse_cage(shape, skel, cut_sections(shape, skel, joints, SectionsConfig()))
    return shape, skel, joints, np.asarray(coarse.cage.vertices), np.asarray(coarse.cage.faces)


def test_the_distal_rule_picks_the_arm_beyond_the_joint(l_coarse):
    shape, skel, joints, cv, cf = l_coarse
    branch = joint_branch(skel, joints.centers[0], float(joints.radii[0]))
    arm = int(np.abs(branch.bone).argmax())
    bend = bend_at_joint(cv, cf, branch, 30.0)
    height = (cv - branch.center) @ branch.bone
    assert bend.distal.any() and np.all(height[bend.distal] > 0)
    assert np.all(bend.distal[height > 0.5 * np.ptp(cv[:, arm])])  # the far end of the arm moves
    assert abs(bend.axis @ branch.bone) < 1e-12
    moved = bend.apply(cv)
    assert np.array_equal(moved[~bend.distal], cv[~bend.distal])
    assert np.allclose(np.linalg.norm(moved - branch.center, axis=1), np.linalg.norm(cv - branch.center, axis=1))


def test_a_mesh_bent_in_its_coarse_cage(l_coarse):
    """The coarse cage lies inside the mesh: MVC extrapolate; the measures still name a bend of about 30°."""
    shape, skel, joints, cv, cf = l_coarse
    branch = joint_branch(skel, joints.centers[0], float(joints.radii[0]))
    bend = bend_at_joint(cv, cf, branch, 30.0)
    deformed = bind(cv, cf, shape.vertices).deform(bend.apply(cv))
    report = measure_joint_bend(shape.vertices, deformed, shape.faces, branch, 30.0)
    assert report.measures.angle_error_deg < 5.0 and report.measures.leak < 0.01
    assert 0.0 < report.edge_change < 0.05
    assert edge_length_change(shape.vertices, shape.vertices, shape.faces, np.ones(len(shape.vertices), bool)) == 0


def test_ground_truth_sides_of_a_hand():
    from data_synth.families import make_shape

    shape = make_shape("hand", 0)
    segments = face_segments(shape)
    k = shape.joint_names.index("index_pip")
    sides = truth_sides(shape, k, segments)
    node = int(shape.joint_nodes[k])
    assert len(sides.branch.distal_nodes) == len(subtree(shape.skeleton_edges, node)) > 0
    assert not (sides.distal & sides.proximal).any() and sides.distal.sum() < 0.1 * len(shape.vertices)
    index_parts = [i for i, name in enumerate(shape.part_names) if name.startswith("index_")]
    distal_parts = set(np.unique(shape.face_part[np.isin(shape.faces, np.flatnonzero(sides.distal)).all(axis=1)]))
    assert distal_parts and distal_parts <= set(index_parts)
    assert sides.branch.bone @ (sides.branch.distal_nodes.mean(axis=0) - sides.branch.center) > 0


def test_joint_rows_and_summary_on_a_chair_in_its_box():
    """An obb cage around a chair: one row per ground-truth joint, finite measures, a summary and verdict."""
    import o3dcage
    from data_synth.families import make_shape

    shape = make_shape("chair", 0)
    result = o3dcage.generate_cage((shape.vertices, shape.faces), overrides=["cage=obb"])
    base = {"family": "chair", "seed": 0, "method": "obb", "cage_faces": 12, "cage_verified": True}
    rows = joint_rows(shape, result.cage.vertices, result.cage.faces, 45.0, base)
    assert [r.joint for r in rows] == list(shape.joint_names)
    assert all(r.error is not None or np.isfinite([r.rigidity, r.leak, r.angle_error_deg]).all() for r in rows)
    twin = [JointRow(**{**r.to_dict(), "method": "hull"}) for r in rows]
    summary = summarise([*rows, *twin], ["chair"], ["hull", "obb"])
    assert summary["all"]["obb"]["joints"] == summary["chair"]["hull"]["joints"] == sum(r.error is None for r in rows)
    assert verdict(summary) == {}  # no mat rows: nothing to judge
    mat = [JointRow(**{**r.to_dict(), "method": "mat"}) for r in rows]
    judged = verdict(summarise([*mat, *twin], ["chair"], ["mat", "hull"]))
    assert judged["rigidity"]["ratio_mat_hull"] == pytest.approx(1.0)
    assert judged["rigidity"]["half_of_hull"] is False
    section = {"angle_deg": 45.0, "seeds": 1, "seconds": 1.0, "loop_seconds": 0.5, "methods": ["mat", "hull"],
               "summary": summarise([*mat, *twin], ["chair"], ["mat", "hull"]), "verdict": judged, "failures": []}
    assert "| chair |" in bend_markdown(section) and "mat/hull rigidity" in bend_markdown(section)


def test_bend_section_config_is_checked():
    with pytest.raises(ConfigError, match="unknown families or methods dragon"):
        check_bend_config(BendBenchConfig(families=["dragon"]))
    with pytest.raises(ConfigError, match="seeds >= 1"):
        check_bend_config(BendBenchConfig(seeds=0))
    check_bend_config(BendBenchConfig())


@pytest.mark.slow
def test_the_bench_writes_its_bend_section(tmp_path):
    """``o3dcage-bench bend.enabled=true``: bend.json (every row), bend.md and a section in results.md."""
    import json

    from o3dcage.apps.bench import BenchConfig, BenchMethod, BenchOutputConfig, SyntheticSetConfig, run_bench

    out = tmp_path / "out"
    cfg = BenchConfig(output=BenchOutputConfig(dir=str(out), format=None), methods=[BenchMethod.obb],
                      thumbnails=False, progress=False, docs=None, history=None, isolate=False,
                      synthetic=SyntheticSetConfig(families=["table"], seeds=1, character=False),
                      bend=BendBenchConfig(enabled=True, families=["table"], seeds=1, methods=["hull", "obb"]))
    results = run_bench(cfg)
    section = json.loads((out / "bend.json").read_text())
    assert len(section["rows"]) == 2 * 4 and {r["method"] for r in section["rows"]} == {"hull", "obb"}
    assert "rows" not in results["bend"] and results["bend"]["summary"]["table"]["obb"]["joints"] == 4
    assert "## Bend test" in (out / "results.md").read_text() and "| table |" in (out / "bend.md").read_text()
