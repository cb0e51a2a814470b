"""Closed test solids built with manifold3d.

The shape builders return ``(Shape, scale)`` normalised into the unit sphere,
where ``scale`` is the factor that maps the builder's own units into
unit-sphere space (divide lengths by it); :func:`box_arrays` and
:func:`sphere_arrays` return plain arrays in their own units.
"""
from __future__ import annotations

import manifold3d as m3d
import numpy as np

from o3dcage.geometry.manifold_ops import from_manifold
from o3dcage.records import Normalization, Shape


def to_shape(solid: m3d.Manifold, name: str) -> tuple[Shape, float]:
    """Manifold -> Shape centred on its bounding-box centre, inside the unit sphere."""
    v, f = from_manifold(solid)
    centre = 0.5 * (v.max(axis=0) + v.min(axis=0))
    scale = float(np.linalg.norm(v - centre, axis=1).max())
    shape = Shape(
        vertices=(v - centre) / scale,
        faces=f,
        normalization=Normalization(center=centre, scale=scale),
        name=name,
    )
    return shape, scale


def manifold_arrays(solid: m3d.Manifold) -> tuple[np.ndarray, np.ndarray]:
    """manifold3d.Manifold -> ((n, 3) float64 vertices, (m, 3) int64 faces)."""
    v, f = from_manifold(solid)
    return v, f.astype(np.int64)


def box_arrays(size=(1.0, 2.0, 3.0)) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box of edge lengths ``size`` centred at the origin, as (vertices, faces)."""
    return manifold_arrays(m3d.Manifold.cube(list(size), True))


def sphere_arrays(radius: float = 1.0, segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """Tessellated sphere about the origin, as (vertices, faces)."""
    return manifold_arrays(m3d.Manifold.sphere(radius, segments))


def capsule_solid(a, b, r: float, segments: int = 24) -> m3d.Manifold:
    """Capsule from a to b (3,) with radius r: hull of two spheres."""
    s = m3d.Manifold.sphere(r, segments)
    return m3d.Manifold.batch_hull([s.translate(tuple(map(float, a))), s.translate(tuple(map(float, b)))])


def sphere(radius: float = 1.0, segments: int = 128) -> tuple[Shape, float]:
    return to_shape(m3d.Manifold.sphere(radius, segments), "sphere")


def capsule(length: float = 2.0, radius: float = 0.5, segments: int = 128) -> tuple[Shape, float]:
    """Capsule with axis from (0, 0, 0) to (0, 0, length); centred at the origin after normalising."""
    return to_shape(capsule_solid(np.zeros(3), np.array([0.0, 0.0, length]), radius, segments), "capsule")


def long_cylinder(length: float = 8.0, radius: float = 0.5, segments: int = 128) -> tuple[Shape, float]:
    return to_shape(m3d.Manifold.cylinder(length, radius, radius, segments), "cylinder")


def torus(major: float = 1.0, minor: float = 0.3, segments: int = 128) -> tuple[Shape, float]:
    """Torus around the z axis."""
    circle = m3d.CrossSection.circle(minor, segments).translate((major, 0.0))
    return to_shape(m3d.Manifold.revolve(circle, segments), "torus")


def box(size: tuple[float, float, float] = (2.0, 1.2, 0.8)) -> tuple[Shape, float]:
    """Axis-aligned box centred at the origin."""
    return to_shape(m3d.Manifold.cube(size, True), "box")


def star_directions(k: int) -> np.ndarray:
    """(k, 3) well separated unit directions for a k-armed star (k = 3..6)."""
    if k == 3:
        a = np.deg2rad([90.0, 210.0, 330.0])
        return np.column_stack([np.cos(a), np.sin(a), np.zeros(3)])
    if k == 4:
        d = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=np.float64)
        return d / np.linalg.norm(d, axis=1, keepdims=True)
    if k == 5:
        a = np.deg2rad([90.0, 210.0, 330.0])
        ring = np.column_stack([np.cos(a), np.sin(a), np.zeros(3)])
        return np.vstack([ring, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
    if k == 6:
        return np.vstack([np.eye(3), -np.eye(3)])
    raise ValueError(f"star arms must be 3..6, got {k}")


def star(k: int, length: float = 1.0, radius: float = 0.12, segments: int = 48) -> tuple[Shape, float]:
    """Union of k capsules from the origin along :func:`star_directions` plus a hub ball."""
    parts = [capsule_solid(np.zeros(3), length * d, radius, segments) for d in star_directions(k)]
    parts.append(m3d.Manifold.sphere(1.4 * radius, segments))
    return to_shape(m3d.Manifold.batch_boolean(parts, m3d.OpType.Add), f"star{k}")
