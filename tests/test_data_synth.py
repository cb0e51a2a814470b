"""Tests of the procedural shape generator (data_synth)."""
from __future__ import annotations

import hashlib

import numpy as np
import pytest

from data_synth.character import tpose_character
from data_synth.labels import check_shape, is_valid, winding_numbers
from o3dcage.manifold_ops import status_name, to_manifold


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
