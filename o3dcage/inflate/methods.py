"""The inflation methods by name, and the two that build their cage in one step.

**hull** — the last resort: one coarse convex hull of all mesh points (facets
merged within ``cfg.hull.angle``), pushed out by Δd.

**mesh** — a mesh with at most ``cfg.mesh.max_faces`` faces (already as
coarse as a cage) is offset by Δd along its vertex normals.

The others are :func:`o3dcage.inflate.eq5.build_eq5` and
:mod:`o3dcage.inflate.pieces` (parts, split).
"""
from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

import numpy as np

from o3dcage.config import InflateConfig, InflateMethod
from o3dcage.errors import StageError
from o3dcage.inflate.built import Builder, BuiltCage, HullFacts, InflationInputs, MeshFacts
from o3dcage.inflate.clean import tidy_cage
from o3dcage.inflate.eq5 import build_eq5
from o3dcage.inflate.parts import Piece, inflate_piece, support_planes, unite_pieces
from o3dcage.inflate.pieces import build_parts, build_split
from o3dcage.records import Cage


def build_hull(inputs: InflationInputs, cfg: InflateConfig) -> BuiltCage:
    """One convex piece around all mesh points (a coarse hull: hull facets merged
    within ``cfg.hull.angle``), pushed out by Δd."""
    planes = support_planes(inputs.points, cfg.hull.angle)
    if planes is None:
        raise StageError("inflate", "the mesh points span no volume")
    piece = Piece(-1, planes.normals, planes.offsets, planes.offsets.copy(), planes.center)
    inflate_piece(piece, inputs.points, inputs.delta, inward=False)
    welded = unite_pieces([piece], 0.0)
    cage = tidy_cage(Cage.unlabelled(welded.vertices, welded.faces), cfg.clean.tidy_tolerance * inputs.diag)
    return BuiltCage(cage, 0, HullFacts(planes=int(len(planes.normals))))


def build_mesh(inputs: InflationInputs, cfg: InflateConfig) -> BuiltCage:
    """The mesh itself, every vertex pushed out by Δd along its (area-weighted)
    normal — each incident face plane moves out by Δd × the cosine between
    the normals; for meshes of at most ``cfg.mesh.max_faces`` faces (an
    already coarse mesh is its own tightest cage).  Whether it encloses
    without crossing itself (thin features, sharp creases) is left to the
    verification, before any decimation."""
    mv, mf = inputs.probe.vertices, inputs.probe.faces
    if len(mf) > cfg.mesh.max_faces:
        raise StageError("inflate", f"the mesh has {len(mf)} faces (mesh method: at most {cfg.mesh.max_faces})")
    from o3dcage.geometry.normals import vertex_normals

    v = mv + max(inputs.delta, cfg.min_clearance * inputs.diag) * vertex_normals(mv, mf)
    vlab = inputs.labels[: len(mv)]
    return BuiltCage(Cage(vertices=v, faces=mf, face_part=vlab[mf[:, 0]].astype(np.int32)), 0, MeshFacts())


#: the builder of every method (:class:`o3dcage.config.InflateMethod`)
BUILDERS: Mapping[InflateMethod, Builder] = MappingProxyType({
    InflateMethod.eq5: build_eq5,
    InflateMethod.split: build_split,
    InflateMethod.parts: build_parts,
    InflateMethod.hull: build_hull,
    InflateMethod.mesh: build_mesh,
})
