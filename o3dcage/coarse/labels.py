"""Part labels: which part every cage face and every mesh vertex belongs to.

Each final cage triangle takes the part whose surface it lies on (nearest part
triangle; on a leaf quad the flat cap; the faces at a part's apex that part).

Mesh parts (``vertex_part``): every section's contour loop (the one around its
origin, as in :mod:`o3dcage.sections.cut`) cuts the mesh edges it crosses; the
connected pieces of the remaining surface are matched to the parts that border
the same sections on the same sides.  Pieces that touch no cut, and parts that
kept no cage face, fall back to the nearest part surface (sampled).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.coarse.parts import Mesh, Part
from o3dcage.geometry.slicing import loop_around
from o3dcage.geometry.tridist import point_triangle_distance
from o3dcage.mesh.topology import cut_vertex_components, undirected_edges
from o3dcage.records import Section, Shape


@dataclass(frozen=True, eq=False, slots=True)
class FaceLabels:
    """The parts' surface triangles ((t, 3, 3) per part) and (f,) the part of every cage face."""

    surfaces: list[np.ndarray]
    face_part: np.ndarray


def face_parts(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], vertices: np.ndarray,
    faces: np.ndarray, jitter: float,
) -> FaceLabels:
    """The part of every cage face ((n, 3) vertices, (f, 3) faces): the part whose surface
    the face's centroid lies nearest, the faces at an apex its part."""
    surfaces = _part_surfaces(parts, meshes, sections)
    flat = np.array([p.flat for p in parts])
    face_part = _nearest_part(vertices[faces].mean(axis=1), surfaces, flat)
    _claim_apex_faces(face_part, vertices, faces, parts, 1e-5 + 10 * jitter)
    return FaceLabels(surfaces, face_part)


def _part_surfaces(parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...]) -> list[np.ndarray]:
    """(t, 3, 3) surface triangles of every part (a flat cap: its quad)."""
    out = []
    for p, m in zip(parts, meshes):
        if p.flat:
            q = np.asarray(sections[p.borders[0][0]].quad)
            out.append(np.stack([q[[0, 1, 2]], q[[0, 2, 3]]]))
        elif m is None:
            out.append(np.zeros((0, 3, 3)))
        else:
            out.append(m[0][m[1]])
    return out


def _surface_distance(points: np.ndarray, surfaces: list[np.ndarray]) -> np.ndarray:
    """(k, p) distance of each point to each part surface (inf for empty parts)."""
    out = np.full((len(points), len(surfaces)), np.inf)
    for p, tri in enumerate(surfaces):
        if len(tri):
            out[:, p] = point_triangle_distance(points, tri).min(axis=1)
    return out


def _claim_apex_faces(
    face_part: np.ndarray, vertices: np.ndarray, faces: np.ndarray, parts: list[Part], tolerance: float
) -> None:
    """Faces at a part's apex take that part (in place on ``face_part`` (f,)).

    An apex belongs to one part only, but where a junction hull swallows the
    quad under a tip pyramid the triangles of the union around the apex run to
    the junction's corners, and their centroids lie nearer the junction.  The
    apex is the cage vertex within ``tolerance`` × the cage size of it (the
    tolerance of the protected corners, jitter included)."""
    scale = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0))) or 1.0
    for pid, part in enumerate(parts):
        for _, apex in part.apexes:
            d = np.linalg.norm(vertices - np.asarray(apex), axis=1)
            k = int(np.argmin(d))
            if d[k] <= tolerance * scale:
                face_part[(faces == k).any(axis=1)] = pid


def _nearest_part(points: np.ndarray, surfaces: list[np.ndarray], flat: np.ndarray) -> np.ndarray:
    """(k,) part whose surface is nearest to each point.

    On a leaf quad the flat cap wins the tie against the tube whose end face
    it is; otherwise ties go to the smaller part id.
    """
    key = _surface_distance(points, surfaces) - 1e-9 * flat[None, :].astype(np.float64)
    return np.argmin(key, axis=1).astype(np.int64)


def vertex_parts(
    shape: Shape, sections: tuple[Section, ...], parts: list[Part], surfaces: list[np.ndarray], alive: set[int]
) -> np.ndarray:
    """(n,) part id of every mesh vertex: the mesh cut by the section loops (module docstring)."""
    v = np.asarray(shape.vertices)
    f = np.asarray(shape.faces)
    n = len(v)
    used = sorted({i for p in parts for i, _ in p.borders})
    touch = []
    for i in used:
        loop = loop_around(v, f, sections[i].origin, sections[i].normal)
        if loop is not None:
            touch.append((i, loop.edges))
    edges, _, _ = undirected_edges(f)
    n_comp, comp = cut_vertex_components(edges, n, np.concatenate([e for _, e in touch]) if touch else np.zeros((0, 2)))

    triples = []
    for i, e in touch:
        triples.append(np.stack([comp[e[:, 0]], np.full(len(e), i), np.full(len(e), -1)], axis=1))
        triples.append(np.stack([comp[e[:, 1]], np.full(len(e), i), np.full(len(e), 1)], axis=1))
    border_parts: dict[tuple[int, int], list[int]] = {}
    for pid, p in enumerate(parts):
        for key in p.borders:
            border_parts.setdefault((int(key[0]), int(key[1])), []).append(pid)
    score = np.zeros((n_comp, len(parts)))
    comp_size = np.zeros(n_comp)
    if triples:
        uniq = np.unique(np.concatenate(triples), axis=0)
        for c, i, side in uniq.tolist():
            comp_size[c] += 1
            for pid in border_parts.get((i, side), []):
                score[c, pid] += 1
    part_size = np.array([len(set(p.borders)) for p in parts], dtype=np.float64)
    symdiff = comp_size[:, None] + part_size[None, :] - 2 * score
    dead = np.array([pid not in alive for pid in range(len(parts))])
    # best part: most shared borders, then fewest differing ones, then the smaller id
    rank = np.where(score > 0, score * 1e6 - symdiff, -np.inf)
    rank[:, dead] = -np.inf
    best = np.argmax(rank, axis=1)
    matched = np.isfinite(rank[np.arange(n_comp), best])
    vertex_part = np.where(matched[comp], best[comp], -1)
    loose = np.flatnonzero(vertex_part < 0)
    if len(loose):
        vertex_part[loose] = _nearest_surface_sample(v[loose], surfaces, dead)
    return vertex_part.astype(np.int64)


def _nearest_surface_sample(points: np.ndarray, surfaces: list[np.ndarray], dead: np.ndarray) -> np.ndarray:
    """(k,) part owning the surface sample nearest to each point (live parts only).

    Each part surface is sampled at its triangles' corners, edge midpoints and
    centroids (plus a finer barycentric grid): a kd-tree query instead of exact
    distances to every triangle, which matters when whole mesh components
    (e.g. separate pieces no section cuts) fall back here.
    """
    from scipy.spatial import cKDTree

    bary = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5],
                     [1 / 3, 1 / 3, 1 / 3], [2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])
    pts, owner = [], []
    for pid, tri in enumerate(surfaces):
        if len(tri) == 0 or dead[pid]:
            continue
        samples = np.einsum("bk,tkd->tbd", bary, tri).reshape(-1, 3)
        pts.append(samples)
        owner.append(np.full(len(samples), pid))
    if not pts:
        return np.zeros(len(points), dtype=np.int64)
    tree = cKDTree(np.concatenate(pts))
    _, idx = tree.query(points)
    return np.concatenate(owner)[idx]
