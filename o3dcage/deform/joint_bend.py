"""Bend a cage at a joint of its skeleton and measure the bound mesh, without ground truth.

:func:`bend_at_joint` applies the one rule of :mod:`o3dcage.deform.bend` to a
:class:`~o3dcage.deform.joint_branch.JointBranch`. :func:`mesh_sides` applies
the same rule to the mesh itself to tell its distal part from the rest;
:func:`measure_joint_bend` then gives the measures of
:func:`~o3dcage.deform.bend.measure_bend` plus the median change of the edge
lengths of the distal part.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.deform.bend import Bend, BendMeasures, bend_axis, distal_cage_vertices, measure_bend
from o3dcage.deform.joint_branch import JointBranch
from o3dcage.mesh.topology import undirected_edges

#: mesh vertices within this multiple of the joint radius of the joint's plane are the blend zone
BLEND_RADII = 2.0


def bend_at_joint(cage_vertices: np.ndarray, cage_faces: np.ndarray, branch: JointBranch, angle_deg: float,
                  hint: np.ndarray | None = None) -> Bend:
    """The bend of ``branch``'s joint by ``angle_deg`` about the axis from ``branch.axis_hint(hint)``
    (3,), moving the cage vertices (c, 3) / (f, 3) that the one distal rule picks."""
    axis = bend_axis(branch.bone, branch.axis_hint(hint))
    distal = distal_cage_vertices(cage_vertices, cage_faces, branch.center, branch.bone, branch.distal_nodes,
                                  branch.other_nodes)
    return Bend(joint_center=branch.center, axis=axis, distal=distal, angle_deg=float(angle_deg))


@dataclass(frozen=True, eq=False, slots=True)
class MeshSides:
    """Mesh vertices on either side of a joint, the blend zone left out.

    distal: (n,) bool, the distal part beyond the blend zone; proximal: (n,) bool,
    the vertices before the joint's plane that the distal rule does not pick.
    """

    distal: np.ndarray
    proximal: np.ndarray


def mesh_sides(vertices: np.ndarray, faces: np.ndarray, branch: JointBranch) -> MeshSides:
    """The distal rule on the mesh (n, 3) / (m, 3): its distal part beyond ``BLEND_RADII`` joint
    radii from the joint's plane, and the proximal vertices before the plane."""
    v = np.asarray(vertices, dtype=np.float64)
    rule = distal_cage_vertices(v, faces, branch.center, branch.bone, branch.distal_nodes, branch.other_nodes)
    height = (v - branch.center) @ branch.bone
    return MeshSides(distal=rule & (height > BLEND_RADII * branch.radius), proximal=~rule & (height <= 0.0))


def edge_length_change(rest: np.ndarray, deformed: np.ndarray, faces: np.ndarray, mask: np.ndarray) -> float:
    """Median of |l' / l - 1| over the mesh edges with both ends in ``mask`` (n,) bool (nan: none);
    rest, deformed: (n, 3) float64; faces: (m, 3)."""
    edges, _, _ = undirected_edges(faces)
    edges = edges[mask[edges[:, 0]] & mask[edges[:, 1]]]
    if not len(edges):
        return float("nan")
    before = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
    after = np.linalg.norm(deformed[edges[:, 0]] - deformed[edges[:, 1]], axis=1)
    return float(np.median(np.abs(after / before - 1.0)))


@dataclass(frozen=True, eq=False, slots=True)
class JointBendReport:
    """How a mesh followed a bend at a joint: ``measures`` (rigidity, leak, angle error of the
    distal part) and ``edge_change``, the median relative change of the distal part's edge lengths."""

    measures: BendMeasures
    edge_change: float

    def to_dict(self) -> dict[str, float | int]:
        m = self.measures
        return {"rigidity": m.rigidity, "leak": m.leak, "fitted_angle_deg": m.fitted_angle_deg,
                "angle_error_deg": m.angle_error_deg, "distal_vertices": m.distal, "proximal_vertices": m.proximal,
                "distal_median_edge_change": self.edge_change}


def measure_joint_bend(rest: np.ndarray, deformed: np.ndarray, faces: np.ndarray, branch: JointBranch,
                       angle_deg: float) -> JointBendReport:
    """The measures of a mesh (n, 3) -> (n, 3), faces (m, 3), bent at ``branch``'s joint by ``angle_deg``."""
    sides = mesh_sides(rest, faces, branch)
    measures = measure_bend(rest, deformed, sides.distal, sides.proximal, branch.center, branch.radius, angle_deg)
    return JointBendReport(measures=measures, edge_change=edge_length_change(rest, deformed, faces, sides.distal))
