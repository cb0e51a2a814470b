"""Exact mirror images for a mesh that is its own: skeleton, joints and cage.

Our skeleton and joints of an exactly mirror-symmetric mesh are not
symmetric (the samples, the medial balls and the regressor see the two halves
differently), so the two sides get different sections; and even from
symmetric sections the coarse cage is not exactly symmetric (manifold3d's
union triangulates the two sides differently, the collapses that tidy it run
in index order).  For a mesh that maps onto itself under the detected plane
(:func:`mirror_mismatch` at most ``symmetry.exact_tolerance``):

- :func:`mirror_half` replaces the skeleton and the joints by their halves on
  the positive side of the plane and those halves' mirror images.  Nodes
  (joints) within ``near`` × their radius of the plane are projected onto it
  (they are their own mirror image); nodes further out on the positive side
  are kept and mirrored; those on the negative side are dropped.  An edge
  between kept nodes is kept, and so is its mirror image; an edge from a
  positive node to a dropped one (across the plane) becomes the edge between
  that node and its mirror image.  (Where the dropped nodes linked parts of
  the half, it falls apart: :mod:`o3dcage.coarse.plan` then mirrors nothing.)
- :func:`mirror_sections` replaces the sections cut on that skeleton by
  those of the positive side and their mirror images (cutting alone is not
  exactly mirror-equivariant).
- :func:`mirror_coarse_cage` replaces the coarse cage by its half on the
  positive side glued to that half's mirror image (:func:`mirror_glue`):
  coordinates and triangulation are mirrored exactly.

:mod:`o3dcage.coarse.plan` chains them.
"""
from __future__ import annotations

import numpy as np

from o3dcage.errors import StageError
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.records import Cage, CoarseCage, Joints, Section, Shape, Skeleton
from o3dcage.symmetry.detect import reflect
from o3dcage.mesh.topology import undirected_edges


def mirror_mismatch(shape: Shape, plane: np.ndarray) -> float:
    """Largest distance (unit space) from a mirrored mesh vertex to the
    nearest mesh vertex; plane (4,) [n, d] with unit n.  About 1e-9 for a mesh
    made mirror-symmetric vertex for vertex; 3e-3 or more on every shared
    mesh and data_synth shape (5 seeds per family) that has a plane (least:
    a data_synth table, 3.1e-3)."""
    from scipy.spatial import cKDTree

    v = np.asarray(shape.vertices, dtype=np.float64)
    distance, _ = cKDTree(v).query(reflect(v, plane))
    return float(distance.max(initial=0.0))


def mirror_glue(
    vertices: np.ndarray, faces: np.ndarray, plane: np.ndarray, one_shell: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """The closed mesh (vertices (n, 3) float64, faces (m, 3) int, outward)
    cut by ``plane`` (4,) [n, d], its half n·x >= d kept, the cut's cap
    dropped, the seam snapped onto the plane and glued to the half's mirror
    image: ((k, 3) float64, (g, 3) int64), symmetric vertex for vertex.

    Raises :class:`StageError` when the half is empty or open anywhere but on
    the plane, or the glued mesh is not a closed 2-manifold — nor one shell,
    with ``one_shell`` (a half may hold a piece whose link to the rest lies
    on the other side: it and its image then make a shell of their own).
    """
    from o3dcage.geometry.manifold_ops import from_manifold, status_name, to_manifold

    n = np.asarray(plane[:3], dtype=np.float64)
    d = float(plane[3])
    scale = float(np.linalg.norm(np.ptp(np.asarray(vertices, dtype=np.float64), axis=0))) or 1.0
    tol = 1e-9 * scale
    half = to_manifold(vertices, faces).trim_by_plane(tuple(n.tolist()), d)
    if status_name(half) != "NoError":
        raise StageError("coarse", f"cutting the mesh by the symmetry plane failed ({status_name(half)})")
    if half.is_empty():
        raise StageError("coarse", "the half on the positive side of the symmetry plane is empty")
    v, f = from_manifold(half)
    f = f.astype(np.int64)
    side = v @ n - d
    on_plane = np.abs(side) <= tol
    f = f[~np.all(on_plane[f], axis=1)]  # the cap of the cut
    used = np.unique(f)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    v, f, side = v[used], remap[f], side[used]
    edges, counts, _ = undirected_edges(f)
    seam = np.zeros(len(v), dtype=bool)
    seam[edges[counts == 1].ravel()] = True
    if np.any(counts > 2) or np.any(np.abs(side[seam]) > tol):
        raise StageError("coarse", "the half is open off the symmetry plane: it cannot be glued to its mirror image")
    v = np.where(seam[:, None], v - side[:, None] * n, v)  # the seam exactly on the plane
    inner = np.flatnonzero(~seam)  # the seam is its own mirror image; the rest gets a twin
    twin = np.arange(len(v))
    twin[inner] = len(v) + np.arange(len(inner))
    out_v = np.concatenate([v, reflect(v[inner], plane)])
    out_f = np.concatenate([f, twin[f][:, ::-1]])  # the mirror image turns the orientation
    glued = to_manifold(out_v, out_f)
    status = status_name(glued)
    if status != "NoError":
        raise StageError("coarse", f"the cage glued to its mirror image is not a closed 2-manifold ({status})")
    shells = len(glued.decompose()) if one_shell else 1
    if shells != 1:
        raise StageError("coarse", f"the cage glued to its mirror image has {shells} shells, not one")
    return out_v, out_f


def mirror_coarse_cage(coarse: CoarseCage, plane: np.ndarray) -> CoarseCage:
    """``coarse`` with its cage replaced by :func:`mirror_glue` of it about
    ``plane`` (4,) — of its half on the negative side when the positive
    half does not glue; every face takes the part of the nearest face of the
    cage it came from (the mirrored half: of the cage on its own side, so
    left and right tubes keep their own parts).  Raises :class:`StageError`
    when the glued cage crosses itself or has no volume."""
    from o3dcage.records import mesh_volume
    from o3dcage.geometry.tridist import point_triangle_distance

    old_v = np.asarray(coarse.cage.vertices, dtype=np.float64)
    old_f = np.asarray(coarse.cage.faces, dtype=np.int64)
    try:
        v, f = mirror_glue(old_v, old_f, plane)
    except StageError as first:  # the other half, mirrored, may glue where this one does not
        try:
            v, f = mirror_glue(old_v, old_f, -np.asarray(plane, dtype=np.float64))
        except StageError as second:
            why = [str(exc.message).split(": ", 1)[-1] for exc in (first, second)]
            raise StageError("coarse", f"positive half: {why[0]}; negative half: {why[1]}") from None
    if not mesh_volume(v, f) > 0:
        raise StageError("coarse", "the cage glued to its mirror image has no volume")
    if len(self_intersecting_pairs(v, f, eps=1e-9)) > 0:
        raise StageError("coarse", "the cage glued to its mirror image crosses itself")
    tri = v[f]
    probes = (2.0 * tri[:, 0] + tri[:, 1] + tri[:, 2]) / 4.0  # inside the face, off its edges
    nearest = np.argmin(point_triangle_distance(probes, old_v[old_f]), axis=1)
    face_part = np.asarray(coarse.cage.face_part)[nearest]
    return CoarseCage(cage=Cage(vertices=v, faces=f, face_part=face_part), vertex_part=coarse.vertex_part,
                      part_kind=coarse.part_kind)


def mirror_half(
    skeleton: Skeleton, joints: Joints, plane: np.ndarray, near: float = 0.5
) -> tuple[Skeleton, Joints]:
    """(skeleton, joints) made of their positive halves about ``plane`` (4,)
    [n, d] and the mirror images of those (module docstring)."""
    return _mirror_skeleton(skeleton, plane, near), _mirror_joints(joints, plane, near)


def _sides(points: np.ndarray, radii: np.ndarray, plane: np.ndarray, near: float):
    """(signed distances, on-plane mask, positive mask) of points (k, 3)."""
    n, d = np.asarray(plane[:3], dtype=np.float64), float(plane[3])
    side = points @ n - d
    on = np.abs(side) <= near * radii
    return side, on, (side > 0) & ~on


def _project(points: np.ndarray, side: np.ndarray, plane: np.ndarray) -> np.ndarray:
    return points - side[:, None] * np.asarray(plane[:3], dtype=np.float64)


def _mirror_skeleton(skeleton: Skeleton, plane: np.ndarray, near: float) -> Skeleton:
    nodes = np.asarray(skeleton.nodes, dtype=np.float64)
    radii = np.asarray(skeleton.radii, dtype=np.float64)
    side, on, pos = _sides(nodes, radii, plane, near)
    keep = on | pos
    if not np.any(keep):
        return skeleton
    kept = np.flatnonzero(keep)
    twins = np.flatnonzero(pos)
    index = np.full(len(nodes), -1, dtype=np.int64)
    index[kept] = np.arange(len(kept))
    mirror = index.copy()  # a node's mirror image: itself on the plane, its twin on the positive side
    mirror[twins] = len(kept) + np.arange(len(twins))
    placed = np.where(on[:, None], _project(nodes, side, plane), nodes)
    new_nodes = np.concatenate([placed[kept], reflect(nodes[twins], plane)])
    new_radii = np.concatenate([radii[kept], radii[twins]])
    edges = []
    for a, b in np.asarray(skeleton.edges, dtype=np.int64).tolist():
        if keep[a] and keep[b]:
            edges += [(index[a], index[b]), (mirror[a], mirror[b])]
        elif pos[a] or pos[b]:  # across the plane: the node and its twin
            p = a if pos[a] else b
            edges.append((index[p], mirror[p]))
    pairs = np.array([e for e in edges if e[0] != e[1]], dtype=np.int64).reshape(-1, 2)
    pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    return Skeleton(nodes=new_nodes, radii=new_radii, edges=pairs)


def _mirror_joints(joints: Joints, plane: np.ndarray, near: float) -> Joints:
    centers = np.asarray(joints.centers, dtype=np.float64)
    radii = np.asarray(joints.radii, dtype=np.float64)
    if len(centers) == 0:
        return joints
    side, on, pos = _sides(centers, radii, plane, near)
    new_centers = np.concatenate([_project(centers[on], side[on], plane), centers[pos], reflect(centers[pos], plane)])
    new_radii = np.concatenate([radii[on], radii[pos], radii[pos]])
    return Joints(centers=new_centers, radii=new_radii, source=joints.source)


def mirror_sections(sections: tuple[Section, ...], skeleton: Skeleton, plane: np.ndarray) -> tuple[Section, ...]:
    """The sections cut on a :func:`mirror_half` skeleton made one half and
    its mirror image: a section whose origin lies on the positive side of
    ``plane`` (4,) is kept and mirrored (onto the twin of its node), one on
    the plane (within 1e-9 of the skeleton's extent) is made its own mirror
    image (:func:`_self_symmetric`), one on the negative side is dropped.
    (Cutting alone is not mirror-equivariant: ties in the section placement
    are broken in node order, and a section on the plane keeps the one
    contour loop it surrounds best, of two mirrored loops.)"""
    from o3dcage.symmetry.detect import reflect_vector

    if not sections:
        return tuple(sections)
    nodes = np.asarray(skeleton.nodes, dtype=np.float64)
    n, d = np.asarray(plane[:3], dtype=np.float64), float(plane[3])
    tol = 1e-9 * (float(np.linalg.norm(np.ptp(nodes, axis=0))) or 1.0)
    kept, mirrored = [], []
    for sec in sections:
        side = float(np.asarray(sec.origin) @ n) - d
        if side < -tol:
            continue
        if side <= tol:
            kept.append(_self_symmetric(sec, plane))
            continue
        kept.append(sec)
        twin = int(np.argmin(np.linalg.norm(nodes - reflect(nodes[int(sec.node)], plane), axis=1)))
        mirrored.append(Section(node=twin, kind=sec.kind, origin=reflect(sec.origin, plane),
                                normal=reflect_vector(sec.normal, plane), quad=reflect(sec.quad, plane)))
    return tuple(kept + mirrored)


def _self_symmetric(sec: Section, plane: np.ndarray) -> Section:
    """A section whose origin lies on ``plane`` made its own mirror image.

    A section plane within 45° of the symmetry plane becomes it (normal ±n,
    quad projected onto it).  Otherwise its normal is turned into the
    symmetry plane and the quad becomes the box, in the new section plane and
    along its line across the symmetry plane, around the quad and its mirror
    image: it covers what the section covered, on both sides."""
    n, d = np.asarray(plane[:3], dtype=np.float64), float(plane[3])
    q = np.asarray(sec.quad, dtype=np.float64)
    normal = np.asarray(sec.normal, dtype=np.float64)
    origin = np.asarray(sec.origin, dtype=np.float64)
    origin = origin - (float(origin @ n) - d) * n
    along = float(normal @ n)
    if abs(along) > np.cos(np.deg2rad(45.0)):
        quad = q - ((q @ n) - d)[:, None] * n
        return Section(node=sec.node, kind=sec.kind, origin=origin, normal=n * np.sign(along), quad=quad)
    normal = normal - along * n
    normal /= np.linalg.norm(normal)
    u = n  # across the symmetry plane; in the new section plane, as the normal is in the symmetry plane
    w = np.cross(normal, u)
    pts = np.concatenate([q, reflect(q, plane)]) - origin
    a = np.abs(pts @ u).max()  # the mirrored points make the range symmetric: [-a, a]
    b = pts @ w
    lo, hi = float(b.min()), float(b.max())
    quad = origin + np.array([[-a, lo], [a, lo], [a, hi], [-a, hi]]) @ np.stack([u, w])
    return Section(node=sec.node, kind=sec.kind, origin=origin, normal=normal, quad=quad)
