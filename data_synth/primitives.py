"""Closed solid primitives and their union, built with manifold3d.

Every primitive is a convex solid made as the convex hull of sampled spheres
(capsules / rounded cones, rounded boxes) or a transformed sphere
(ellipsoids), so each is a closed, outward-oriented 2-manifold.  The union
keeps manifold3d's per-triangle provenance (``run_original_id``), which gives
the part label of every face of the result.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence, Union

import manifold3d as m3d
import numpy as np


def _vec(x: Sequence[float] | np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).reshape(3)


@dataclass(frozen=True, slots=True)
class Capsule:
    """Rounded cone: convex hull of a ball of radius ``ra`` at ``a`` and ``rb`` at ``b``.

    a, b: (3,) float64 axis end points; ra, rb: radii (> 0).
    """

    a: np.ndarray
    b: np.ndarray
    ra: float
    rb: float

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> "Capsule":
        """x -> rotation @ x + translation."""
        return Capsule(rotation @ self.a + translation, rotation @ self.b + translation, self.ra, self.rb)

    def scaled(self, factor: float) -> "Capsule":
        """Uniform scaling about the origin."""
        return Capsule(self.a * factor, self.b * factor, self.ra * factor, self.rb * factor)


@dataclass(frozen=True, slots=True)
class RoundedBox:
    """Box with rounded edges: Minkowski sum of a box and a ball.

    center: (3,) float64; half: (3,) float64 half extents of the whole solid
    (rounding included); rotation: (3, 3) float64, columns are the box axes;
    rounding: ball radius, ``0 < rounding <= min(half)``.
    """

    center: np.ndarray
    half: np.ndarray
    rotation: np.ndarray
    rounding: float

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> "RoundedBox":
        return RoundedBox(rotation @ self.center + translation, self.half, rotation @ self.rotation, self.rounding)

    def scaled(self, factor: float) -> "RoundedBox":
        return RoundedBox(self.center * factor, self.half * factor, self.rotation, self.rounding * factor)


@dataclass(frozen=True, slots=True)
class Ellipsoid:
    """Ellipsoid with semi-axes ``radii`` along the columns of ``rotation``.

    center: (3,) float64; radii: (3,) float64; rotation: (3, 3) float64.
    """

    center: np.ndarray
    radii: np.ndarray
    rotation: np.ndarray

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> "Ellipsoid":
        return Ellipsoid(rotation @ self.center + translation, self.radii, rotation @ self.rotation)

    def scaled(self, factor: float) -> "Ellipsoid":
        return Ellipsoid(self.center * factor, self.radii * factor, self.rotation)


@dataclass(frozen=True, slots=True)
class SphereHull:
    """Convex hull of balls: ``centers`` (k, 3) float64 with ``radii`` (k,) float64.

    Generalises the capsule (k = 2); four balls give a tapered, swept slab (a wing).
    """

    centers: np.ndarray
    radii: np.ndarray

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> "SphereHull":
        return SphereHull(self.centers @ rotation.T + translation, self.radii)

    def scaled(self, factor: float) -> "SphereHull":
        return SphereHull(self.centers * factor, self.radii * factor)


Primitive = Union[Capsule, RoundedBox, Ellipsoid, SphereHull]


def sphere_hull(centers: np.ndarray, radii: Sequence[float]) -> SphereHull:
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    if len(c) != len(r) or np.any(r <= 0):
        raise ValueError("sphere_hull: one positive radius per centre")
    return SphereHull(c, r)


def capsule(a: Sequence[float], b: Sequence[float], ra: float, rb: float | None = None) -> Capsule:
    """Capsule from ``a`` to ``b``; ``rb`` defaults to ``ra``."""
    return Capsule(_vec(a), _vec(b), float(ra), float(ra if rb is None else rb))


def rounded_box(
    center: Sequence[float],
    half: Sequence[float],
    rounding: float,
    rotation: np.ndarray | None = None,
) -> RoundedBox:
    """Rounded box; ``rotation`` defaults to the identity."""
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    h = _vec(half)
    r = float(min(rounding, h.min()))
    return RoundedBox(_vec(center), h, rot, r)


def ellipsoid(center: Sequence[float], radii: Sequence[float], rotation: np.ndarray | None = None) -> Ellipsoid:
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    return Ellipsoid(_vec(center), _vec(radii), rot)


def unit_sphere_points(segments: int) -> np.ndarray:
    """(k, 3) float64 vertices of manifold3d's unit sphere with ``segments`` segments."""
    mesh = m3d.Manifold.sphere(1.0, int(segments)).to_mesh64()
    return np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3].copy()


def _turn(axis: tuple[float, float, float], angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=np.float64)
    a /= np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


#: a fixed rotation in general position (no symmetry of the cube or of the ball rings)
_GENERIC_TURN = _turn((0.3141, 0.5926, 0.7535), 0.4142)


def _placed(solid: m3d.Manifold, rotation: np.ndarray, translation: np.ndarray) -> m3d.Manifold:
    return solid.transform(np.hstack([rotation, np.asarray(translation, dtype=np.float64).reshape(3, 1)]))


def primitive_manifold(prim: Primitive, segments: int, sphere: np.ndarray | None = None) -> m3d.Manifold:
    """Closed manifold of one primitive, tagged with a fresh original id.

    Boxes and ellipsoids are hulled in their own axis-aligned frame and then
    moved rigidly: hulling rotated copies of exactly coplanar point sets gives
    sliver triangles on which manifold3d's booleans can fail.
    ``sphere`` is an optional cache of ``unit_sphere_points(segments)``.
    """
    pts = unit_sphere_points(segments) if sphere is None else sphere
    if isinstance(prim, Capsule):
        # world frame on purpose: consecutive capsules of a chain then share the very
        # same ball at their common joint, which the union merges without slivers
        cloud = np.vstack([pts * prim.ra + prim.a, pts * prim.rb + prim.b])
        solid = m3d.Manifold.hull_points(cloud)
    elif isinstance(prim, RoundedBox):
        inner = np.maximum(prim.half - prim.rounding, 0.0)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
        # corner balls sampled in a generic orientation: axis-aligned rings would put
        # pairs of points exactly on a line along every edge (sliver triangles)
        ball = pts @ _GENERIC_TURN.T
        local = ((corners * inner)[:, None, :] + ball[None, :, :] * prim.rounding).reshape(-1, 3)
        solid = _placed(m3d.Manifold.hull_points(local), prim.rotation, prim.center)
    elif isinstance(prim, SphereHull):
        cloud = (pts[None, :, :] * prim.radii[:, None, None] + prim.centers[:, None, :]).reshape(-1, 3)
        solid = m3d.Manifold.hull_points(cloud)
    elif isinstance(prim, Ellipsoid):
        solid = _placed(m3d.Manifold.hull_points(pts * prim.radii), prim.rotation, prim.center)
    else:  # pragma: no cover - the Union above is closed
        raise TypeError(f"unknown primitive {type(prim).__name__}")
    if solid.is_empty():
        raise ValueError(f"degenerate primitive {prim!r}: its hull is empty")
    # A hull can hold near-degenerate triangles that manifold3d's boolean cleanup
    # later pinches off as a sliver shell. Run that cleanup now (a union with the
    # empty solid) and keep the main piece, so later unions start from clean input.
    parts = (solid + m3d.Manifold()).decompose()
    main = max(parts, key=lambda m: m.volume()) if len(parts) > 1 else solid
    return main.as_original()


def build_solids(prims: Sequence[Primitive], segments: int) -> list[m3d.Manifold]:
    """One closed manifold per primitive, each with its own original id."""
    sphere = unit_sphere_points(segments)
    return [primitive_manifold(p, segments, sphere) for p in prims]


def close_pairs(
    solids: Sequence[m3d.Manifold], pairs: Sequence[tuple[int, int]], margin: float
) -> list[tuple[int, int, float]]:
    """The pairs of solids closer than ``margin`` (overlapping ones included).

    Returns ``(i, j, gap)`` per offending pair; bounding boxes prefilter.
    """
    boxes = np.array([s.bounding_box() for s in solids], dtype=np.float64).reshape(-1, 6)
    out = []
    for i, j in pairs:
        lo = np.maximum(boxes[i, :3], boxes[j, :3])
        hi = np.minimum(boxes[i, 3:], boxes[j, 3:])
        if np.any(lo - hi > margin):
            continue
        gap = float(solids[i].min_gap(solids[j], margin))
        if gap < margin:
            out.append((int(i), int(j), gap))
    return out


def drop_debris(manifold: m3d.Manifold, fraction: float = 1e-6) -> m3d.Manifold:
    """Remove numerical debris: extra components whose total volume is below
    ``fraction`` of the largest one (slivers a boolean can leave where two
    surfaces nearly touch). Anything larger is kept, so a real second
    component still shows up as one."""
    parts = manifold.decompose()
    if len(parts) <= 1:
        return manifold
    vols = np.array([p.volume() for p in parts])
    big = int(np.argmax(vols))
    if vols.sum() - vols[big] < fraction * vols[big]:
        return parts[big]
    return manifold


def union_solids(solids: Sequence[m3d.Manifold]) -> tuple[np.ndarray, np.ndarray, np.ndarray, m3d.Manifold]:
    """Union of solids from :func:`build_solids`.

    Returns ``(vertices (n, 3) float64, faces (m, 3) int32 outward,
    face_part (m,) int32 index into ``solids`` (-1 if unknown), manifold)``.
    """
    ids = np.array([s.original_id() for s in solids], dtype=np.int64)
    merged = drop_debris(m3d.Manifold.batch_boolean(list(solids), m3d.OpType.Add))
    mesh = merged.to_mesh64()
    vertices = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3].copy()
    faces = np.asarray(mesh.tri_verts, dtype=np.int64).astype(np.int32).reshape(-1, 3)
    run_ids = np.asarray(mesh.run_original_id, dtype=np.int64)
    run_start = np.asarray(mesh.run_index, dtype=np.int64) // 3
    lookup = {int(i): k for k, i in enumerate(ids)}
    run_part = np.array([lookup.get(int(i), -1) for i in run_ids], dtype=np.int32)
    face_part = np.repeat(run_part, np.diff(run_start)).astype(np.int32)
    if len(face_part) != len(faces):
        raise RuntimeError(f"manifold3d run info covers {len(face_part)} of {len(faces)} triangles")
    return vertices, faces, face_part, merged


def union_with_parts(
    prims: Sequence[Primitive], segments: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, m3d.Manifold]:
    """Union of primitives; see :func:`union_solids` for the result."""
    return union_solids(build_solids(prims, segments))
