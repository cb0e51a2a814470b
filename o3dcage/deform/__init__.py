"""Cage-based deformation: mean value and Green coordinates, bindings, bends.

``bind(cage_vertices, cage_faces, points, method)`` computes a
:class:`Binding` once; ``binding.deform(new_cage_vertices)`` is then a
matrix product. :mod:`o3dcage.deform.bend` picks the cage vertices a joint's
bend moves and measures how rigidly the bound mesh follows;
:mod:`o3dcage.deform.joint_branch` reads the distal side, bone and axis of a
joint off a skeleton, :mod:`o3dcage.deform.joint_bend` bends a cage there, and
:mod:`o3dcage.deform.bend_test` runs the bend test over ground-truth joints.
"""
from o3dcage.deform.bend import Bend, BendMeasures, bend_axis, distal_cage_vertices, measure_bend, rotation_matrix
from o3dcage.deform.binding import METHODS, Binding, bind, load
from o3dcage.deform.cage_check import cage_hash, check_cage
from o3dcage.deform.green import face_stretch, green_weights, unit_normals
from o3dcage.deform.joint_bend import JointBendReport, bend_at_joint, measure_joint_bend
from o3dcage.deform.joint_branch import JointBranch, joint_branch
from o3dcage.deform.mvc import mvc_weights
from o3dcage.deform.rigid import RigidFit, rigid_fit, rotation_angle_deg

__all__ = [
    "Bend", "BendMeasures", "Binding", "JointBendReport", "JointBranch", "METHODS", "RigidFit", "bend_at_joint",
    "bend_axis", "bind", "cage_hash", "check_cage", "distal_cage_vertices", "face_stretch", "green_weights",
    "joint_branch", "load", "measure_bend", "measure_joint_bend", "mvc_weights", "rigid_fit", "rotation_angle_deg",
    "rotation_matrix", "unit_normals",
]
