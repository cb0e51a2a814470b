"""The closed mesh of one part: a loft, a star / cone junction or pyramids, else its convex hull."""
from __future__ import annotations

from o3dcage.coarse.caps import pyramids
from o3dcage.coarse.junctions import cone_junction, star_junction
from o3dcage.coarse.parts import Mesh, Part
from o3dcage.coarse.solids import hull_mesh, valid
from o3dcage.coarse.tubes import loft
from o3dcage.records import Section


def part_mesh(part: Part, sections: tuple[Section, ...], convex: bool = False, cone: bool = False) -> Mesh | None:
    """Closed mesh of a part (None when degenerate); border quads are faces unless ``convex``
    (or in a cone junction, whose union may split them).

    ``convex`` forces the convex hull of the part's points (the paper's construction);
    ``cone``: a junction whose star fails is a cone junction
    (:func:`o3dcage.coarse.junctions.cone_junction`) where one can be built (the caller
    asks for it where :func:`o3dcage.coarse.junctions.swallows`).
    """
    mesh = None
    if convex:
        pass
    elif part.kind == "tube" and not part.apexes:
        mesh = loft(part, sections)
    elif part.kind == "junction" and not part.apexes:
        mesh = star_junction(part, sections)
        if mesh is not None and valid(mesh):
            return mesh
        mesh = cone_junction(part, sections) if cone else None
    elif part.apexes:
        mesh = pyramids(part, sections)
    if mesh is None or not valid(mesh):
        mesh = hull_mesh(part.points)
    return mesh
