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


Primitive = Union[Capsule, RoundedBox, Ellipsoid]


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


def primitive_manifold(prim: Primitive, segments: int, sphere: np.ndarray | None = None) -> m3d.Manifold:
    """Closed manifold of one primitive, tagged with a fresh original id.

    ``sphere`` is an optional cache of ``unit_sphere_points(segments)``.
    """
    pts = unit_sphere_points(segments) if sphere is None else sphere
    if isinstance(prim, Capsule):
        cloud = np.vstack([pts * prim.ra + prim.a, pts * prim.rb + prim.b])
        solid = m3d.Manifold.hull_points(cloud)
    elif isinstance(prim, RoundedBox):
        inner = np.maximum(prim.half - prim.rounding, 0.0)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
        local = (corners * inner)[:, None, :] + pts[None, :, :] * prim.rounding
        cloud = local.reshape(-1, 3) @ prim.rotation.T + prim.center
        solid = m3d.Manifold.hull_points(cloud)
    elif isinstance(prim, Ellipsoid):
        cloud = (pts * prim.radii) @ prim.rotation.T + prim.center
        solid = m3d.Manifold.hull_points(cloud)
    else:  # pragma: no cover - the Union above is closed
        raise TypeError(f"unknown primitive {type(prim).__name__}")
    if solid.is_empty():
        raise ValueError(f"degenerate primitive {prim!r}: its hull is empty")
    return solid.as_original()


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


def union_solids(solids: Sequence[m3d.Manifold]) -> tuple[np.ndarray, np.ndarray, np.ndarray, m3d.Manifold]:
    """Union of solids from :func:`build_solids`.

    Returns ``(vertices (n, 3) float64, faces (m, 3) int32 outward,
    face_part (m,) int32 index into ``solids`` (-1 if unknown), manifold)``.
    """
    ids = np.array([s.original_id() for s in solids], dtype=np.int64)
    merged = m3d.Manifold.batch_boolean(list(solids), m3d.OpType.Add)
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
