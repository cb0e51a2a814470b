"""The coarse cage: tubes, junctions and caps welded into one closed mesh (paper Sec. 3.5).

Parts, all convex hulls (manifold3d ``hull_points``):

- **tube**: between two consecutive sections along a skeleton branch, the hull
  of the two quads (8 points); a branch with ``k`` sections has ``k - 1``
  tubes (``k`` on a closed cycle);
- **junction**: at a branch node — or a cluster of branch nodes joined by
  branches too short to carry sections — the hull of the extremal quad of
  every incident branch (the section nearest to the node);
- **cap**: at a leaf, a pyramid on the extremal quad, its apex
  ``cap_height ×`` the quad's smaller half-size beyond the quad's centre along
  the outward branch direction.  The height depends on the quad alone (no
  mesh query), so symmetric sections give symmetric caps; for a quad fitted
  near a leaf node that lies about one radius inside the tip, the apex stays
  inside the shape.  A section with no branch (isolated skeleton node) gets a
  cap on each side.

The hulls are united with manifold3d (``batch_boolean``), which yields one
closed, oriented 2-manifold without self-intersection; ``as_original`` plus
``simplify(merge_tolerance)`` then merges coplanar triangles and drops the
slivers of the intersection curves.  Each final triangle takes the part whose
hull boundary it lies on (the smallest maximal facet-plane distance of its
centroid).

Mesh parts (``vertex_part``): every section's contour loop (the one around
its origin, as in :mod:`o3dcage.sections`) cuts the mesh edges it crosses;
the connected pieces of the remaining surface are matched to the parts that
border the same sections on the same sides.  Pieces that touch no cut, and
parts that kept no cage face, fall back to the nearest part hull.
"""
from __future__ import annotations

from dataclasses import dataclass

import manifold3d as m3d
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .errors import StageError
from .intersect import self_intersecting_pairs
from .manifold_ops import from_manifold, status_name, to_manifold
from .records import Cage, CoarseCage, Section, Shape, Skeleton
from .skelpath import branch_paths, locate, node_branch_index
from .slicing import loop_around
from .topology import undirected_edges


@dataclass(frozen=True, slots=True)
class Part:
    """One convex piece of the coarse cage.

    kind: ``tube`` | ``junction`` | ``cap``; points: (k, 3) float64 hull points;
    borders: (section index, side) pairs — the part lies on side ``side``
    (+1: (x - origin) . normal >= 0) of each of those sections;
    branch: the skeleton branch of a tube (-1 otherwise); nodes: the skeleton
    node(s) of a junction / cap.
    """

    kind: str
    points: np.ndarray
    borders: tuple[tuple[int, int], ...]
    branch: int = -1
    nodes: tuple[int, ...] = ()
    #: a flat cap: no solid of its own, its faces are the leaf quad of the adjacent tube
    flat: bool = False


def build_coarse_cage(
    shape: Shape,
    skeleton: Skeleton,
    sections: tuple[Section, ...],
    *,
    cap_height: float = 0.0,
    merge_tolerance: float = 1e-4,
) -> CoarseCage:
    """Weld tubes, junctions and caps into one closed coarse cage (unit space).

    shape: the mesh (for the part labels of its vertices); skeleton: the
    skeleton the sections were cut on; sections: from ``cut_sections`` (and
    ``symmetrize``).  Returns :class:`CoarseCage` with ``cage.face_part``,
    ``vertex_part`` (n,) and ``part_kind``.  Raises :class:`StageError` when no
    part can be built or the union is not a closed manifold.
    """
    if not sections:
        raise StageError("coarse", "no sections: nothing to build a coarse cage from")
    parts = plan_parts(skeleton, sections, cap_height=cap_height)
    if not parts:
        raise StageError("coarse", f"the {len(sections)} sections form no tube, junction or cap", sections=len(sections))
    hulls = [None if p.flat else _hull(p.points) for p in parts]
    if all(h is None for h in hulls):
        raise StageError("coarse", "every part hull is degenerate (flat)", parts=len(parts))
    solids = _glued_solids(parts, hulls, sections)
    union = m3d.Manifold.batch_boolean(solids, m3d.OpType.Add)
    if status_name(union) != "NoError" or union.is_empty():
        raise StageError("coarse", f"union of {len(solids)} part hulls failed ({status_name(union)})")
    raw_v, raw_f = from_manifold(union)
    vertices, faces = raw_v, raw_f
    if merge_tolerance > 0:
        merged = union.as_original().simplify(merge_tolerance)
        mv, mf = from_manifold(merged)
        if (
            status_name(merged) == "NoError"
            and not merged.is_empty()
            and len(mf) <= len(raw_f)
            and len(self_intersecting_pairs(mv, mf, eps=1e-9)) == 0
        ):
            vertices, faces = mv, mf
    planes = [_quad_planes(sections[p.borders[0][0]]) if p.flat else _facet_planes(h) for p, h in zip(parts, hulls)]
    tri = vertices[faces]
    flat = np.array([p.flat for p in parts], dtype=np.float64)
    face_part = _nearest_part(tri.mean(axis=1), planes, flat)
    vertex_part = _vertex_parts(shape, sections, parts, planes, set(np.unique(face_part).tolist()))
    cage = Cage(vertices=vertices, faces=faces, face_part=face_part.astype(np.int32))
    return CoarseCage(cage=cage, vertex_part=vertex_part.astype(np.int32), part_kind=tuple(p.kind for p in parts))


def plan_parts(skeleton: Skeleton, sections: tuple[Section, ...], *, cap_height: float = 0.0) -> list[Part]:
    """The tubes, junctions and caps of the coarse cage, in a deterministic order.

    Order: tubes (by branch, then along it), junctions (by smallest branch
    node), caps (by leaf node), then the double caps of isolated sections.
    """
    paths = branch_paths(skeleton)
    by_node = node_branch_index(paths, len(skeleton.nodes))
    degree = skeleton.degree
    on_branch: dict[int, list[tuple[float, int]]] = {}
    isolated: list[int] = []
    for i, sec in enumerate(sections):
        b, s, _ = locate(paths, by_node, int(sec.node), np.asarray(sec.origin))
        if b < 0:
            isolated.append(i)
        else:
            on_branch.setdefault(b, []).append((s, i))
    # side of each section toward increasing arc along its branch
    inc: dict[int, int] = {}
    for b, lst in on_branch.items():
        lst.sort()
        path = paths[b]
        for k, (s, i) in enumerate(lst):
            sec = sections[i]
            t = path.tangent_at(s, max(float(path.radius_at(s)), 1e-3))
            dot = float(np.dot(sec.normal, t))
            if abs(dot) < 0.2 and len(lst) > 1:  # plane almost along the branch: use the neighbours
                j = lst[k + 1][1] if k + 1 < len(lst) else lst[k - 1][1]
                sgn = float(np.dot(sections[j].origin - sec.origin, sec.normal)) * (1 if k + 1 < len(lst) else -1)
                dot = sgn
            inc[i] = 1 if dot >= 0 else -1

    parent = {int(n): int(n) for n in np.flatnonzero(degree >= 3)}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    tubes: list[Part] = []
    ends: list[tuple[int, int, int]] = []  # (node, section, side toward the node)
    for path in paths:
        lst = on_branch.get(path.index, [])
        cycle = path.closed and degree[path.start] == 2
        if not lst:
            a, z = path.start, path.end
            if degree[a] >= 3 and degree[z] >= 3:
                ra, rz = find(a), find(z)
                if ra != rz:
                    parent[max(ra, rz)] = min(ra, rz)
            continue
        pairs = list(zip(lst[:-1], lst[1:]))
        if cycle and len(lst) >= 2:
            pairs.append((lst[-1], lst[0]))
        for (_, i), (_, j) in pairs:
            pts = np.concatenate([sections[i].quad, sections[j].quad])
            tubes.append(Part("tube", pts, ((i, inc[i]), (j, -inc[j])), branch=path.index))
        if not cycle:
            ends.append((path.start, lst[0][1], -inc[lst[0][1]]))
            ends.append((path.end, lst[-1][1], inc[lst[-1][1]]))

    clusters: dict[int, list[tuple[int, int]]] = {}
    cluster_nodes: dict[int, list[int]] = {}
    caps: list[tuple[int, int, int]] = []  # (node, section, side)
    for node, i, side in ends:
        if degree[node] >= 3:
            root = find(node)
            clusters.setdefault(root, []).append((i, side))
            cluster_nodes.setdefault(root, []).append(node)
        else:
            caps.append((node, i, side))
    junctions: list[Part] = []
    for root in sorted(clusters):
        borders = tuple(dict.fromkeys(clusters[root]))  # unique, in order
        secs = list(dict.fromkeys(i for i, _ in borders))
        nodes = tuple(sorted(set(cluster_nodes[root])))
        if len(secs) >= 2:
            pts = np.concatenate([sections[i].quad for i in secs])
            junctions.append(Part("junction", pts, borders, nodes=nodes))
        else:  # one quad only: close it like a leaf, on every side the cluster lies
            i = secs[0]
            h = cap_height if cap_height > 0 else 0.5
            pts = [sections[i].quad] + [_apex(sections[i], side, h)[None] for _, side in borders]
            junctions.append(Part("junction", np.concatenate(pts), borders, nodes=nodes))
    solid_borders = {i for p in tubes + junctions for i, _ in p.borders}
    cap_parts = []
    for node, i, side in sorted(caps):
        if cap_height <= 0 and i in solid_borders:
            # flat cap: the leaf quad itself closes the tube
            cap_parts.append(Part("cap", np.array(sections[i].quad), ((i, side),), nodes=(node,), flat=True))
        else:
            apex = _apex(sections[i], side, cap_height if cap_height > 0 else 0.5)
            cap_parts.append(Part("cap", np.concatenate([sections[i].quad, apex[None]]), ((i, side),), nodes=(node,)))
    for i in isolated:
        h = cap_height if cap_height > 0 else 0.5
        pts = np.concatenate([sections[i].quad, _apex(sections[i], 1, h)[None], _apex(sections[i], -1, h)[None]])
        cap_parts.append(Part("cap", pts, ((i, 1), (i, -1)), nodes=(int(sections[i].node),)))
    return tubes + junctions + cap_parts


def _glued_solids(parts: list[Part], hulls: list[m3d.Manifold | None], sections: tuple[Section, ...]) -> list[m3d.Manifold]:
    """Part hulls, with neighbours that meet face to face glued into one solid.

    Two hulls on opposite sides of a section whose quad is a face of both
    touch exactly along that quad.  A boolean union of such exactly touching
    faces is degenerate (in floating point the quad is never exactly planar,
    so the two hulls triangulate it along different diagonals and overlap in a
    sliver of zero volume), so instead the two quad faces are removed and the
    hull meshes joined along the quad's edges (its corners are bit-identical
    in both hulls).  A glued group that is not a valid, self-intersection-free
    closed manifold falls back to its separate hulls.
    """
    meshes = [from_manifold(h) if h is not None else None for h in hulls]
    by_section: dict[int, list[tuple[int, int]]] = {}
    for pid, p in enumerate(parts):
        if meshes[pid] is None:
            continue
        for i, side in dict.fromkeys(p.borders):
            by_section.setdefault(i, []).append((pid, side))
    parent = list(range(len(parts)))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    drop: list[set[int]] = [set() for _ in parts]  # face indices to remove per part
    for i, users in sorted(by_section.items()):
        if len(users) != 2 or users[0][1] == users[1][1] or users[0][0] == users[1][0]:
            continue
        faces = [_quad_face(meshes[pid], sections[i], side) for pid, side in users]
        if faces[0] is None or faces[1] is None:
            continue
        (pa, _), (pb, _) = users
        ra, rb = find(pa), find(pb)
        if ra == rb:
            continue  # would close a cycle of glued parts; keep it a boolean
        parent[max(ra, rb)] = min(ra, rb)
        drop[pa].update(faces[0])
        drop[pb].update(faces[1])

    groups: dict[int, list[int]] = {}
    for pid in range(len(parts)):
        if meshes[pid] is not None:
            groups.setdefault(find(pid), []).append(pid)
    solids: list[m3d.Manifold] = []
    for members in groups.values():
        if len(members) == 1:
            solids.append(hulls[members[0]])
            continue
        vs, fs, offset = [], [], 0
        for pid in members:
            v, f = meshes[pid]
            keep = np.setdiff1d(np.arange(len(f)), np.fromiter(drop[pid], dtype=np.int64, count=len(drop[pid])))
            vs.append(v)
            fs.append(f[keep] + offset)
            offset += len(v)
        allv = np.concatenate(vs)
        uniq, inverse = np.unique(allv, axis=0, return_inverse=True)
        faces = inverse.ravel()[np.concatenate(fs)]
        glued = to_manifold(uniq, faces)
        ok = status_name(glued) == "NoError" and not glued.is_empty() and glued.volume() > 0
        if ok and len(self_intersecting_pairs(uniq, faces, eps=1e-9)) == 0:
            solids.append(glued)
        else:
            solids.extend(hulls[pid] for pid in members)
    return solids


def _quad_face(mesh: tuple[np.ndarray, np.ndarray], section: Section, side: int) -> list[int] | None:
    """Indices of the hull triangles forming exactly the quad of ``section``, or None.

    The quad is a face of the hull when the hull lies on side ``side`` of the
    section plane and touches the plane only at the four quad corners.
    """
    v, f = mesh
    n, o = np.asarray(section.normal), np.asarray(section.origin)
    d = side * ((v - o) @ n)
    scale = max(float(np.abs(v - o).max()), 1e-12)
    tol = 1e-9 * scale
    q = np.asarray(section.quad)
    corner = (v[:, None, :] == q[None, :, :]).all(axis=2).any(axis=1)
    if corner.sum() != 4 or np.any(d[~corner] <= tol) or np.any(d[corner] < -tol):
        return None
    on = corner[f].all(axis=1)
    if on.sum() != 2:
        return None
    return np.flatnonzero(on).tolist()


def _apex(section: Section, side: int, cap_height: float) -> np.ndarray:
    """(3,) pyramid apex over the quad of ``section`` on side ``side`` of its plane."""
    q = np.asarray(section.quad)
    half = 0.5 * min(np.linalg.norm(q[1] - q[0]), np.linalg.norm(q[3] - q[0]))
    return q.mean(axis=0) + side * cap_height * max(half, 1e-4) * np.asarray(section.normal)


def _hull(points: np.ndarray) -> m3d.Manifold | None:
    """Convex hull as a Manifold; a flat point set is thickened slightly; None if hopeless."""
    pts = np.array(points, dtype=np.float64, copy=True)
    hull = m3d.Manifold.hull_points(pts)
    if not hull.is_empty() and hull.volume() > 1e-12:
        return hull
    centred = pts - pts.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    if len(sv) < 3 or sv[0] <= 1e-12:
        return None
    eps = 1e-3 * float(sv[0]) / np.sqrt(len(pts))
    thick = np.concatenate([pts + eps * vt[-1], pts - eps * vt[-1]])
    hull = m3d.Manifold.hull_points(thick)
    return None if hull.is_empty() else hull


def _facet_planes(hull: m3d.Manifold | None) -> np.ndarray:
    """(f, 4) outward unit facet planes [n, d] (n.x = d) of a convex hull; empty for None."""
    if hull is None:
        return np.zeros((0, 4))
    v, f = from_manifold(hull)
    t = v[f]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    length = np.linalg.norm(n, axis=1)
    ok = length > 1e-14
    n = n[ok] / length[ok, None]
    return np.concatenate([n, np.einsum("fd,fd->f", n, t[ok, 0])[:, None]], axis=1)


def _quad_planes(section: Section) -> np.ndarray:
    """(6, 4) planes of the zero-thickness box of a section's quad (its plane both ways + 4 sides).

    """
    q, n = np.asarray(section.quad), np.asarray(section.normal)
    c = q.mean(axis=0)
    rows = [np.append(n, n @ c), np.append(-n, -(n @ c))]
    for k in range(4):
        e = q[(k + 1) % 4] - q[k]
        out = np.cross(e, n)
        if out @ (q[k] - c) < 0:
            out = -out
        out /= max(np.linalg.norm(out), 1e-300)
        rows.append(np.append(out, out @ q[k]))
    return np.array(rows)


def _hull_distance(points: np.ndarray, planes: list[np.ndarray]) -> np.ndarray:
    """(k, p) max facet-plane distance of each point to each part hull (0 on it, < 0 inside)."""
    out = np.full((len(points), len(planes)), np.inf)
    for p, pl in enumerate(planes):
        if len(pl):
            out[:, p] = (points @ pl[:, :3].T - pl[:, 3]).max(axis=1)
    return out


def _nearest_part(points: np.ndarray, planes: list[np.ndarray], flat: np.ndarray) -> np.ndarray:
    """(k,) part whose hull boundary is nearest to each point.

    On a leaf quad the flat cap wins the tie against the tube whose end face
    it is; otherwise ties go to the smaller part id.
    """
    key = np.abs(_hull_distance(points, planes)) - 2e-9 * flat[None, :]
    return np.argmin(key, axis=1).astype(np.int64)


def _vertex_parts(
    shape: Shape, sections: tuple[Section, ...], parts: list[Part], planes: list[np.ndarray], alive: set[int]
) -> np.ndarray:
    """(n,) part id of every mesh vertex: the mesh cut by the section loops (module docstring)."""
    v = np.asarray(shape.vertices)
    f = np.asarray(shape.faces)
    n = len(v)
    used = sorted({i for p in parts for i, _ in p.borders})
    cut_keys, touch = [], []
    for i in used:
        loop = loop_around(v, f, sections[i].origin, sections[i].normal)
        if loop is None:
            continue
        e = loop.edges
        cut_keys.append(np.minimum(e[:, 0], e[:, 1]) * n + np.maximum(e[:, 0], e[:, 1]))
        touch.append((i, e))
    edges, _, _ = undirected_edges(f)
    keys = edges[:, 0] * n + edges[:, 1]
    keep = ~np.isin(keys, np.concatenate(cut_keys)) if cut_keys else np.ones(len(keys), dtype=bool)
    e = edges[keep]
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    n_comp, comp = connected_components(graph, directed=False)

    # (component, section, side) contacts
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
        dist = _hull_distance(v[loose], planes)
        dist[:, dead] = np.inf
        vertex_part[loose] = np.argmin(dist, axis=1)
    return vertex_part.astype(np.int64)
