"""Tests of the joints stage: snapping, radius rule, manual joints, dispatch, PointNet++ parts."""
from __future__ import annotations

import numpy as np
import pytest

from o3dcage.config import JointsConfig, JointsMethod
from o3dcage.errors import ConfigError
from o3dcage.joints import predict_joints
from o3dcage.joints.manual import manual_joints
from o3dcage.joints.radius import radius_change_profile, radius_joint_nodes
from o3dcage.joints.snap import merge_close, snap_to_skeleton
from o3dcage.records import MedialAxis, Normalization, Shape, Skeleton


def polyline_skeleton(points: np.ndarray, radii: np.ndarray) -> Skeleton:
    n = len(points)
    edges = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    return Skeleton(nodes=points, radii=radii, edges=edges)


def straight(n: int = 41, length: float = 1.6) -> np.ndarray:
    x = np.linspace(-length / 2, length / 2, n)
    return np.column_stack([x, np.zeros(n), np.zeros(n)])


def tiny_shape(normalization: Normalization | None = None) -> Shape:
    v = np.array([[0, 0, 0], [0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]], dtype=float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return Shape(vertices=v, faces=f, normalization=normalization or Normalization.identity())


NO_MEDIAL = MedialAxis(centers=np.zeros((0, 3)), radii=np.zeros(0), contacts=np.zeros((0, 2), dtype=np.int32))


# ----------------------------------------------------------------------------- snapping
def test_merge_close_links_chains_and_keeps_far_points():
    c = np.array([[0, 0, 0], [0.02, 0, 0], [0.04, 0, 0], [1, 0, 0]], dtype=float)
    r = np.array([1.0, np.nan, 3.0, 5.0])
    m, mr = merge_close(c, r, 0.025)
    assert m.shape == (2, 3)
    np.testing.assert_allclose(m[0], [0.02, 0, 0])
    np.testing.assert_allclose(mr, [2.0, 5.0])


def test_snap_splits_edge_at_projection():
    sk = polyline_skeleton(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]], float), np.array([0.1, 0.3, 0.1]))
    out = snap_to_skeleton(sk, np.array([[0.5, 0.2, 0.0]]), None, 0.03)
    new = out.skeleton
    assert len(new.nodes) == 4 and len(new.edges) == 3
    np.testing.assert_allclose(out.centers[0], [0.5, 0, 0])
    np.testing.assert_allclose(out.radii[0], 0.2)  # interpolated skeleton radius
    np.testing.assert_allclose(new.nodes[out.nodes[0]], out.centers[0])
    # still one path; the new node has degree 2 and lies between nodes 0 and 1
    assert sorted(new.degree.tolist()) == [1, 1, 2, 2]
    assert len(new.branches()) == 1
    np.testing.assert_allclose(out.distance, [0.2])


def test_snap_takes_nearby_node_and_dedupes():
    sk = polyline_skeleton(straight(5, 1.0), np.full(5, 0.1))
    # both are within merge distance of node 2 (x = 0) but not of each other's merge radius
    pts = np.array([[0.02, 0.01, 0.0], [-0.025, 0.0, 0.0]])
    out = snap_to_skeleton(sk, pts, np.array([0.2, 0.4]), 0.03)
    assert len(out.skeleton.nodes) == 5  # no split
    assert out.nodes.tolist() == [2]
    np.testing.assert_allclose(out.radii, [0.3])


def test_snap_several_joints_on_one_edge_in_order():
    sk = polyline_skeleton(np.array([[0, 0, 0], [1, 0, 0]], float), np.array([0.1, 0.1]))
    pts = np.array([[0.7, 0, 0], [0.3, 0.05, 0], [0.5, -0.05, 0]])
    out = snap_to_skeleton(sk, pts, None, 0.03)
    new = out.skeleton
    assert len(new.nodes) == 5 and len(new.edges) == 4
    paths = new.branches()
    assert len(paths) == 1
    xs = new.nodes[paths[0], 0]
    assert np.all(np.diff(xs) > 0) or np.all(np.diff(xs) < 0)
    np.testing.assert_allclose(np.sort(out.centers[:, 0]), [0.3, 0.5, 0.7])


def test_snap_pulls_skeleton_through_near_joint():
    pts = straight(5, 1.0)
    sk = polyline_skeleton(pts, np.full(5, 0.1))
    joint = np.array([[0.1, 0.06, 0.0]])  # 0.06 off the edge (0, 0.25)
    out = snap_to_skeleton(sk, joint, np.array([0.07]), 0.03, pull_distance=0.1)
    new = out.skeleton
    np.testing.assert_allclose(out.centers, joint)  # the joint keeps its position ...
    np.testing.assert_allclose(new.nodes[out.nodes], out.centers)  # ... on a skeleton node
    np.testing.assert_array_equal(new.nodes[:5], pts)  # existing nodes never move
    assert len(new.nodes) == 6 and len(new.edges) == 5 and len(new.branches()) == 1
    nb = new.neighbors()[int(out.nodes[0])]
    assert sorted(nb) == [2, 3]  # between the nodes at x = 0 and x = 0.25
    np.testing.assert_allclose(new.radii[out.nodes[0]], 0.07)  # the pulled node takes the joint's radius
    assert out.pulled.tolist() == [True] and out.distance[0] < 1e-12
    # beyond pull_distance the joint is projected as before
    far = snap_to_skeleton(sk, np.array([[0.1, 0.2, 0.0]]), None, 0.03, pull_distance=0.1)
    np.testing.assert_allclose(far.centers, [[0.1, 0, 0]])
    assert far.pulled.tolist() == [False]
    np.testing.assert_allclose(far.distance, [0.2])


def test_snap_pulled_joint_keeps_own_node_near_existing_one():
    sk = polyline_skeleton(straight(5, 1.0), np.full(5, 0.1))
    joint = np.array([[0.01, 0.04, 0.0]])  # 0.041 from node 2: a projected joint would take it
    pulled = snap_to_skeleton(sk, joint, None, 0.03, pull_distance=0.1)
    np.testing.assert_allclose(pulled.centers, joint)
    projected = snap_to_skeleton(sk, joint, None, 0.03, pull_distance=0.0)
    assert projected.nodes.tolist() == [2] and len(projected.skeleton.nodes) == 5


def test_snap_inside_test_vetoes_pull():
    sk = polyline_skeleton(straight(5, 1.0), np.full(5, 0.1))
    joint = np.array([[0.1, 0.06, 0.0]])

    def slab(points: np.ndarray) -> np.ndarray:  # the shape: |y| < 0.03
        return np.abs(points[:, 1]) < 0.03

    out = snap_to_skeleton(sk, joint, None, 0.03, pull_distance=0.1, inside=slab)
    np.testing.assert_allclose(out.centers, [[0.1, 0, 0]])
    assert out.pulled.tolist() == [False]
    ok = snap_to_skeleton(sk, joint, None, 0.03, pull_distance=0.1, inside=lambda p: np.ones(len(p), bool))
    np.testing.assert_allclose(ok.centers, joint)


def test_snap_at_junction_takes_the_arm_towards_the_joint():
    # three orthogonal arms from node 0; the joint lies behind the junction, leaning towards +x
    nodes = np.array([[0, 0, 0], [0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]], float)
    edges = np.array([[0, 3], [0, 2], [0, 1]])
    sk = Skeleton(nodes=nodes, radii=np.full(4, 0.1), edges=edges)
    joint = np.array([[-0.01, -0.05, -0.05]])
    out = snap_to_skeleton(sk, joint, None, 0.03, pull_distance=0.2)
    new_node = int(out.nodes[0])
    assert new_node == 4
    assert sorted(out.skeleton.neighbors()[new_node]) == [0, 1]
    np.testing.assert_allclose(out.centers, joint)


def test_snap_projects_joint_beyond_a_leaf():
    sk = polyline_skeleton(straight(5, 1.0), np.full(5, 0.1))
    out = snap_to_skeleton(sk, np.array([[0.55, 0.02, 0.0]]), None, 0.03, pull_distance=0.2)
    assert out.nodes.tolist() == [4] and len(out.skeleton.nodes) == 5  # the leaf tip itself


def test_snap_empty_inputs():
    sk = polyline_skeleton(straight(3), np.full(3, 0.1))
    out = snap_to_skeleton(sk, np.zeros((0, 3)), None, 0.03)
    assert out.skeleton is sk and len(out.centers) == 0


# ----------------------------------------------------------------------------- radius rule
def test_radius_profile_step():
    arc = np.linspace(0, 1, 21)
    r = np.where(arc < 0.5, 0.1, 0.05)
    change = radius_change_profile(arc, r, 0.1)
    assert np.isnan(change[0]) and np.isnan(change[-1])
    assert np.nanargmax(change) in (9, 10)  # the step lies between nodes 9 and 10
    assert np.nanmax(change) == pytest.approx(0.5, abs=0.2)
    assert np.nanmin(change) < 1e-12


def test_radius_rule_finds_the_step_only():
    pts = straight(81, 1.6)
    x = pts[:, 0]
    r = np.where(x < 0.2, 0.06, 0.03)  # one sharp change at x = 0.2
    sk = polyline_skeleton(pts, r)
    nodes = radius_joint_nodes(sk, threshold=0.25)
    assert len(nodes) == 1
    assert abs(x[nodes[0]] - 0.2) < 0.05
    # a constant-radius branch has no joint
    assert len(radius_joint_nodes(polyline_skeleton(pts, np.full(81, 0.05)), 0.25)) == 0


def test_radius_rule_ignores_branch_ends():
    pts = straight(81, 1.6)
    r = np.full(81, 0.05)
    r[:3] = 0.02  # a tapering tip right at the leaf
    sk = polyline_skeleton(pts, r)
    assert len(radius_joint_nodes(sk, 0.25, end_margin=3.0)) == 0


# ----------------------------------------------------------------------------- manual joints
def test_manual_joints_use_input_coordinates():
    norm = Normalization(center=np.array([10.0, 0.0, 0.0]), scale=4.0)
    centers, radii = manual_joints([[12.0, 0.0, 0.0], [10, 4, 0]], norm)
    np.testing.assert_allclose(centers, [[0.5, 0, 0], [0, 1, 0]])
    assert np.all(np.isnan(radii))


@pytest.mark.parametrize("bad", [[[1, 2]], [["a", 0, 0]], [[0, 0, float("nan")]], [1, 2, 3]])
def test_manual_joints_reject_malformed(bad):
    with pytest.raises(ConfigError, match="joints.points"):
        manual_joints(bad, Normalization.identity())


# ----------------------------------------------------------------------------- dispatch
def bar_shape(normalization: Normalization | None = None) -> Shape:
    """A 1.8 x 0.4 x 0.4 box around the x axis (unit space)."""
    from o3dcage.testing.analytic_shapes import box_arrays

    v, f = box_arrays((1.8, 0.4, 0.4))
    return Shape(vertices=v, faces=f, normalization=normalization or Normalization.identity())


def test_predict_joints_manual_pulls_skeleton_in_unit_space():
    norm = Normalization(center=np.array([0.0, 0.0, 5.0]), scale=2.0)
    shape = bar_shape(norm)
    sk = polyline_skeleton(straight(9, 1.6), np.full(9, 0.1))
    # input point (0.25, 0.1, 5) -> unit (0.125, 0.05, 0): inside the bar, 0.05 off the skeleton
    cfg = JointsConfig(method=JointsMethod.manual, points=[[0.25, 0.1, 5.0]])
    joints, new_sk = predict_joints(shape, sk, NO_MEDIAL, cfg)
    assert joints.source == "manual"
    np.testing.assert_allclose(joints.centers, [[0.125, 0.05, 0]], atol=1e-12)
    assert len(new_sk.nodes) == 10 and len(new_sk.branches()) == 1
    np.testing.assert_allclose(joints.radii, [0.1])
    # pull_distance = 0: the joint is projected onto the skeleton (x = 0.125, between nodes 0.0 and 0.2)
    cfg0 = JointsConfig(method=JointsMethod.manual, points=[[0.25, 0.1, 5.0]], pull_distance=0.0)
    joints0, sk0 = predict_joints(shape, sk, NO_MEDIAL, cfg0)
    np.testing.assert_allclose(joints0.centers, [[0.125, 0, 0]], atol=1e-12)
    assert len(sk0.nodes) == 10
    # a point beyond the bar's surface would bend the skeleton out of the shape: projected
    out = JointsConfig(method=JointsMethod.manual, points=[[0.25, 0.6, 5.0]])
    joints_out, _ = predict_joints(shape, sk, NO_MEDIAL, out)
    np.testing.assert_allclose(joints_out.centers, [[0.125, 0, 0]], atol=1e-12)
    with pytest.raises(ConfigError, match="pull_distance"):
        predict_joints(shape, sk, NO_MEDIAL, JointsConfig(method=JointsMethod.manual, points=[[0, 0, 5]], pull_distance=-1))


def test_predict_joints_radius_plus_extra():
    pts = straight(81, 1.6)
    sk = polyline_skeleton(pts, np.where(pts[:, 0] < 0.2, 0.06, 0.03))
    cfg = JointsConfig(method=JointsMethod.radius, extra=[[-0.5, 0.0, 0.0]])
    joints, _ = predict_joints(tiny_shape(), sk, NO_MEDIAL, cfg)
    assert joints.source == "radius+manual"
    assert len(joints.centers) == 2
    assert np.min(np.abs(joints.centers[:, 0] + 0.5)) < 1e-9


def test_predict_joints_none_and_errors():
    sk = polyline_skeleton(straight(5), np.full(5, 0.1))
    joints, same = predict_joints(tiny_shape(), sk, NO_MEDIAL, JointsConfig(method=JointsMethod.none))
    assert len(joints.centers) == 0 and same is sk
    with pytest.raises(ConfigError, match="joints.points"):
        predict_joints(tiny_shape(), sk, NO_MEDIAL, JointsConfig(method=JointsMethod.manual))
    with pytest.raises(ConfigError, match="joints.method"):
        predict_joints(tiny_shape(), sk, NO_MEDIAL, JointsConfig(method="bogus"))  # type: ignore[arg-type]


def test_joints_config_composes_from_yaml():
    from o3dcage.config import compose, to_object

    cfg = to_object(compose(["joints=manual", "joints.points=[[1,2,3]]"]))
    assert cfg.joints.method is JointsMethod.manual
    assert cfg.joints.points == [[1, 2, 3]]
    cfg = to_object(compose(["joints=radius"]))
    assert cfg.joints.method is JointsMethod.radius


def test_model_helper_starts_only_when_asked_and_a_core_is_free(monkeypatch):
    from o3dcage.joints import worker

    monkeypatch.setattr(worker.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.setattr(worker.os, "getloadavg", lambda: (1.6, 1.0, 1.0), raising=False)
    assert worker.busy_cores() is None  # this run alone on two cores
    monkeypatch.setattr(worker.os, "getloadavg", lambda: (1.8, 2.0, 2.0), raising=False)
    assert worker.busy_cores() == "load average 1.80 on 2 cores"
    assert worker.start_model_worker(JointsConfig(method=JointsMethod.pointnet2)) == (
        None, "load average 1.80 on 2 cores")
    assert worker.start_model_worker(JointsConfig(method=JointsMethod.pointnet2, helper=False)) == (None, None)
    assert worker.start_model_worker(JointsConfig(method=JointsMethod.radius, helper=True)) == (None, None)
    monkeypatch.setattr(worker.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert worker.busy_cores() == "1 usable core"


# ----------------------------------------------------------------------------- PointNet++ parts
torch = pytest.importorskip("torch")

from o3dcage.errors import StageError  # noqa: E402
from o3dcage.joints import pointnet2 as pn  # noqa: E402
from o3dcage.joints.metrics import match_joints, sphere_cd_hd, summarize  # noqa: E402


def small_model_config() -> "pn.ModelConfig":
    return pn.ModelConfig(
        points=256, pool=1024, sa_npoint=[64, 16, 4], sa_nsample=[8, 8, 4],
        sa_mlp=[[8, 16], [16, 32], [32, 32]], fp_mlp=[[32], [32]], head_nsample=8, head_mlp=[16, 8],
    )


def test_farthest_point_sample_spreads_points():
    g = torch.Generator().manual_seed(0)
    pts = torch.rand(2, 500, 3, generator=g)
    idx = pn.farthest_point_sample(pts, 20)
    assert idx.shape == (2, 20)
    assert all(len(set(row.tolist())) == 20 for row in idx)
    # every chosen point is at least as far from the earlier ones as the next choice's distance
    chosen = pn.gather(pts, idx)[0]
    d = torch.cdist(chosen, chosen) + torch.eye(20) * 9
    rand = pts[0, :20]
    dr = torch.cdist(rand, rand) + torch.eye(20) * 9
    assert d.min() > dr.min()


def test_ball_query_respects_radius():
    pts = torch.tensor([[[0.0, 0, 0], [0.05, 0, 0], [0.5, 0, 0], [0.08, 0, 0]]])
    idx, valid = pn.ball_query(0.1, 3, pts, pts[:, :1])
    assert idx[0, 0].tolist() == [0, 1, 3]
    assert valid.all()
    idx, valid = pn.ball_query(0.06, 3, pts, pts[:, :1])
    assert idx[0, 0].tolist() == [0, 1, 0] and valid[0, 0].tolist() == [True, True, False]


def test_resample_medial_is_deterministic_and_even():
    rng = np.random.default_rng(0)
    # a dense cluster plus a sparse line: an even subsample keeps the line
    cluster = rng.normal(scale=0.01, size=(3000, 3))
    line = np.column_stack([np.linspace(0.1, 1.0, 300), np.zeros(300), np.zeros(300)])
    c = np.vstack([cluster, line])
    r = np.full(len(c), 0.02)
    a = pn.resample_medial(c, r, 200, 4096, seed=3)
    b = pn.resample_medial(c, r, 200, 4096, seed=3)
    assert a[0].shape == (200, 3) and a[1].shape == (200,)
    np.testing.assert_array_equal(a[0], b[0])
    assert (a[0][:, 0] > 0.09).sum() > 60  # a random subset would keep about 17
    few = pn.resample_medial(c[:50], r[:50], 200, 4096, seed=0)
    assert few[0].shape == (200, 3)
    with pytest.raises(StageError):
        pn.resample_medial(np.zeros((0, 3)), np.zeros(0), 200, 4096, 0)


def test_network_outputs_convex_combinations(tmp_path):
    torch.manual_seed(0)
    net = pn.JointNet(small_model_config()).eval()
    rng = np.random.default_rng(1)
    xyz = rng.uniform(-0.5, 0.5, size=(1, 256, 3)).astype(np.float32)
    rad = rng.uniform(0.01, 0.05, size=(1, 256)).astype(np.float32)
    pts, feats, rot = pn.network_inputs(xyz[0], rad[0], net.cfg)
    assert feats.shape == (256, pn.LOCAL_FEATURES)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    with torch.no_grad():
        out = net(torch.from_numpy(pts)[None], torch.from_numpy(rad), None, torch.from_numpy(feats)[None])
    assert out.centers.shape == (1, 64, 3) and out.logits.shape == (1, 64)
    # a convex combination of neighbours within head_radius of the candidate
    dist = (out.centers - out.seeds).norm(dim=-1)
    assert float(dist.max()) <= net.cfg.head_radius + 1e-5
    assert float(out.radii.min()) >= 0.01 - 1e-6 and float(out.radii.max()) <= 0.05 + 1e-6


def test_canonical_frame_undoes_rotations():
    rng = np.random.default_rng(4)
    # an anisotropic, skewed cloud: a long arm with a blob at one end
    pts = np.vstack([np.column_stack([np.linspace(0, 1, 300), 0.004 * rng.normal(size=300), 0.001 * rng.normal(size=300)]),
                     rng.normal(scale=0.05, size=(100, 3))])
    base = pts @ pn.canonical_rotation(pts)
    from o3dcage.joints.train.training import random_rotations

    for rot in random_rotations(rng, 3):
        moved = pts @ rot.T
        np.testing.assert_allclose(moved @ pn.canonical_rotation(moved), base, atol=1e-9)
    feats = pn.local_features(pts, np.full(len(pts), 0.1), 16)
    np.testing.assert_allclose(pn.local_features(moved, np.full(len(pts), 0.1), 16), feats, atol=1e-5)
    assert feats[:300, 0].mean() > 0.5  # the arm is linear


def test_weights_roundtrip_missing_and_corrupt(tmp_path):
    torch.manual_seed(0)
    net = pn.JointNet(small_model_config()).eval()
    path = pn.save_weights(net, tmp_path / "w.pt", {"threshold": 0.0, "nms_distance": 0.05})
    model = pn.load_weights(path)
    assert model.inference["threshold"] == 0.0
    rng = np.random.default_rng(2)
    centers = rng.uniform(-0.5, 0.5, size=(700, 3))
    radii = rng.uniform(0.01, 0.05, size=700)
    p1 = pn.predict_from_model(model, centers, radii, seed=5)
    p2 = pn.predict_from_model(pn.load_weights(path), centers, radii, seed=5)
    np.testing.assert_array_equal(p1.centers, p2.centers)
    assert len(p1.centers) >= 1  # threshold 0 keeps at least the best candidate
    assert np.all(np.diff(p1.scores) <= 0)  # strongest first
    with pytest.raises(StageError, match="not found: .*nope.pt"):
        pn.load_weights(tmp_path / "nope.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a torch file")
    with pytest.raises(StageError, match="bad.pt"):
        pn.load_weights(bad)


def test_predict_joints_pointnet2_dispatch(tmp_path):
    torch.manual_seed(0)
    net = pn.JointNet(small_model_config()).eval()
    path = pn.save_weights(net, tmp_path / "w.pt", {"threshold": 0.0, "nms_distance": 0.1})
    pts = straight(33, 1.6)
    sk = polyline_skeleton(pts, np.full(33, 0.05))
    rng = np.random.default_rng(0)
    t = rng.uniform(-0.8, 0.8, 600)
    medial = MedialAxis(
        centers=np.column_stack([t, rng.normal(scale=0.003, size=600), np.zeros(600)]),
        radii=np.full(600, 0.05), contacts=np.zeros((600, 2), dtype=np.int32),
    )
    cfg = JointsConfig(method=JointsMethod.pointnet2, weights=str(path))
    joints, new_sk = predict_joints(tiny_shape(), sk, medial, cfg, seed=1)
    assert joints.source == "pointnet2" and len(joints.centers) >= 1
    # every joint is a node of the returned skeleton
    for c in joints.centers:
        assert np.min(np.linalg.norm(new_sk.nodes - c, axis=1)) < 1e-12
    with pytest.raises(StageError, match="missing.pt"):
        predict_joints(tiny_shape(), sk, medial, JointsConfig(method=JointsMethod.pointnet2,
                                                              weights=str(tmp_path / "missing.pt")))


def test_model_worker_gives_the_same_joints_and_falls_back(tmp_path, monkeypatch):
    """The helper process returns exactly the arrays of this process; a helper that
    cannot load its weights or cannot start hands the work back (and says why)."""
    from o3dcage.joints import ModelWorker, raw_joints
    from o3dcage.joints.worker import WorkerFailed

    torch.manual_seed(0)
    net = pn.JointNet(small_model_config()).eval()
    path = pn.save_weights(net, tmp_path / "w.pt", {"threshold": 0.0, "nms_distance": 0.05})
    rng = np.random.default_rng(4)
    centers = rng.uniform(-0.5, 0.5, size=(900, 3))
    radii = rng.uniform(0.01, 0.05, size=900)
    here = pn.predict_from_model(pn.load_weights(path), centers, radii, seed=3)
    with ModelWorker(str(path)) as worker:
        c, r, s = worker.predict(centers, radii, None, None, 3)
    assert worker.failure is None and len(c) >= 1
    np.testing.assert_array_equal(c, here.centers)
    np.testing.assert_array_equal(r, here.radii)
    np.testing.assert_array_equal(s, here.scores)
    # a missing weights file: the helper reports it, raw_joints falls back and raises the usual error
    medial = MedialAxis(centers=centers, radii=radii, contacts=np.zeros((900, 2), dtype=np.int32))
    cfg = JointsConfig(method=JointsMethod.pointnet2, weights=str(tmp_path / "missing.pt"))
    worker = ModelWorker(cfg.weights)
    with pytest.raises(StageError, match="missing.pt"):
        raw_joints(tiny_shape(), polyline_skeleton(straight(5, 1.0), np.full(5, 0.05)), medial, cfg, 0, worker)
    assert "missing.pt" in worker.failure
    # a helper that cannot start: predict raises WorkerFailed, raw_joints predicts here
    monkeypatch.setattr("sys.executable", str(tmp_path / "no-python"))
    worker = ModelWorker(str(path))
    assert "did not start" in worker.failure
    with pytest.raises(WorkerFailed):
        worker.predict(centers, radii, None, None, 3)
    cfg = JointsConfig(method=JointsMethod.pointnet2, weights=str(path))
    got, _, source = raw_joints(tiny_shape(), polyline_skeleton(straight(5, 1.0), np.full(5, 0.05)), medial, cfg, 3,
                                ModelWorker(str(path)))
    np.testing.assert_array_equal(got, here.centers)
    assert source == "pointnet2"


def test_nms_merges_groups():
    c = np.array([[0, 0, 0], [0.02, 0, 0], [1, 0, 0], [1.01, 0, 0]], float)
    r = np.array([0.1, 0.2, 0.3, 0.3])
    s = np.array([0.9, 0.9, 0.6, 0.1])
    jc, jr, js = pn.nms(c, r, s, 0.5, 0.05)
    np.testing.assert_allclose(jc, [[0.01, 0, 0], [1, 0, 0]])
    np.testing.assert_allclose(jr, [0.15, 0.3])


def test_match_and_sphere_metrics():
    truth = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    pred = np.array([[0.01, 0, 0], [1.2, 0, 0], [0, 1.03, 0], [0.02, 0, 0]])
    m = match_joints(pred, truth, 0.05)
    assert (m.tp, m.predicted, m.truth) == (2, 4, 3)
    s = summarize([m])
    assert s["precision"] == 0.5 and s["recall"] == pytest.approx(2 / 3)
    assert s["loc_error"] == pytest.approx(0.02)
    cd, hd = sphere_cd_hd(truth, np.full(3, 0.1), truth, np.full(3, 0.1))
    assert cd < 1e-9 and hd < 1e-9
    cd, hd = sphere_cd_hd(truth + [0.05, 0, 0], np.full(3, 0.1), truth, np.full(3, 0.1))
    assert 0.0 < cd <= 0.05 + 1e-9 and hd == pytest.approx(0.05, abs=0.01)


# ----------------------------------------------------------------------------- shipped weights
@pytest.mark.skipif(not pn.DEFAULT_WEIGHTS.is_file(), reason="shipped weights not trained yet")
def test_shipped_weights_find_joints_of_synthetic_shapes():
    """The shipped model on two held-out procedural shapes: most joints found within 0.05."""
    import json

    from data_synth.dataset import unit_shape
    from data_synth.families import make_shape

    from o3dcage.config import MedialConfig, SamplingConfig
    from o3dcage.medial.shrinking_ball import compute_medial_axis
    from o3dcage.mesh.sampling import sample_surface

    card = json.loads(pn.DEFAULT_WEIGHTS.with_suffix(".json").read_text())
    assert card["sha256"] == pn.sha256(pn.DEFAULT_WEIGHTS)
    assert pn.DEFAULT_WEIGHTS.stat().st_size <= 10 * 1024 * 1024
    model = pn.load_weights(None)
    counts = []
    for family, seed in (("humanoid", 2_000_001), ("quadruped", 2_000_002)):
        synth = make_shape(family, seed)
        shape = unit_shape(synth, synth.normalization())
        samples = sample_surface(shape, SamplingConfig(points=10000, oversample=2), seed)
        medial = compute_medial_axis(shape, samples, MedialConfig())
        pred = pn.predict_from_model(model, medial.centers, medial.radii, seed=0)
        truth = synth.normalization().to_unit(synth.joints)
        counts.append(match_joints(pred.centers, truth, 0.05))
        # predicted joints lie inside the shape's bounding sphere and have positive radii
        assert np.all(np.linalg.norm(pred.centers, axis=1) < 1.0) and np.all(pred.radii > 0)
    assert summarize(counts)["f1"] >= 0.5
