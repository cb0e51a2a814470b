"""Junctions: at a branch node, or a cluster of branch nodes joined by branches too
short to carry a tube, spanned by the extremal quad of every incident branch.

The paper's convex hull of those quads often swallows them (sibling quads side
by side, like fingers on a palm, make one big hull face), so the junction is
built as a *star-shaped* polyhedron around the junction node
(:func:`star_junction`): the connectivity is the convex hull of the corner
directions seen from the node, the positions are the corners themselves.  Every
quad is then a face, and the surface follows the gaps between the branches.
Where the node does not see every triangle from inside, the convex hull is used
— unless that hull holds a corner of another section (:func:`swallows`: it
would swallow a neighbouring tube or junction): then the junction is the union
of one convex *cone* per quad (:func:`cone_junction`), the hull of the quad and
a small core about the node (the corners pulled to a quarter, else a tenth, of
their distance to it; the core must lie on the junction side of every quad
plane), and the convex hull only when no core fits.

A junction whose hull buries a tube next to it can be *clipped*
(:func:`clipped_junction`): its hull cut back to its own side of its quad
planes, reaching a little past them into the tubes.
"""
from __future__ import annotations

import manifold3d as m3d
import numpy as np

from o3dcage.coarse.parts import Mesh, Part
from o3dcage.coarse.solids import quad_faces, valid
from o3dcage.geometry.hull_depth import hull_depth
from o3dcage.geometry.hulls import manifold_hull, qhull_triangles
from o3dcage.geometry.manifold_ops import from_manifold, status_name
from o3dcage.geometry.vec3 import cross
from o3dcage.records import Section

#: a junction hull swallows a section when one of its corners lies this deep inside
#: (times the junction's smallest quad half-size)
_SWALLOW_DEPTH = 0.05
#: core sizes tried by the cone junction (fractions of the corners' distances to the node)
_CONE_CORES = (0.25, 0.1)
#: how far (unit space) a clipped junction reaches past its quad planes into the tubes
#: beyond, tried in turn: the union then overlaps them instead of touching them face to face
#: (well above the union's merge tolerance, which would close a thinner overlap)
CLIP_OVERLAPS = (1e-3, 1e-5)


def swallows(part: Part, sections: tuple[Section, ...], points: np.ndarray | None = None) -> bool:
    """Whether the convex hull of a junction's quads (of ``points`` (k, 3) when
    given) holds a corner of a section that is not one of its own (a neighbouring
    tube or junction would vanish in it)."""
    own = {i for i, _ in part.borders}
    others = [np.asarray(sec.quad) for k, sec in enumerate(sections) if k not in own]
    if not others:
        return False
    depth = min(sections[i].half_size for i in own) * _SWALLOW_DEPTH
    hull = part.points if points is None else points
    return bool((hull_depth(np.concatenate(others), hull) < -depth).any())


def star_junction(part: Part, sections: tuple[Section, ...]) -> Mesh | None:
    """Junction spanned by its quads, star-shaped around its node (module docstring)."""
    from scipy.spatial import QhullError

    secs = list(dict.fromkeys(i for i, _ in part.borders))
    side = dict(part.borders)
    v = np.concatenate([np.asarray(sections[i].quad) for i in secs])
    c = np.asarray(part.center)
    d = v - c
    norm = np.linalg.norm(d, axis=1)
    if np.any(norm < 1e-9):
        return None
    d = d / norm[:, None]
    # connectivity from quads shrunk (in direction space) to half size: a quad's
    # own corners are then much closer to each other than to other quads', so
    # the hull (a spherical Delaunay triangulation) keeps each quad as two triangles
    centre = d.reshape(-1, 4, 3).mean(axis=1, keepdims=True)
    shrunk = (centre + 0.5 * (d.reshape(-1, 4, 3) - centre)).reshape(-1, 3)
    shrunk /= np.linalg.norm(shrunk, axis=1)[:, None]
    try:
        tri, equations = qhull_triangles(shrunk)
    except (QhullError, ValueError):
        return None
    if np.any(equations[:, 3] >= -1e-9):  # the node must see all around
        return None
    quad_of = np.repeat(np.arange(len(secs)), 4)
    own = quad_of[tri]
    inside_quad = (own[:, 0] == own[:, 1]) & (own[:, 1] == own[:, 2])
    if np.bincount(own[inside_quad, 0], minlength=len(secs)).tolist() != [2] * len(secs):
        return None  # some quad is not exactly two hull triangles
    keep = tri[~inside_quad]
    faces = [keep] + [quad_faces(sections[i], -side[i], 4 * k) for k, i in enumerate(secs)]
    faces = np.concatenate(faces)
    t = v[keep]
    outward = np.einsum("kd,kd->k", cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), t[:, 0] - c)
    if np.any(outward <= 0):
        return None
    return v, faces


def cone_junction(part: Part, sections: tuple[Section, ...]) -> Mesh | None:
    """Junction as the union of one convex cone per quad: the hull of the quad and a
    small core about the node (the corners pulled towards it).  Used where the hull
    of all quads would swallow a neighbouring section; tighter between the branches,
    and each quad stays on the cone's outside when the core lies on the junction side
    of every quad plane (else the next smaller core, else None).  The quads need not
    survive the union as faces: parts that cannot be glued are united by booleans."""
    secs = list(dict.fromkeys(i for i, _ in part.borders))
    side = dict(part.borders)
    center = np.asarray(part.center, dtype=np.float64)
    quads = [np.asarray(sections[i].quad) for i in secs]
    corners = np.concatenate(quads)
    inward = np.array([side[i] * np.asarray(sections[i].normal) for i in secs])  # (k, 3) into the junction
    origins = np.array([np.asarray(sections[i].origin) for i in secs])
    margin = 1e-3 * min(sections[i].half_size for i in secs)
    for size in _CONE_CORES:
        core = center + size * (corners - center)
        depth = np.einsum("kd,pkd->pk", inward, core[:, None, :] - origins[None, :, :])  # (p, k)
        if depth.min() <= margin:
            continue
        cones = [manifold_hull(np.concatenate([q, core])) for q in quads]
        if any(c.is_empty() for c in cones):
            return None
        union = m3d.Manifold.batch_boolean(cones, m3d.OpType.Add)
        if status_name(union) != "NoError" or union.is_empty():
            return None
        return from_manifold(union)
    return None


def clipped_junction(
    part: Part, sections: tuple[Section, ...], only: set[int] | None = None, overlap: float = CLIP_OVERLAPS[0],
    spare_quads: bool = True,
) -> Mesh | None:
    """The convex hull of a junction's points and of its quads pushed ``overlap``
    into their tubes, cut back to its own side of its quad planes (those of
    ``only``; None: every one), each cut ``overlap`` beyond the plane.  A junction
    hull that bulges past a quad plane covers the tube beyond it; clipped, it
    cannot.  The cut face holds the quad but can be larger, so the parts are united
    by booleans there (the overlap keeps that robust: no face merely touches a
    tube's).  ``spare_quads``: a plane that would cut off a corner of another of the
    junction's (pushed) quads, and so its tube, is not cut; when every plane is
    spared the result is the hull with the quads pushed into their tubes only.
    None when nothing valid is left."""
    # every quad also pushed by the overlap into its tube, so that the junction overlaps
    # each tube (a hull face lying exactly on a quad would only touch it)
    borders = list(dict.fromkeys(part.borders))
    points = [np.asarray(part.points, dtype=np.float64)]
    for i, side in borders:
        points.append(np.asarray(sections[i].quad, dtype=np.float64)
                      - overlap * side * np.asarray(sections[i].normal, dtype=np.float64))
    solid = manifold_hull(np.concatenate(points))
    for i, side in borders:
        if only is not None and i not in only:
            continue
        normal = side * np.asarray(sections[i].normal, dtype=np.float64)  # away from the plane, into the junction
        offset = float(normal @ np.asarray(sections[i].origin, dtype=np.float64)) - overlap
        others = [q for c, q in enumerate(points[1:]) if borders[c][0] != i]  # its own quad lies on the cut
        if spare_quads and others and np.any(np.concatenate(others) @ normal < offset - 1e-9):
            continue  # the plane cuts through the junction's other quads: it would cut their tubes off
        solid = solid.trim_by_plane(normal.tolist(), offset)
    if solid.is_empty() or status_name(solid) != "NoError":
        return None
    mesh = from_manifold(solid)
    return mesh if valid(mesh) else None
