"""The cage of a triangle soup shrunk from its proxy toward the input triangles themselves.

The pipeline builds the cage around the soup's closed proxy, which lies a
margin outside the triangles.  :func:`shrink_to_soup` moves the cage's vertices
inward with the shrink of :mod:`o3dcage.inflate.shrink`, whose tests need no
closed mesh (no input point outside the moved cage, no input edge through a
moved face, no moved edge through an input triangle, no cage face crossing
another).  The result is kept when every input vertex is inside it, no input
triangle crosses it and it does not cross itself; where it leaks, the
vertices near the leak go back (``inflate.shrink.repairs`` times), else the
cage around the proxy stays.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from o3dcage.config import InflateConfig
from o3dcage.geometry.distance_scene import distance_scene
from o3dcage.geometry.enclosure import crossing_pairs, enclosure, outside_mask
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.inflate.shrink import revert_near, shrink_cage
from o3dcage.mesh.surface_points import surface_points
from o3dcage.records import Cage


@dataclass(frozen=True, eq=False)
class SoupShrink:
    """cage: the shrunk cage, or the input cage when no shrink held (unit space); facts: for the report."""

    cage: Cage
    facts: dict[str, Any] = field(default_factory=dict)


def shrink_to_soup(cage: Cage, soup_vertices: np.ndarray, soup_faces: np.ndarray, cfg: InflateConfig) -> SoupShrink:
    """Shrink ``cage`` toward the soup (soup_vertices (n, 3) float64, soup_faces (m, 3) int, the cage's space)."""
    sweeps = cfg.shrink.soup_sweeps
    if sweeps <= 0:
        return SoupShrink(cage, {"sweeps": 0})
    sv = np.asarray(soup_vertices, dtype=np.float64)
    sf = np.asarray(soup_faces, dtype=np.int64)
    cv = np.asarray(cage.vertices, dtype=np.float64)
    cf = np.asarray(cage.faces, dtype=np.int64)
    diagonal = float(np.linalg.norm(np.ptp(sv, axis=0)))
    points, _ = surface_points(sv, sf, np.zeros(len(sv), dtype=np.int64), cfg.points.spacing * diagonal,
                               cfg.points.budget)
    shrunk = shrink_cage(cv, cf, sv, sf, points, cfg.delta * diagonal, sweeps=sweeps)
    moved = shrunk.vertices
    for repair in range(cfg.shrink.repairs + 1):
        leaks = _leaks(moved, cf, sv, sf, diagonal)
        if leaks is None:
            facts = {"sweeps": sweeps, "kept": True, "repairs": repair, "mean_move": shrunk.facts.mean_move}
            return SoupShrink(Cage(vertices=moved, faces=cage.faces, face_part=cage.face_part), facts)
        if len(leaks) == 0:
            break  # it crosses itself: nothing local to put back
        moved = revert_near(moved, cv, cf, leaks, rings=1)
    return SoupShrink(cage, {"sweeps": sweeps, "kept": False})


def _leaks(cv: np.ndarray, cf: np.ndarray, sv: np.ndarray, sf: np.ndarray, diagonal: float) -> np.ndarray | None:
    """None when the cage (cv, cf) holds the soup (sv, sf) and does not cross itself; else the (k, 3)
    points where the soup leaks out (empty when only the cage's own faces cross)."""
    eps = 1e-9 * diagonal
    if len(self_intersecting_pairs(cv, cf, eps)):
        return np.zeros((0, 3))
    held = enclosure(cv, cf, sv, sf)
    if held.encloses:
        return None
    pairs = crossing_pairs(cv, cf, sv, sf, eps)
    crossing = sv[sf[pairs[:, 1]]].reshape(-1, 3) if len(pairs) else np.zeros((0, 3))
    outside = sv[outside_mask(distance_scene(cv, cf), sv)]
    return np.concatenate([outside, crossing])
