"""The union of the glued solids: booleans, coplanar merge, and the collapse of its own vertices.

The glued solids (:mod:`o3dcage.coarse.glue`) are united with manifold3d
booleans.  The result goes through ``as_original().simplify(merge_tolerance)``
(merges coplanar triangles, drops slivers) unless that creates crossings.
Then the vertices the union created along intersection curves are removed by
corner-preserving half-edge collapses (:mod:`o3dcage.coarse.collapse`; a union
whose only crossings are slivers along such a curve, which manifold3d accepts,
is kept when the collapses leave it free of them): the cage's vertices are then
(almost) only the section-quad corners, about ``8 × sections`` triangles for a
genus-0 cage, whatever the overlaps between parts were.
"""
from __future__ import annotations

from dataclasses import dataclass

import manifold3d as m3d
import numpy as np

from o3dcage.coarse.collapse import collapse_unprotected
from o3dcage.coarse.parts import Mesh, Part
from o3dcage.coarse.solids import valid
from o3dcage.coarse.glue import glue_parts
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.geometry.manifold_ops import from_manifold, status_name, to_manifold
from o3dcage.geometry.tridist import point_triangle_distance
from o3dcage.records import Section


@dataclass(frozen=True, eq=False, slots=True)
class UnitedParts:
    """The union of the part solids: vertices (n, 3) float64, faces (m, 3) int;
    crossing: it crosses itself; shells: its connected components."""

    vertices: np.ndarray
    faces: np.ndarray
    crossing: bool
    shells: int


def assemble(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], merge_tolerance: float,
    jitter: float = 0.0, collapse: bool = True, rescue: bool = True,
) -> Mesh | None:
    """Glue, unite and merge the part meshes; None when the result is not valid.

    ``jitter > 0`` scales solid ``k`` about its centroid by ``1 + jitter (1 + k mod 5)``.
    ``rescue``: a union that crosses itself may still be kept when the collapses
    remove the crossings (without it, such a union is None at once).
    """
    united = unite(parts, meshes, sections, merge_tolerance, jitter)
    if united is None:
        return None
    if united.crossing and not (collapse and rescue):
        return None
    if not collapse:
        return united.vertices, united.faces
    return collapse_union(parts, sections, united.vertices, united.faces, united.crossing, jitter)


def unite(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], merge_tolerance: float,
    jitter: float = 0.0,
) -> UnitedParts | None:
    """The first half of :func:`assemble`: glue, unite, merge coplanar triangles.

    None when the union is not a closed manifold of positive volume."""
    solids = glue_parts(parts, meshes, sections)
    if jitter > 0:
        solids = _jittered(solids, jitter)
    union = solids[0] if len(solids) == 1 else m3d.Manifold.batch_boolean(solids, m3d.OpType.Add)
    if status_name(union) != "NoError" or union.is_empty() or union.volume() <= 0:
        return None
    shells = union.decompose()
    if len(shells) > 1 and any(sh.volume() < 0 for sh in shells):
        # parts that close around an empty pocket leave an inner, inverted shell: fill it
        shells = [sh for sh in shells if sh.volume() > 0]
        union = m3d.Manifold.compose(shells)
    vertices, faces = from_manifold(union)
    crossing = None  # of the union: tested only when its merged copy is not taken
    if merge_tolerance > 0:
        merged = union.as_original().simplify(merge_tolerance)
        mv, mf = from_manifold(merged)
        if (
            status_name(merged) == "NoError"
            and not merged.is_empty()
            and len(mf) <= len(faces)
            and len(self_intersecting_pairs(mv, mf, eps=1e-9)) == 0
        ):
            vertices, faces, crossing = mv, mf, False
    if crossing is None:
        crossing = len(self_intersecting_pairs(vertices, faces, eps=1e-9)) > 0
    return UnitedParts(vertices, faces, crossing, len(shells))


def _jittered(solids: list[m3d.Manifold], jitter: float) -> list[m3d.Manifold]:
    """Solid ``k`` scaled about its centroid by ``1 + jitter (1 + k mod 5)``."""
    scaled = []
    for k, solid in enumerate(solids):
        v, f = from_manifold(solid)
        c = v.mean(axis=0)
        scaled.append(to_manifold(c + (v - c) * (1.0 + jitter * (1 + k % 5)), f))
    return scaled


def collapse_union(
    parts: list[Part], sections: tuple[Section, ...], vertices: np.ndarray, faces: np.ndarray, crossing: bool,
    jitter: float = 0.0,
) -> Mesh | None:
    """The second half of :func:`assemble`: collapse the union's own vertices (all
    but those on a quad corner or apex).  A union that still crosses (slivers with
    coincident corners along an intersection curve, which manifold3d accepts) may
    lose the crossings so; None when it does not."""
    corners = np.concatenate(
        [np.asarray(s.quad) for s in sections] + [np.asarray(a)[None] for p in parts for _, a in p.apexes]
    )
    scale = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    near = point_triangle_distance(vertices, np.repeat(corners[:, None, :], 3, axis=1)).min(axis=1)
    protected = near <= 1e-5 * max(scale, 1e-12) + 10 * jitter * scale
    cv, cf = collapse_unprotected(vertices, faces, protected)
    if len(cf) < len(faces) and valid((cv, cf)):
        vertices, faces, crossing = cv, cf, False
    if crossing:
        return None
    return vertices, faces
