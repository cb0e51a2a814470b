"""Caps: the parts that close a branch at a leaf, and pyramids over a quad.

With ``cap_height = 0`` (default) the leaf quad itself closes the last tube — a
flat cap whose faces are that quad; the leaf quad lies at the leaf node, about
one radius inside the tip, so the cap is built inside the shape and the
inflation pushes it out.  With ``cap_height > 0`` a pyramid whose apex is
``cap_height ×`` the quad's smaller half-size beyond the quad centre (depends on
the quad alone, so symmetric sections give symmetric caps).  A section with no
branch (isolated skeleton node), or a junction reduced to one quad, is closed by
pyramids.  A leaf branch whose leaf section the face budget of
:mod:`o3dcage.sections.cut` gave up ends at a joint (or bend) quad short of the
leaf: a *tip pyramid* closes it, its apex on the quad's axis one smaller
half-size of the quad inside the surface
(:func:`o3dcage.sections.tip_apex.tip_apex`; from the mesh, not the skeleton, so
mirror-image sections of a symmetric mesh get mirror-image apexes; a flat cap
when that apex would hardly clear the quad).  A leaf branch left with one
section has one *tapered* tube: the pyramid from that quad to the tip apex
(without a shape, with ``cap_height > 0``, or when the mesh gives no tip apex,
the pyramid apex of a cap), which is also its cap.
"""
from __future__ import annotations

import numpy as np

from o3dcage.coarse.parts import Mesh, Part
from o3dcage.coarse.solids import quad_faces
from o3dcage.records import Section


def pyramid_apex(section: Section, side: int, cap_height: float) -> np.ndarray:
    """(3,) pyramid apex over the quad of ``section`` on side ``side`` of its plane."""
    q = np.asarray(section.quad)
    return q.mean(axis=0) + side * cap_height * max(section.half_size, 1e-4) * np.asarray(section.normal)


def pyramids(part: Part, sections: tuple[Section, ...]) -> Mesh:
    """A quad closed by one pyramid per listed side."""
    i = part.apexes[0][0][0]
    q = np.asarray(sections[i].quad)
    v = [q]
    faces = []
    sides = [s for (_, s), _ in part.apexes]
    for k, ((_, side), apex) in enumerate(part.apexes):
        a = 4 + k
        v.append(apex[None])
        ring = [0, 1, 2, 3] if side > 0 else [0, 3, 2, 1]  # counter-clockwise about the outward side
        faces.append(np.array([[ring[m], ring[(m + 1) % 4], a] for m in range(4)]))
    if len(sides) == 1:
        faces.append(quad_faces(sections[i], -sides[0], 0))
    return np.concatenate(v), np.concatenate(faces)
