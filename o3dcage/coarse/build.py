"""The coarse cage: tubes, junctions and caps welded into one closed mesh (paper Sec. 3.5).

Parts (each a small closed triangle mesh whose border quads are faces):

- **tube**: between two consecutive sections along a skeleton branch.  The
  paper takes the convex hull of the two quads; here the quads are *lofted*
  (corners matched by the rotation with the smallest total distance, each side
  quad split along its convex diagonal), which is the same solid whenever that
  hull has both quads as faces, and otherwise (sharp bends, a quad crossing
  its neighbour's plane) stays attached to both quads instead of bulging over
  them.  A branch with ``k`` sections has ``k - 1`` tubes (``k`` on a cycle).
  If a loft is invalid (twisted into itself) the convex hull is used.  A leaf
  branch left with one section (the face budget of :mod:`o3dcage.sections.cut`
  gave its leaf section up) has one *tapered* tube: the pyramid from that
  quad to the tip apex (:func:`o3dcage.sections.tip_apex.tip_apex`; without a shape,
  with ``cap_height > 0``, or when the mesh gives no tip apex, the pyramid apex
  of a cap), which is also its cap (a branch whose one section is its leaf
  section keeps the flat cap).
  Where the union swallows the quad, the cage faces at the apex still take
  the tube's label (an apex belongs to one part).
- **junction**: at a branch node — or a cluster of branch nodes joined by
  branches too short to carry a tube — spanned by the extremal quad of every
  incident branch.  The paper's convex hull of those quads often swallows
  them (sibling quads side by side, like fingers on a palm, make one big hull
  face), so the junction is built as a *star-shaped* polyhedron around the
  junction node: the connectivity is the convex hull of the corner directions
  seen from the node, the positions are the corners themselves.  Every quad is
  then a face, and the surface follows the gaps between the branches.  Where
  the node does not see every triangle from inside, the convex hull is used —
  unless that hull holds a corner of another section (it would swallow a
  neighbouring tube or junction): then the junction is the union of one convex
  *cone* per quad, the hull of the quad and a small core about the node (the
  corners pulled to a quarter, else a tenth, of their distance to it; the core
  must lie on the junction side of every quad plane), and the convex hull only
  when no core fits.  A coarse cage whose cone junctions do not assemble (see
  Gluing; a cone cage whose union crosses itself is not handed to the
  collapses that may rescue other unions) is built again without them before
  anything else is tried.
- **cap**: at a leaf.  With ``cap_height = 0`` (default) the leaf quad itself
  closes the last tube — a flat cap whose faces are that quad; the leaf quad
  lies at the leaf node, about one radius inside the tip, so the cap is built
  inside the shape and the inflation pushes it out.  With ``cap_height > 0`` a
  pyramid whose apex is ``cap_height ×`` the quad's smaller half-size beyond
  the quad centre (depends on the quad alone, so symmetric sections give
  symmetric caps).  A section with no branch (isolated skeleton node), or a
  junction reduced to one quad, is closed by pyramids.  A leaf branch whose
  leaf section the face budget of :mod:`o3dcage.sections.cut` gave up ends at a
  joint (or bend) quad short of the leaf: a *tip pyramid* closes it, its apex
  on the quad's axis one smaller half-size of the quad inside the surface
  (:func:`o3dcage.sections.tip_apex.tip_apex`; from the mesh, not the skeleton, so mirror-image
  sections of a symmetric mesh get mirror-image apexes; a flat cap when that
  apex would hardly clear the quad).

Gluing: two parts meeting at a quad that is a face of both are *glued*: the
two quad faces are removed and the meshes joined along the quad's edges (its
corners are bit-identical in both).  This is exact, adds no vertex, and avoids
boolean unions of exactly touching faces, which are degenerate in floating
point.  Every glued group is checked (manifold3d ``NoError``, positive volume,
no crossing triangles); a group that fails is split — first its junctions off,
then into single parts — and the pieces are united with manifold3d booleans.
The result goes through ``as_original().simplify(merge_tolerance)`` (merges
coplanar triangles, drops slivers) unless that creates crossings.  Should the
union still not be a closed manifold free of crossing triangles, the whole
cage is rebuilt from the paper's plain convex hulls (glued the same way), and
if that fails too, from the first solids each scaled by a hair (1e-6, then
1e-5 relative) to break exact coincidences between non-neighbouring parts.
Finally the vertices the union created along intersection curves are removed
by corner-preserving half-edge collapses (:mod:`o3dcage.coarse.collapse`; a union
whose only crossings are slivers along such a curve, which manifold3d
accepts, is kept when the collapses leave it free of them): the cage's
vertices are then (almost) only the section-quad corners, about ``8 × sections``
triangles for a genus-0 cage, whatever the overlaps between parts were.  Each final triangle takes the part
whose surface it lies on (nearest part triangle; on a leaf quad the flat cap).

Buried tubes: a tube can lie wholly inside its neighbours (a junction hull
bulging past the tube's quad plane, a short tube between two junctions, a
tapered tube beside a wider limb) and own no face of the union.  The cage is
then built again with the junctions next to it *clipped*: each junction's hull
cut back to its own side of its quad planes, reaching ``_CLIP_OVERLAPS`` past
them into the tubes (:func:`_clipped_junction`, :func:`_expose_buried_tubes`);
the first rebuild that is valid, one shell and buries no branch is kept (else
the one burying the fewest, when fewer).  A branch counts as buried when none
of its tubes owns a face.  A cone junction is first clipped only where its
clipped hull swallows no section, and anyway only when no such rebuild keeps
every branch.  Cages that bury no branch are untouched.

Mesh parts (``vertex_part``): every section's contour loop (the one around
its origin, as in :mod:`o3dcage.sections.cut`) cuts the mesh edges it crosses;
the connected pieces of the remaining surface are matched to the parts that
border the same sections on the same sides.  Pieces that touch no cut, and
parts that kept no cage face, fall back to the nearest part surface (sampled).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import manifold3d as m3d
import numpy as np

from o3dcage.config import CageConfig
from o3dcage.errors import ConfigError, StageError
from o3dcage.coarse.collapse import collapse_unprotected
from o3dcage.geometry.hull_depth import hull_depth
from o3dcage.geometry.hulls import manifold_hull, qhull_triangles
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.geometry.manifold_ops import from_manifold, status_name, to_manifold
from o3dcage.records import Cage, CoarseCage, NodeKind, Section, Shape, Skeleton
from o3dcage.skeleton.paths import branch_paths, locate, node_branch_index
from o3dcage.geometry.slicing import loop_around
from o3dcage.sections.tip_apex import TipApexes
from o3dcage.mesh.topology import cut_vertex_components, undirected_edges
from o3dcage.geometry.tridist import point_triangle_distance
from o3dcage.geometry.vec3 import cross

Mesh = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, slots=True)
class Part:
    """One piece of the coarse cage.

    kind: ``tube`` | ``junction`` | ``cap``; points: (k, 3) float64 the quad
    corners (plus apexes) it is made of; borders: (section index, side) pairs —
    the part lies on side ``side`` (+1: (x - origin) . normal >= 0) of each of
    those sections; branch: the skeleton branch of a tube (-1 otherwise);
    nodes: the skeleton node(s) of a junction / cap (the leaf of a tapered tube); center: (3,) the junction
    node (cluster mean); flat: a flat cap (no solid of its own).
    """

    kind: str
    points: np.ndarray
    borders: tuple[tuple[int, int], ...]
    branch: int = -1
    nodes: tuple[int, ...] = ()
    center: np.ndarray | None = None
    flat: bool = False
    #: a pyramid apex per side for caps / single-quad junctions / tapered tubes: ((section, side), apex (3,))
    apexes: tuple = field(default=())


def build_coarse_cage(
    shape: Shape,
    skeleton: Skeleton,
    sections: tuple[Section, ...],
    cfg: CageConfig | None = None,
    *,
    cap_height: float | None = None,
    merge_tolerance: float | None = None,
) -> CoarseCage:
    """Weld tubes, junctions and caps into one closed coarse cage (unit space).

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
    result = None
    # lofts and star (or cone) junctions first; the same without cone junctions
    # when some junction would take one; the paper's convex hulls next; then the
    # second again with every solid scaled by a hair (1e-6, 1e-5 relative, a
    # different factor per solid) to break exact coincidences the boolean
    # cannot resolve (touching coplanar faces of non-neighbouring parts)
    swallowing = {k for k, p in enumerate(parts) if p.kind == "junction" and not p.apexes and _swallows(p, sections)}
    attempts = [(False, 0.0, False), (True, 0.0, False), (False, 1e-6, False), (False, 1e-5, False)]
    if swallowing:
        attempts.insert(0, (False, 0.0, True))
    for convex, jitter, cones in attempts:
        meshes = [
            None if p.flat else _part_mesh(p, sections, convex=convex, cone=cones and k in swallowing)
            for k, p in enumerate(parts)
        ]
        if all(m is None for m in meshes):
            raise StageError("coarse", "every part is degenerate (flat)", parts=len(parts))
        # a cone cage whose union crosses itself fails at once: the collapses that may rescue
        # such a union are slow on large cages and do not rescue cone cages; the cage
        # without cones comes next
        result = _assemble(parts, meshes, sections, merge_tolerance, jitter, rescue=not cones)
        if result is not None:
            break
    if result is None:
        raise StageError(
            "coarse",
            f"the union of {len(parts)} tubes, junctions and caps is not a closed manifold free of crossings",
            parts=len(parts),
        )
    vertices, faces = result
    surfaces, face_part = _face_parts(parts, meshes, sections, vertices, faces, jitter)
    buried = _buried_tubes(parts, face_part)
    if buried:
        # a cone junction is clipped only where that no longer swallows a section
        cone_junctions = swallowing if cones else set()
        exposed = _expose_buried_tubes(parts, meshes, sections, merge_tolerance, jitter, buried, cone_junctions)
        if exposed is not None:
            vertices, faces, meshes, surfaces, face_part = exposed
    alive = set(np.unique(face_part).tolist())
    vertex_part = _vertex_parts(shape, sections, parts, surfaces, alive)
    cage = Cage(vertices=vertices, faces=faces, face_part=face_part.astype(np.int32))
    return CoarseCage(cage=cage, vertex_part=vertex_part.astype(np.int32), part_kind=tuple(p.kind for p in parts))


def _face_parts(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], vertices: np.ndarray,
    faces: np.ndarray, jitter: float,
) -> tuple[list[np.ndarray], np.ndarray]:
    """(the parts' surface triangles, (f,) the part of every cage face): the part
    whose surface the face's centroid lies nearest, the faces at an apex its part."""
    surfaces = _part_surfaces(parts, meshes, sections)
    flat = np.array([p.flat for p in parts])
    face_part = _nearest_part(vertices[faces].mean(axis=1), surfaces, flat)
    _claim_apex_faces(face_part, vertices, faces, parts, 1e-5 + 10 * jitter)
    return surfaces, face_part


def _buried_tubes(parts: list[Part], face_part: np.ndarray) -> list[int]:
    """The tube parts of the skeleton branches none of whose tubes owns a face of
    the cage (buried in their neighbours).  A branch that keeps one tube keeps its
    control sections: its other tubes' faces went to that tube or a neighbour."""
    alive = set(np.unique(face_part).tolist())
    kept = {p.branch for k, p in enumerate(parts) if p.kind == "tube" and k in alive}
    return [k for k, p in enumerate(parts) if p.kind == "tube" and p.branch not in kept]


def _expose_buried_tubes(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], merge_tolerance: float,
    jitter: float, buried: list[int], keep: set[int] | frozenset[int] = frozenset(),
):
    """Rebuild a cage whose ``buried`` tubes own no face with the junctions next to
    them clipped (:func:`_clipped_junction`).  Tried in turn, for each overlap of
    ``_CLIP_OVERLAPS``: clipped by the buried tubes' own quad planes, sparing the
    planes that cut through a junction's other quads; the same without sparing;
    by every quad plane of those junctions, without sparing (a trial whose clipped
    junctions equal an earlier one's is skipped).  A rebuild counts when its union
    is one shell and, as in :func:`_assemble`, closed and free of crossings after
    the collapses.  Returns
    (vertices, faces, meshes, surfaces, face_part) of the first that buries no
    tube, else of the one burying the fewest (then with the fewest faces) when
    that is fewer than ``buried``, else None.  A junction of ``keep`` (a cone
    junction: its hull would swallow a section) is first clipped only where the
    clipped hull swallows none; the same trials with it clipped all the same come
    last, when none of those keeps every branch (a tube of its own for the buried
    branch weighs more than a section corner inside the junction, and a branch
    the clipped hull would bury counts against the rebuild).

    The order puts the larger overlap first (fewer faces: the union's cut faces
    merge with their neighbours more often) and the shell test before the
    collapses (the costly half of a rebuild, which cannot join shells)."""
    planes = {i for k in buried for i, _ in parts[k].borders}
    near = [k for k, p in enumerate(parts)
            if p.kind == "junction" and not p.apexes and any(i in planes for i, _ in p.borders)]
    best = None
    seen: list[list[Mesh | None]] = []
    clips: dict[tuple, tuple[Mesh | None, bool]] = {}  # (k, overlap, only, spare) -> (clipped, it swallows)

    def clip(k: int, overlap: float, only: set[int] | None, spare: bool) -> tuple[Mesh | None, bool]:
        key = (k, overlap, only is None, spare)  # the last round repeats the first one's clips
        if key not in clips:
            mesh = _clipped_junction(parts[k], sections, only, overlap, spare)
            clips[key] = (mesh, mesh is not None and k in keep and _swallows(parts[k], sections, mesh[0]))
        return clips[key]

    trials = [(strict, overlap, only, spare) for strict in ((True, False) if keep else (True,))
              for overlap in _CLIP_OVERLAPS for only, spare in ((planes, True), (planes, False), (None, False))]
    for strict, overlap, only, spare in trials:
        trial = list(meshes)
        for k in near:
            clipped, swallows = clip(k, overlap, only, spare)
            if clipped is not None and not (strict and swallows):
                trial[k] = clipped
        if all(trial[k] is meshes[k] for k in near) or any(_same_meshes(trial, t, near) for t in seen):
            continue  # no junction could be clipped, or clipped as before
        seen.append(trial)
        united = _unite(parts, trial, sections, merge_tolerance, jitter)
        if united is None or united[3] != 1:
            continue  # not closed, or clipped junctions that no longer hold on to a neighbour
        result = _collapse_union(parts, sections, *united[:3], jitter)
        if result is None:
            continue
        vertices, faces = result
        surfaces, face_part = _face_parts(parts, trial, sections, vertices, faces, jitter)
        rank = (len(_buried_tubes(parts, face_part)), len(faces))
        if rank[0] < len(buried) and (best is None or rank < best[0]):
            best = (rank, (vertices, faces, trial, surfaces, face_part))
        if rank[0] == 0:
            return best[1]
    return None if best is None else best[1]


def _same_meshes(a: list[Mesh | None], b: list[Mesh | None], indices: list[int]) -> bool:
    """Whether the part meshes ``a[k]`` and ``b[k]`` are equal for every k of ``indices``."""
    return all(
        a[k] is b[k]
        or (a[k] is not None and b[k] is not None and all(np.array_equal(x, y) for x, y in zip(a[k], b[k])))
        for k in indices
    )


def _assemble(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], merge_tolerance: float,
    jitter: float = 0.0, collapse: bool = True, rescue: bool = True,
):
    """Weld, unite and merge the part meshes; None when the result is not valid.

    ``jitter > 0`` scales solid ``k`` about its centroid by ``1 + jitter (1 + k mod 5)``.
    ``rescue``: a union that crosses itself may still be kept when the collapses
    remove the crossings (without it, such a union is None at once).
    """
    united = _unite(parts, meshes, sections, merge_tolerance, jitter)
    if united is None:
        return None
    vertices, faces, crossing, _ = united
    if crossing and not (collapse and rescue):
        return None
    return _collapse_union(parts, sections, vertices, faces, crossing, jitter) if collapse else (vertices, faces)


def _unite(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], merge_tolerance: float,
    jitter: float = 0.0,
):
    """The first half of :func:`_assemble`: glue, unite, merge coplanar triangles.

    Returns (vertices (n, 3), faces (m, 3), crossing: the result crosses itself,
    shells: its connected components) or None when the union is not a closed
    manifold of positive volume."""
    solids = _glue_parts(parts, meshes, sections)
    if jitter > 0:
        scaled = []
        for k, solid in enumerate(solids):
            v, f = from_manifold(solid)
            c = v.mean(axis=0)
            scaled.append(to_manifold(c + (v - c) * (1.0 + jitter * (1 + k % 5)), f))
        solids = scaled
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
    return vertices, faces, crossing, len(shells)


def _collapse_union(
    parts: list[Part], sections: tuple[Section, ...], vertices: np.ndarray, faces: np.ndarray, crossing: bool,
    jitter: float = 0.0,
):
    """The second half of :func:`_assemble`: collapse the union's own vertices (all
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
    if len(cf) < len(faces) and _valid((cv, cf)):
        vertices, faces, crossing = cv, cf, False
    if crossing:
        return None
    return vertices, faces


# --------------------------------------------------------------------------- planning


def plan_parts(
    skeleton: Skeleton, sections: tuple[Section, ...], *, cap_height: float = 0.0, shape: Shape | None = None
) -> list[Part]:
    """The tubes, junctions and caps of the coarse cage, in a deterministic order.

    Order: tubes (by branch, then along it), junctions (by smallest branch
    node), caps (by leaf node), then the double caps of isolated sections.
    With ``shape``, a leaf branch whose last section stops short of its leaf
    (the section budget gave the leaf section up) is closed by a tip pyramid
    (:func:`o3dcage.sections.tip_apex.tip_apex`) instead of a flat cap; the part list is the same.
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
    inc = _increasing_sides(paths, on_branch, sections)

    parent = {int(n): int(n) for n in np.flatnonzero(degree >= 3)}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    tips = None if shape is None else TipApexes(shape)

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
        leaf_ends = [n for n in (path.start, path.end) if degree[n] <= 1]
        if not cycle and len(lst) == 1 and len(leaf_ends) == 1 and sections[lst[0][1]].kind != NodeKind.LEAF:
            # a leaf branch left with one section (the face budget gave its leaf section up):
            # one tapered tube from that quad to a tip apex, which is also the branch's cap
            i = lst[0][1]
            leaf = leaf_ends[0]
            side = -inc[i] if leaf == path.start else inc[i]
            tip = None
            if cap_height <= 0 and shape is not None:
                tip = tips(sections[i], side, np.asarray(skeleton.nodes[leaf]))
            if tip is None:  # no shape, pyramid caps asked for, or no room for the tip apex
                tip = _apex(sections[i], side, cap_height if cap_height > 0 else 0.5)
            tubes.append(Part("tube", np.concatenate([sections[i].quad, tip[None]]), ((i, side),),
                              branch=path.index, nodes=(int(leaf),), apexes=(((i, side), tip),)))
            other = path.end if leaf == path.start else path.start
            ends.append((other, i, -side))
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
    h_closed = cap_height if cap_height > 0 else 0.5
    junctions: list[Part] = []
    for root in sorted(clusters):
        borders = tuple(dict.fromkeys(clusters[root]))  # unique, in order
        secs = list(dict.fromkeys(i for i, _ in borders))
        nodes = tuple(sorted(set(cluster_nodes[root])))
        center = np.asarray(skeleton.nodes)[list(nodes)].mean(axis=0)
        if len(secs) >= 2:
            pts = np.concatenate([sections[i].quad for i in secs])
            junctions.append(Part("junction", pts, borders, nodes=nodes, center=center))
        else:  # one quad only: close it like a leaf on every side the cluster lies
            i = secs[0]
            apexes = tuple(((i, side), _apex(sections[i], side, h_closed)) for _, side in borders)
            pts = np.concatenate([sections[i].quad] + [a[None] for _, a in apexes])
            junctions.append(Part("junction", pts, borders, nodes=nodes, center=center, apexes=apexes))
    solid_borders = {i for p in tubes + junctions for i, _ in p.borders}
    cap_parts = []
    for node, i, side in sorted(caps):
        tip = None
        if cap_height <= 0 and i in solid_borders and shape is not None:
            tip = tips(sections[i], side, np.asarray(skeleton.nodes[node]))
        if tip is not None:
            cap_parts.append(
                Part("cap", np.concatenate([sections[i].quad, tip[None]]), ((i, side),), nodes=(node,),
                     apexes=(((i, side), tip),))
            )
        elif cap_height <= 0 and i in solid_borders:
            cap_parts.append(Part("cap", np.array(sections[i].quad), ((i, side),), nodes=(node,), flat=True))
        else:
            apex = _apex(sections[i], side, h_closed)
            cap_parts.append(
                Part("cap", np.concatenate([sections[i].quad, apex[None]]), ((i, side),), nodes=(node,),
                     apexes=(((i, side), apex),))
            )
    for i in isolated:
        apexes = tuple(((i, side), _apex(sections[i], side, h_closed)) for side in (1, -1))
        pts = np.concatenate([sections[i].quad] + [a[None] for _, a in apexes])
        cap_parts.append(Part("cap", pts, ((i, 1), (i, -1)), nodes=(int(sections[i].node),), apexes=apexes))
    return tubes + junctions + cap_parts


def _increasing_sides(paths, on_branch, sections) -> dict[int, int]:
    """Side (+1 / -1) of each located section's plane toward increasing arc of its branch.

    From the branch tangent; where the plane is almost along the branch, from
    the position of the neighbouring section.  Sorts ``on_branch`` lists in place.
    """
    inc: dict[int, int] = {}
    for b, lst in on_branch.items():
        lst.sort()
        path = paths[b]
        for k, (s, i) in enumerate(lst):
            sec = sections[i]
            t = path.tangent_at(s, max(float(path.radius_at(s)), 1e-3))
            dot = float(np.dot(sec.normal, t))
            if abs(dot) < 0.2 and len(lst) > 1:
                j = lst[k + 1][1] if k + 1 < len(lst) else lst[k - 1][1]
                dot = float(np.dot(sections[j].origin - sec.origin, sec.normal)) * (1 if k + 1 < len(lst) else -1)
            inc[i] = 1 if dot >= 0 else -1
    return inc


def _apex(section: Section, side: int, cap_height: float) -> np.ndarray:
    """(3,) pyramid apex over the quad of ``section`` on side ``side`` of its plane."""
    q = np.asarray(section.quad)
    return q.mean(axis=0) + side * cap_height * max(section.half_size, 1e-4) * np.asarray(section.normal)


# --------------------------------------------------------------------------- part meshes


def _quad_faces(section: Section, outward_sign: int, offset: int) -> np.ndarray:
    """(2, 3) triangles of a quad (vertex ids offset..offset+3) facing ``outward_sign × normal``."""
    f = np.array([[0, 1, 2], [0, 2, 3]]) + offset
    return f if outward_sign > 0 else f[:, ::-1]


def _part_mesh(part: Part, sections: tuple[Section, ...], convex: bool = False, cone: bool = False) -> Mesh | None:
    """Closed mesh of a part (None when degenerate); border quads are faces unless ``convex``
    (or in a cone junction, whose union may split them).

    ``convex`` forces the convex hull of the part's points (the paper's construction);
    ``cone``: a junction whose star fails is a cone junction (:func:`_cone_junction`)
    where one can be built (the caller asks for it where :func:`_swallows`).
    """
    mesh = None
    if convex:
        pass
    elif part.kind == "tube" and not part.apexes:
        mesh = _loft(part, sections)
    elif part.kind == "junction" and not part.apexes:
        mesh = _star_junction(part, sections)
        if mesh is not None and _valid(mesh):
            return mesh
        mesh = _cone_junction(part, sections) if cone else None
    elif part.apexes:
        mesh = _pyramids(part, sections)
    if mesh is None or not _valid(mesh):
        mesh = _hull_mesh(part.points)
    return mesh


#: a junction hull swallows a section when one of its corners lies this deep inside
#: (times the junction's smallest quad half-size)
_SWALLOW_DEPTH = 0.05
#: core sizes tried by the cone junction (fractions of the corners' distances to the node)
_CONE_CORES = (0.25, 0.1)


def _swallows(part: Part, sections: tuple[Section, ...], points: np.ndarray | None = None) -> bool:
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


#: how far (unit space) a clipped junction reaches past its quad planes into the tubes
#: beyond, tried in turn: the union then overlaps them instead of touching them face to face
#: (well above the union's merge tolerance, which would close a thinner overlap)
_CLIP_OVERLAPS = (1e-3, 1e-5)


def _clipped_junction(
    part: Part, sections: tuple[Section, ...], only: set[int] | None = None, overlap: float = _CLIP_OVERLAPS[0],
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
    return mesh if _valid(mesh) else None


def _cone_junction(part: Part, sections: tuple[Section, ...]) -> Mesh | None:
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


def _loft(part: Part, sections: tuple[Section, ...]) -> Mesh | None:
    """Tube between two quads: matched corners, convex side diagonals."""
    (i, si), (j, sj) = part.borders
    qa, qb = np.asarray(sections[i].quad), np.asarray(sections[j].quad)
    ta = si * np.asarray(sections[i].normal)  # travel direction at A (toward B)
    tb = -sj * np.asarray(sections[j].normal)  # travel direction at B (away from A)
    # corner order counter-clockwise about the travel direction
    ia = np.arange(4) if si > 0 else np.array([0, 3, 2, 1])
    ib = np.arange(4) if sj < 0 else np.array([0, 3, 2, 1])
    if np.dot(ta, tb) <= 0:
        return None
    a, b = qa[ia], qb[ib]
    costs = [float(np.sum((a - np.roll(b, -k, axis=0)) ** 2)) for k in range(4)]
    k = int(np.argmin(costs))
    ib = np.roll(ib, -k)
    b = qb[ib]
    v = np.concatenate([qa, qb])
    A, B = ia, 4 + ib  # vertex ids in ring order
    faces = [_quad_faces(sections[i], -si, 0), _quad_faces(sections[j], -sj, 4)]
    for m in range(4):
        a0, a1, b0, b1 = A[m], A[(m + 1) % 4], B[m], B[(m + 1) % 4]
        n1 = cross(v[a1] - v[a0], v[b1] - v[a0])
        if np.dot(v[b0] - v[a0], n1) <= 0:  # b0 behind (a0, a1, b1): that diagonal is convex
            faces.append(np.array([[a0, a1, b1], [a0, b1, b0]]))
        else:
            faces.append(np.array([[a0, a1, b0], [a1, b1, b0]]))
    return v, np.concatenate(faces)


def _star_junction(part: Part, sections: tuple[Section, ...]) -> Mesh | None:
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
    faces = [keep] + [_quad_faces(sections[i], -side[i], 4 * k) for k, i in enumerate(secs)]
    faces = np.concatenate(faces)
    t = v[keep]
    outward = np.einsum("kd,kd->k", cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), t[:, 0] - c)
    if np.any(outward <= 0):
        return None
    return v, faces


def _pyramids(part: Part, sections: tuple[Section, ...]) -> Mesh:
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
        faces.append(_quad_faces(sections[i], -sides[0], 0))
    return np.concatenate(v), np.concatenate(faces)


def _hull_mesh(points: np.ndarray) -> Mesh | None:
    """Convex hull; a flat point set is thickened slightly; None if hopeless."""
    pts = np.array(points, dtype=np.float64, copy=True)
    hull = manifold_hull(pts)
    if hull.is_empty() or hull.volume() <= 1e-12:
        centred = pts - pts.mean(axis=0)
        _, sv, vt = np.linalg.svd(centred, full_matrices=False)
        if len(sv) < 3 or sv[0] <= 1e-12:
            return None
        eps = 1e-3 * float(sv[0]) / np.sqrt(len(pts))
        hull = manifold_hull(np.concatenate([pts + eps * vt[-1], pts - eps * vt[-1]]))
        if hull.is_empty():
            return None
    return from_manifold(hull)


def _valid(mesh: Mesh) -> bool:
    """Closed, oriented, positive volume and free of crossing triangles."""
    v, f = mesh
    m = to_manifold(v, f)
    if status_name(m) != "NoError" or m.is_empty() or m.volume() <= 0:
        return False
    return len(self_intersecting_pairs(v, f, eps=1e-9)) == 0


# --------------------------------------------------------------------------- gluing


def _quad_face_ids(mesh: Mesh, section: Section) -> np.ndarray | None:
    """Indices of the two triangles of ``mesh`` made of exactly the quad's corners, or None."""
    v, f = mesh
    q = np.asarray(section.quad)
    corner = (v[:, None, :] == q[None, :, :]).all(axis=2).any(axis=1)
    if corner.sum() != 4:
        return None
    on = np.flatnonzero(corner[f].all(axis=1))
    return on if len(on) == 2 else None


def _glue_parts(parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...]) -> list[m3d.Manifold]:
    """Glue parts meeting at shared quads into solids; split groups that fail (module docstring)."""
    users: dict[int, list[tuple[int, int]]] = {}
    for pid, p in enumerate(parts):
        if meshes[pid] is not None:
            for i, side in dict.fromkeys(p.borders):
                users.setdefault(i, []).append((pid, side))
    links = []  # (section, part a, face ids a, part b, face ids b)
    for i, us in sorted(users.items()):
        if len(us) != 2 or us[0][1] == us[1][1] or us[0][0] == us[1][0]:
            continue
        (pa, _), (pb, _) = us
        fa, fb = _quad_face_ids(meshes[pa], sections[i]), _quad_face_ids(meshes[pb], sections[i])
        if fa is not None and fb is not None:
            links.append((i, pa, fa, pb, fb))

    def groups_of(active: list[tuple]) -> list[list[int]]:
        parent = list(range(len(parts)))

        def find(x: int) -> int:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for _, pa, _, pb, _ in active:
            ra, rb = find(pa), find(pb)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
        out: dict[int, list[int]] = {}
        for pid in range(len(parts)):
            if meshes[pid] is not None:
                out.setdefault(find(pid), []).append(pid)
        return list(out.values())

    def inner_links(members: set[int]) -> list[tuple]:
        return [lk for lk in links if lk[1] in members and lk[3] in members]

    accepted: list[tuple[set[int], list[tuple]]] = []
    pending = [(set(g), 0) for g in groups_of(links)]
    while pending:
        members, level = pending.pop(0)
        cand = inner_links(members)
        if level == 1:  # second try: junctions on their own
            cand = [lk for lk in cand if parts[lk[1]].kind != "junction" and parts[lk[3]].kind != "junction"]
        if level >= 2:
            cand = []
        for group in groups_of(cand):
            group_set = set(group) & members
            if not group_set:
                continue
            inner = [lk for lk in cand if lk[1] in group_set and lk[3] in group_set]
            if len(group_set) == 1 or _glue(group_set, inner, meshes) is not None:
                accepted.append((group_set, inner))
            else:
                pending.append((group_set, level + 1))
    solids = []
    for members, inner in accepted:
        solid = to_manifold(*meshes[next(iter(members))]) if len(members) == 1 else _glue(members, inner, meshes)
        solids.append(solid)
    return solids


def _glue(members: set[int], links: list[tuple], meshes: list[Mesh | None]) -> m3d.Manifold | None:
    """One solid from part meshes with the linked quad faces removed; None if invalid."""
    drop: dict[int, set[int]] = {m: set() for m in members}
    for _, pa, fa, pb, fb in links:
        drop[pa].update(fa.tolist())
        drop[pb].update(fb.tolist())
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
    if not _valid((uniq, faces)):
        return None
    return to_manifold(uniq, faces)


# --------------------------------------------------------------------------- labels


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


def _vertex_parts(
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
