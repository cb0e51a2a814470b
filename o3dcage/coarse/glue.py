"""Gluing: two parts meeting at a quad that is a face of both are *glued*.

The two quad faces are removed and the meshes joined along the quad's edges (its
corners are bit-identical in both).  This is exact, adds no vertex, and avoids
boolean unions of exactly touching faces, which are degenerate in floating
point.  Every glued group is checked (manifold3d ``NoError``, positive volume,
no crossing triangles); a group that fails is split — first its junctions off,
then into single parts — and the pieces are left to the boolean union
(:mod:`o3dcage.coarse.union`).
"""
from __future__ import annotations

from dataclasses import dataclass

import manifold3d as m3d
import numpy as np

from o3dcage.coarse.disjoint_sets import DisjointSets
from o3dcage.coarse.parts import Mesh, Part
from o3dcage.coarse.solids import valid
from o3dcage.geometry.manifold_ops import to_manifold
from o3dcage.records import Section

#: how far a failed group is split: 0 whole, 1 without its junctions' links, 2 into single parts
_SPLIT_LEVELS = 2


@dataclass(frozen=True, eq=False, slots=True)
class _Link:
    """Two parts glued at a section's quad: the face ids (2,) of that quad in each part mesh."""

    section: int
    part_a: int
    faces_a: np.ndarray
    part_b: int
    faces_b: np.ndarray


def glue_parts(parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...]) -> list[m3d.Manifold]:
    """Glue parts meeting at shared quads into solids; split groups that fail (module docstring)."""
    links = _links(parts, meshes, sections)
    accepted: list[tuple[set[int], list[_Link]]] = []
    pending = [(set(g), 0) for g in _groups(links, meshes)]
    while pending:
        members, level = pending.pop(0)
        cand = [lk for lk in links if lk.part_a in members and lk.part_b in members]
        if level == 1:  # second try: junctions on their own
            cand = [lk for lk in cand if parts[lk.part_a].kind != "junction" and parts[lk.part_b].kind != "junction"]
        if level >= _SPLIT_LEVELS:
            cand = []
        for group in _groups(cand, meshes):
            group_set = set(group) & members
            if not group_set:
                continue
            inner = [lk for lk in cand if lk.part_a in group_set and lk.part_b in group_set]
            if len(group_set) == 1 or glue(group_set, inner, meshes) is not None:
                accepted.append((group_set, inner))
            else:
                pending.append((group_set, level + 1))
    solids = []
    for members, inner in accepted:
        solid = to_manifold(*meshes[next(iter(members))]) if len(members) == 1 else glue(members, inner, meshes)
        solids.append(solid)
    return solids


def _links(parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...]) -> list[_Link]:
    """The quads two parts (on opposite sides) share as a face of both meshes, by section."""
    users: dict[int, list[tuple[int, int]]] = {}
    for pid, p in enumerate(parts):
        if meshes[pid] is not None:
            for i, side in dict.fromkeys(p.borders):
                users.setdefault(i, []).append((pid, side))
    links = []
    for i, us in sorted(users.items()):
        if len(us) != 2 or us[0][1] == us[1][1] or us[0][0] == us[1][0]:
            continue
        (pa, _), (pb, _) = us
        fa, fb = quad_face_ids(meshes[pa], sections[i]), quad_face_ids(meshes[pb], sections[i])
        if fa is not None and fb is not None:
            links.append(_Link(i, pa, fa, pb, fb))
    return links


def _groups(active: list[_Link], meshes: list[Mesh | None]) -> list[list[int]]:
    """The parts (with a mesh) that ``active`` links join, one list per group, by smallest part."""
    sets = DisjointSets(range(len(meshes)))
    for lk in active:
        sets.union(lk.part_a, lk.part_b)
    out: dict[int, list[int]] = {}
    for pid in range(len(meshes)):
        if meshes[pid] is not None:
            out.setdefault(sets.find(pid), []).append(pid)
    return list(out.values())


def quad_face_ids(mesh: Mesh, section: Section) -> np.ndarray | None:
    """Indices of the two triangles of ``mesh`` made of exactly the quad's corners, or None."""
    v, f = mesh
    q = np.asarray(section.quad)
    corner = (v[:, None, :] == q[None, :, :]).all(axis=2).any(axis=1)
    if corner.sum() != 4:
        return None
    on = np.flatnonzero(corner[f].all(axis=1))
    return on if len(on) == 2 else None


def glue(members: set[int], links: list[_Link], meshes: list[Mesh | None]) -> m3d.Manifold | None:
    """One solid from part meshes with the linked quad faces removed; None if invalid."""
    drop: dict[int, set[int]] = {m: set() for m in members}
    for lk in links:
        drop[lk.part_a].update(lk.faces_a.tolist())
        drop[lk.part_b].update(lk.faces_b.tolist())
    vs, fs, offset = [], [], 0
    for pid in sorted(members):
        v, f = meshes[pid]
        keep = np.setdiff1d(np.arange(len(f)), np.fromiter(drop[pid], dtype=np.int64, count=len(drop[pid])))
        vs.append(v)
        fs.append(f[keep] + offset)
        offset += len(v)
    allv = np.concatenate(vs)
    uniq, inverse = np.unique(allv, axis=0, return_inverse=True)
    faces = inverse.ravel()[np.concatenate(fs)]
    if not valid((uniq, faces)):
        return None
    return to_manifold(uniq, faces)
