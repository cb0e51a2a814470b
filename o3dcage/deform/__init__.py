"""Cage-based deformation: mean value and Green coordinates, bindings, bends.

``bind(cage_vertices, cage_faces, points, method)`` computes a
:class:`Binding` once; ``binding.deform(new_cage_vertices)`` is then a
matrix product. :mod:`o3dcage.deform.bend` picks the cage vertices a joint's
bend moves and measures how rigidly the bound mesh follows.
"""
from o3dcage.deform.bend import Bend, BendMeasures, bend_axis, distal_cage_vertices, measure_bend, rotation_matrix
from o3dcage.deform.binding import METHODS, Binding, bind, load
from o3dcage.deform.cage_check import cage_hash, check_cage
from o3dcage.deform.green import face_stretch, green_weights, unit_normals
from o3dcage.deform.mvc import mvc_weights
from o3dcage.deform.rigid import RigidFit, rigid_fit, rotation_angle_deg

__all__ = [
    "Bend", "BendMeasures", "Binding", "METHODS", "RigidFit", "bend_axis", "bind", "cage_hash", "check_cage",
    "distal_cage_vertices", "face_stretch", "green_weights", "load", "measure_bend", "mvc_weights", "rigid_fit",
    "rotation_angle_deg", "rotation_matrix", "unit_normals",
]
