"""Vertices on the section planes: a built cage cut along every section's plane.

A cage built from convex pieces need not have a vertex near every section
plane (a piece's facets merge across it, the pieces' seams stray from it).
:func:`cut_at_sections` splits, for each section in turn, every cage edge
that crosses its plane within the ring reach of its centre at the crossing
point, and splits the triangles around those edges — the surface is
unchanged (each new vertex lies on an old edge), only its triangulation is
finer, with a loop of vertices in the plane around the section.  Edges whose
ends already lie on the plane (within ``on_plane`` × the radius) are left.
"""
from __future__ import annotations

import numpy as np

from o3dcage.inflate.ring_guard import RingGuard
from o3dcage.records import Cage


def _split_face(tri: np.ndarray, mids: list[int], vertices: list[np.ndarray]) -> list[tuple[int, int, int]]:
    """The triangles replacing ``tri`` (3,) whose edge k (tri[k] -> tri[k+1]) got vertex
    ``mids[k]`` (-1: not split); at most two edges are split (one plane)."""
    split = [k for k in range(3) if mids[k] >= 0]
    if not split:
        return [tuple(int(x) for x in tri)]
    if len(split) == 1:
        k = split[0]
        a, b, c, m = int(tri[k]), int(tri[(k + 1) % 3]), int(tri[(k + 2) % 3]), mids[k]
        return [(a, m, c), (m, b, c)]
    # two split edges k and k + 1 around the apex tri[k + 1]; the unsplit edge is k + 2
    k = split[0] if (split[0] + 1) % 3 == split[1] else split[1]
    a, b, c = int(tri[k]), int(tri[(k + 1) % 3]), int(tri[(k + 2) % 3])
    m1, m2 = mids[k], mids[(k + 1) % 3]
    out = [(m1, b, m2)]
    # the quad (a, m1, m2, c): the shorter diagonal
    if np.linalg.norm(vertices[a] - vertices[m2]) <= np.linalg.norm(vertices[m1] - vertices[c]):
        out += [(a, m1, m2), (a, m2, c)]
    else:
        out += [(a, m1, c), (m1, m2, c)]
    return out


def cut_one_plane(
    v: np.ndarray, f: np.ndarray, center: np.ndarray, normal: np.ndarray, reach: float, on_plane: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split the edges of v (n, 3), f (m, 3) crossing the plane through ``center`` with unit
    ``normal`` within ``reach`` of the centre (in the plane); ends within ``on_plane`` of the
    plane count as on it.  Returns (vertices (n', 3), faces (m', 3), (m',) the old face of each)."""
    height = (v - center) @ normal
    side = np.where(np.abs(height) <= on_plane, 0, np.sign(height)).astype(np.int64)
    a, b = f, np.roll(f, -1, axis=1)  # (m, 3): edge k of face i runs a[i, k] -> b[i, k]
    crossing = side[a] * side[b] < 0
    t = np.where(crossing, height[a] / np.where(crossing, height[a] - height[b], 1.0), 0.0)
    points = v[a] + t[..., None] * (v[b] - v[a])
    offset = points - center
    radial = offset - (offset @ normal)[..., None] * normal
    crossing &= np.linalg.norm(radial, axis=2) <= reach
    if not np.any(crossing):
        return v, f, np.arange(len(f))
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * len(v) + hi
    keys, first = np.unique(key[crossing], return_index=True)
    new_vertices = points[crossing][first]
    # an edge is split in both its faces only when both see it crossing (the same test: they do)
    mid = np.full(f.shape, -1, dtype=np.int64)
    mid[crossing] = len(v) + np.searchsorted(keys, key[crossing])
    vertices = np.concatenate([v, new_vertices])
    split = crossing.any(axis=1)
    tris: list[tuple[int, int, int]] = []
    owner: list[int] = []
    for i in np.flatnonzero(split).tolist():  # the faces along the loop: tens
        pieces = _split_face(f[i], mid[i].tolist(), vertices)
        tris += pieces
        owner += [i] * len(pieces)
    faces = np.concatenate([f[~split], np.array(tris, dtype=np.int64).reshape(-1, 3)])
    return vertices, faces, np.concatenate([np.flatnonzero(~split), np.array(owner, dtype=np.int64)])


def cut_at_sections(cage: Cage, guard: RingGuard, on_plane: float = 0.02) -> Cage:
    """The cage with its edges split along every guarded section's plane (module doc);
    ``on_plane``: vertices within this multiple of the section's radius count as on it."""
    v = np.asarray(cage.vertices, dtype=np.float64)
    f = np.asarray(cage.faces, dtype=np.int64)
    part = np.asarray(cage.face_part)
    for s in range(len(guard)):
        r = float(guard.radii[s])
        v, f, owner = cut_one_plane(v, f, guard.centers[s], guard.normals[s], guard.rule.reach * r, on_plane * r)
        part = part[owner]
    return Cage(vertices=v, faces=f, face_part=part)
