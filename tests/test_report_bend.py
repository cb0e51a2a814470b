"""Bend sliders of report.html: which joints, the poses behind them, and the plotly frames and sliders."""
from __future__ import annotations

import base64

import numpy as np
import pytest

from o3dcage.config import SectionsConfig
from o3dcage.coarse.build import build_coarse_cage
from o3dcage.deform.bend import rotation_matrix
from o3dcage.deform.rigid import rigid_fit
from o3dcage.errors import ConfigError
from o3dcage.geometry.normals import face_areas
from o3dcage.records import Cage, CageResult, Joints, Normalization, Shape
from o3dcage.report.bend_frames import REST_FRAME, build_bend_view, frame_name
from o3dcage.report.bend_poses import (BEND_ANGLES, MIN_BEND_FACES, POSE_BYTES, BendOptions, bend_mesh_faces,
                                      bend_poses, bendable_joints)
from o3dcage.report.html import report_html
from o3dcage.report.polylines import edge_strips, strips_xyz
from o3dcage.report.render import unique_edges
from o3dcage.sections.cut import cut_sections
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays
from o3dcage.testing.synth_cases import l_case
from o3dcage.verify.checks import verify_arrays


@pytest.fixture(scope="module")
def l_run() -> CageResult:
    """An L (arms along +y and +x) in its coarse cage, with a joint at the corner and one halfway along the x arm
    (unit space is the input space here)."""
    shape, skeleton, joints = l_case()
    coarse = build_coarse_cage(shape, skeleton, cut_sections(shape, skeleton, joints, SectionsConfig()))
    cv, cf = np.asarray(coarse.cage.vertices), np.asarray(coarse.cage.faces)
    halfway = int(np.argmin(np.linalg.norm(skeleton.nodes - [0.18, -0.55, 0.0], axis=1)))
    two = Joints(centers=np.stack([joints.centers[0], skeleton.nodes[halfway]]),
                 radii=np.r_[joints.radii, joints.radii], source="manual")
    flat = Shape(vertices=shape.vertices, faces=shape.faces, normalization=Normalization.identity(), name="L")
    return CageResult(cage=Cage.unlabelled(cv, cf), verification=verify_arrays(flat.vertices, flat.faces, cv, cf),
                      shape=flat, method="mat", skeleton=skeleton, joints=two, timings={"total": 1.0})


def _decoded(spec: dict) -> np.ndarray:
    assert spec["dtype"] == "f4"
    return np.frombuffer(base64.b64decode(spec["bdata"]), dtype=np.float32)


def _frame_points(trace: dict) -> np.ndarray:
    return np.stack([_decoded(trace["x"]), _decoded(trace["y"]), _decoded(trace["z"])], axis=1)


def test_edge_strips_walk_every_edge_once():
    for v, f in (box_arrays((1.0, 2.0, 3.0)), sphere_arrays(1.0, 12)):
        edges = unique_edges(f)
        strips = edge_strips(edges)
        pieces = np.split(strips, np.flatnonzero(strips < 0) + 1)[:-1]
        walked = [tuple(sorted(pair)) for piece in pieces for pair in zip(piece[:-2], piece[1:-1])]
        assert sorted(walked) == sorted(map(tuple, edges.tolist()))  # each edge exactly once
        assert len(strips) < 1.4 * len(edges)  # a wireframe line through about one point per edge, not three
        xyz = strips_xyz(v, strips)
        assert np.isnan(xyz[strips < 0]).all() and np.array_equal(xyz[strips >= 0], v[strips[strips >= 0]])


def test_bend_options_are_checked():
    for bad in ({"joints": 0}, {"joints": 13}, {"method": "harmonic"}, {"angles": (-10, 10)}, {"angles": (10, 0)},
                {"angles": (0,)}):
        with pytest.raises(ConfigError):
            BendOptions(**bad)
    assert BendOptions().angles == tuple(range(-60, 61, 10)) and len(BEND_ANGLES) == 13


def test_the_largest_limb_comes_first(l_run):
    v, f = l_run.shape.vertices, l_run.shape.faces
    joints = bendable_joints(l_run, v, f, most=12)
    assert [j.index for j in joints] == [0, 1]  # the whole arm beyond the corner, then its outer half
    total = float(face_areas(v, f).sum())
    assert 0.38 < joints[0].distal_area / total < 0.52  # one arm of two, less the faces across the joint's plane
    assert 0.35 < joints[1].distal_area / joints[0].distal_area < 0.55  # about half of it
    assert [j.index for j in bendable_joints(l_run, v, f, most=1)] == [0]

def test_the_frames_mesh_fits_the_budget():
    faces = [bend_mesh_faces(300, n, 13, most=40_000) for n in (1, 6, 12)]
    assert faces[0] == 40_000 and faces[0] > faces[1] > faces[2] > MIN_BEND_FACES
    for n, kept in zip((6, 12), faces[1:]):
        frames = 12 * n + 1
        assert 0.95 * POSE_BYTES < frames * (kept / 2 + 300) * 3 * 4 <= POSE_BYTES  # float32 x, y, z per point
    assert bend_mesh_faces(10**6, 12, 13, most=40_000) == MIN_BEND_FACES  # a huge cage: the floor


def test_poses_turn_the_cage_beyond_the_joint_and_the_mesh_follows(l_run):
    v, f = l_run.shape.vertices, l_run.shape.faces
    poses = bend_poses(l_run, v, bendable_joints(l_run, v, f, most=12), BendOptions())
    assert len(poses.poses) == 2 * 12 and {p.angle for p in poses.poses} == set(BEND_ANGLES) - {0}
    cage = l_run.cage.vertices
    diagonal = np.linalg.norm(np.ptp(v, axis=0))
    for pose in poses.poses:
        joint = poses.joints[pose.joint]
        turn = rotation_matrix(joint.bend.axis, pose.angle)
        moved = joint.bend.distal
        expected = np.where(moved[:, None], (cage - joint.branch.center) @ turn.T + joint.branch.center, cage)
        assert pose.cage.dtype == np.float32 and np.allclose(pose.cage, expected, atol=1e-5)
        assert pose.mesh.shape == v.shape and pose.mesh.dtype == np.float32
        if joint.index == 0:  # the arm beyond the corner turns with the cage, the other arm stays
            height = (v - joint.branch.center) @ joint.branch.bone
            far, near = height > 1.5 * joint.branch.radius, height < -0.5 * joint.branch.radius
            fit = rigid_fit(v[far], pose.mesh[far].astype(np.float64))
            assert fit.angle_deg == pytest.approx(abs(pose.angle), abs=4.0) and fit.rms < 0.03 * diagonal
            assert np.linalg.norm(pose.mesh[near] - v[near], axis=1).max() < 0.04 * diagonal


def test_frames_restyle_the_moving_traces_and_reset_the_other_sliders(l_run):
    bent = build_bend_view(l_run, BendOptions())
    view, poses = bent.view, bent.poses
    frames = {frame["name"]: frame for frame in view.frames}
    assert len(frames) == len(view.frames) == 2 * 12 + 1
    moving = [view.moving.mesh, view.moving.cage_shell, view.moving.cage_edges]
    assert all(frame["traces"] == moving for frame in view.frames)
    rest = frames[REST_FRAME]
    assert np.allclose(_frame_points(rest["data"][0]), view.mesh.vertices, atol=1e-5)
    assert [s["active"] for s in rest["layout"]["sliders"]] == [6, 6]
    strips = edge_strips(unique_edges(l_run.cage.faces))
    for pose in poses.poses:
        frame = frames[frame_name(poses.joints[pose.joint].index, pose.angle)]
        mesh, shell, edges = (_frame_points(trace) for trace in frame["data"])
        assert np.array_equal(mesh, pose.mesh) and np.array_equal(shell, pose.cage)
        assert np.array_equal(edges, strips_xyz(pose.cage, strips).astype(np.float32), equal_nan=True)
        assert [s.get("active") for s in frame["layout"]["sliders"]] == [None if k == pose.joint else 6
                                                                         for k in range(len(poses.joints))]
    sliders = view.figure.layout.sliders
    assert len(sliders) == 2
    for slider, joint in zip(sliders, poses.joints):
        assert [step.label for step in slider.steps] == ["-60°", "-50°", "-40°", "-30°", "-20°", "-10°", "0°",
                                                         "+10°", "+20°", "+30°", "+40°", "+50°", "+60°"]
        assert all(step.method == "animate" and step.args[0][0] in frames for step in slider.steps)
        assert list(slider.steps[6].args[0]) == [REST_FRAME] and slider.active == 6
        assert f"joint {joint.index}" in slider.currentvalue.prefix


def test_report_page_has_bend_sliders_or_says_why_not(l_run):
    page = report_html({"input": {"name": "L"}, "status": "ok"}, l_run, BendOptions(joints=2))
    assert 'id="bend-note"' in page and f'"name":"{frame_name(0, 60)}"' in page
    assert "bend sliders failed" not in page and "3D view failed" not in page
    assert page.count('"frame":{"duration":0,"redraw":true}') == 2 * 13
    plain = CageResult(cage=l_run.cage, verification=l_run.verification, shape=l_run.shape, method="hull")
    page = report_html({"input": {"name": "L"}, "status": "ok"}, plain, BendOptions())
    assert "bend sliders failed: InvalidMeshError: method hull found no skeleton joints" in page
    assert 'id="view3d"' in page and f'"name":"{frame_name(0, 60)}"' not in page  # the view stays, without frames


def test_the_config_sets_the_sliders():
    from o3dcage.apps.cli import bend_options
    from o3dcage.config import compose, to_object

    default = to_object(compose([]))
    assert default.output.bend is False and bend_options(default) == BendOptions()
    config = to_object(compose(["output.bend=true", "output.bend_joints=6", "deform=green"]))
    assert config.output.bend and bend_options(config) == BendOptions(joints=6, method="green")
    with pytest.raises(ConfigError, match="output.bend_joints"):
        to_object(compose(["output.bend_joints=13"]))
