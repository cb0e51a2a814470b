"""The coarse cage: tubes, junctions and caps glued into one closed mesh (paper Sec. 3.5).

Parts (each a small closed triangle mesh whose border quads are faces) are
planned from the sections (:mod:`o3dcage.coarse.part_plan`) and meshed
(:mod:`o3dcage.coarse.part_mesh`):

- **tube** (:mod:`o3dcage.coarse.tubes`): between two consecutive sections along
  a skeleton branch, the two quads lofted; a leaf branch left with one section
  has one tapered tube to the tip apex, which is also its cap;
- **junction** (:mod:`o3dcage.coarse.junctions`): at a branch node, or a cluster
  of branch nodes joined by branches too short to carry a tube, spanned by the
  extremal quad of every incident branch — star-shaped around the node, else the
  convex hull, or a union of cones where that hull would swallow another section;
- **cap** (:mod:`o3dcage.coarse.caps`): at a leaf, the leaf quad itself (flat), a
  tip pyramid to the mesh's tip apex, or a pyramid of ``cap_height``.

The part meshes are glued at their shared quads (:mod:`o3dcage.coarse.glue`),
united, merged and stripped of the union's own vertices
(:mod:`o3dcage.coarse.union`).  Should the union not be a closed manifold free
of crossing triangles, the cage is built again: without cone junctions (when
some junction would take one; a cone cage whose union crosses itself is not
handed to the collapses that may rescue other unions), from the paper's plain
convex hulls, and from the first solids each scaled by a hair (1e-6, then 1e-5
relative) to break exact coincidences between non-neighbouring parts.  A
branch none of whose tubes owns a cage face is exposed by clipping the
junctions next to it (:mod:`o3dcage.coarse.buried`).  Every cage face and every
mesh vertex is labelled with its part (:mod:`o3dcage.coarse.labels`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.coarse.buried import buried_tubes, expose_buried_tubes
from o3dcage.coarse.junctions import swallows
from o3dcage.coarse.labels import face_parts, vertex_parts
from o3dcage.coarse.part_mesh import part_mesh
from o3dcage.coarse.part_plan import plan_parts
from o3dcage.coarse.parts import Mesh, Part
from o3dcage.coarse.union import assemble
from o3dcage.config import CageConfig
from o3dcage.errors import ConfigError, StageError
from o3dcage.records import Cage, CoarseCage, Section, Shape, Skeleton

__all__ = ["Part", "build_coarse_cage", "plan_parts"]


@dataclass(frozen=True, slots=True)
class _Attempt:
    """One way to mesh and unite the parts.

    convex: every part is the convex hull of its points (the paper's construction);
    jitter: every solid scaled about its centroid by ``1 + jitter (1 + k mod 5)``;
    cones: junctions whose hull would swallow a section are cone junctions.
    """

    convex: bool = False
    jitter: float = 0.0
    cones: bool = False


#: lofts and star junctions, then the paper's convex hulls, then the first again with every
#: solid scaled by a hair to break exact coincidences the boolean cannot resolve (touching
#: coplanar faces of non-neighbouring parts); cone junctions first when some junction takes one
_ATTEMPTS = (_Attempt(), _Attempt(convex=True), _Attempt(jitter=1e-6), _Attempt(jitter=1e-5))
_CONE_ATTEMPT = _Attempt(cones=True)


@dataclass(frozen=True, eq=False, slots=True)
class _Assembled:
    """The first valid union: the attempt that made it, the part meshes, vertices
    (n, 3) float64 and faces (m, 3) int."""

    attempt: _Attempt
    meshes: list[Mesh | None]
    vertices: np.ndarray
    faces: np.ndarray


def build_coarse_cage(
    shape: Shape,
    skeleton: Skeleton,
    sections: tuple[Section, ...],
    cfg: CageConfig | None = None,
    *,
    cap_height: float | None = None,
    merge_tolerance: float | None = None,
) -> CoarseCage:
    """Glue tubes, junctions and caps into one closed coarse cage (unit space).

    shape: the mesh (for the part labels of its vertices); skeleton: the
    skeleton the sections were cut on; sections: from ``cut_sections`` (and
    ``symmetrize``); cfg: ``cap_height`` and ``merge_tolerance`` (module
    docstring; the :class:`CageConfig` defaults when None), each overridden by
    the keyword of the same name when given.  Returns :class:`CoarseCage` with
    ``cage.face_part``, ``vertex_part`` (n,) and ``part_kind``.  Raises
    :class:`StageError` when no part can be built or the union is not a
    closed manifold, :class:`ConfigError` for a negative option.
    """
    cfg = cfg if cfg is not None else CageConfig()
    cap_height = float(cfg.cap_height if cap_height is None else cap_height)
    merge_tolerance = float(cfg.merge_tolerance if merge_tolerance is None else merge_tolerance)
    if cap_height < 0 or merge_tolerance < 0:
        raise ConfigError(
            f"cage.cap_height and cage.merge_tolerance must be >= 0, got {cap_height} and {merge_tolerance}"
        )
    if not sections:
        raise StageError("coarse", "no sections: nothing to build a coarse cage from")
    parts = plan_parts(skeleton, sections, cap_height=cap_height, shape=shape)
    if not parts:
        raise StageError("coarse", f"the {len(sections)} sections form no tube, junction or cap", sections=len(sections))
    swallowing = {k for k, p in enumerate(parts) if p.kind == "junction" and not p.apexes and swallows(p, sections)}
    built = _first_valid_union(parts, sections, merge_tolerance, swallowing)
    jitter = built.attempt.jitter
    vertices, faces = built.vertices, built.faces
    labels = face_parts(parts, built.meshes, sections, vertices, faces, jitter)
    buried = buried_tubes(parts, labels.face_part)
    if buried:
        # a cone junction is clipped only where that no longer swallows a section
        cone_junctions = swallowing if built.attempt.cones else set()
        exposed = expose_buried_tubes(parts, built.meshes, sections, merge_tolerance, jitter, buried, cone_junctions)
        if exposed is not None:
            vertices, faces, labels = exposed.vertices, exposed.faces, exposed.labels
    alive = set(np.unique(labels.face_part).tolist())
    vertex_part = vertex_parts(shape, sections, parts, labels.surfaces, alive)
    cage = Cage(vertices=vertices, faces=faces, face_part=labels.face_part.astype(np.int32))
    return CoarseCage(cage=cage, vertex_part=vertex_part.astype(np.int32), part_kind=tuple(p.kind for p in parts))


def _first_valid_union(
    parts: list[Part], sections: tuple[Section, ...], merge_tolerance: float, swallowing: set[int]
) -> _Assembled:
    """The union of the first attempt that gives a closed manifold free of crossings.

    swallowing: the junctions whose hull would swallow a section (cone junctions
    in the cone attempt, tried first when there is any).  Raises StageError when
    every part is flat or no attempt gives a valid union."""
    attempts = ((_CONE_ATTEMPT,) if swallowing else ()) + _ATTEMPTS
    for attempt in attempts:
        meshes = [
            None if p.flat else part_mesh(p, sections, convex=attempt.convex, cone=attempt.cones and k in swallowing)
            for k, p in enumerate(parts)
        ]
        if all(m is None for m in meshes):
            raise StageError("coarse", "every part is degenerate (flat)", parts=len(parts))
        # a cone cage whose union crosses itself fails at once: the collapses that may rescue
        # such a union are costly on large unions, and the cage without cones comes next
        result = assemble(parts, meshes, sections, merge_tolerance, attempt.jitter, rescue=not attempt.cones)
        if result is not None:
            return _Assembled(attempt, meshes, *result)
    raise StageError(
        "coarse",
        f"the union of {len(parts)} tubes, junctions and caps is not a closed manifold free of crossings",
        parts=len(parts),
    )
