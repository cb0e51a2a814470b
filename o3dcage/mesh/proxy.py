"""A closed, manifold solid that contains every triangle of a soup: its proxy.

The proxy is the region within ``margin`` of the soup's triangles (unsigned
distance, Open3D RaycastingScene) together with the space they enclose,
extracted by ``manifold3d.Manifold.level_set`` (marching tetrahedra on a
body-centred cubic grid, :mod:`o3dcage.geometry.bcc_grid`).  A grid point
farther than ``margin`` from every triangle is inside when the outside cannot
reach it (a flood fill of the grid from its border, 6-connected, through such
points) or when, although it can, nearly every ray from it hits a triangle
(holes in the surface: :mod:`o3dcage.geometry.visibility`).  The field is
``margin - distance`` outside and ``margin + distance`` inside, so the surface
sits at ``distance = margin`` around the triangles.

A margin above the grid's tetrahedron size (one spacing) keeps every triangle
strictly inside the sampled field; the containment is then checked on the
input (every vertex inside, no triangle crossing the proxy) and the margin
grows when it fails.  The proxy is simplified by manifold3d within a fraction
of the slack between the margin and the grid spacing.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from o3dcage.config import ProxyConfig
from o3dcage.errors import InvalidMeshError, StageError
from o3dcage.geometry.bcc_grid import bcc_grid
from o3dcage.geometry.distance_scene import distance_scene
from o3dcage.geometry.enclosure import Enclosure, enclosure
from o3dcage.geometry.grid_distance import distances_near
from o3dcage.geometry.manifold_ops import from_manifold, status_name
from o3dcage.geometry.visibility import enclosed_mask
from o3dcage.records import ProxyFacts, Soup


@dataclass(frozen=True, eq=False, slots=True)
class Proxy:
    """vertices: (n, 3) float64 and faces: (m, 3) int32 of the closed proxy, in the soup's own
    coordinates; facts: how it was built; containment: the check of the soup against it."""

    vertices: np.ndarray
    faces: np.ndarray
    facts: ProxyFacts
    containment: Enclosure


def build_proxy(soup: Soup, cfg: ProxyConfig | None = None) -> Proxy:
    """The closed proxy of ``soup``; raises StageError when no margin tried contains it."""
    cfg = cfg or ProxyConfig()
    start = time.perf_counter()
    _refuse_flat_sheet(soup)
    lo, hi = soup.vertices.min(axis=0), soup.vertices.max(axis=0)
    centre = 0.5 * (lo + hi)
    scale = float(np.linalg.norm(soup.vertices - centre, axis=1).max())
    unit = (soup.vertices - centre) / scale
    faces = soup.faces.astype(np.int64)
    edge = grid_spacing(np.ptp(unit, axis=0), cfg)
    margin = cfg.margin_cells * edge
    scene = distance_scene(unit, faces)
    containment = None
    for attempt in range(1, cfg.attempts + 1):
        vertices, tri = _proxy_surface(scene, unit, margin, edge, cfg)
        containment = enclosure(vertices, tri, unit, faces)
        if containment.encloses:
            facts = ProxyFacts(margin=margin * scale, edge_length=edge * scale, attempts=attempt,
                               faces=int(len(tri)), seconds=time.perf_counter() - start)
            return Proxy(vertices=vertices * scale + centre, faces=tri, facts=facts, containment=containment)
        margin *= cfg.growth
    raise StageError(
        "proxy",
        f"no proxy of {soup.name} contains its {len(faces)} triangles after {cfg.attempts} margins up to "
        f"{margin / cfg.growth * scale:.3g}: {containment.outside_vertices} vertices outside, "
        f"{containment.crossing_pairs} crossing triangle pairs",
        **containment.to_dict(),
    )


def _refuse_flat_sheet(soup: Soup) -> None:
    """InvalidMeshError when every vertex of the soup lies in one plane: manifold3d's level set
    of such a sheet ends the process, so it is refused with the measured flatness instead."""
    centred = soup.vertices - soup.vertices.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False) if len(centred) >= 3 else np.zeros(3)
    if len(singular) < 3 or singular[2] <= 1e-9 * max(float(singular[0]), 1e-300):
        raise InvalidMeshError(
            f"all {len(soup.vertices)} vertices of {soup.name} lie in one plane: a sheet without "
            "thickness is not wrapped", vertices=int(len(soup.vertices)))


def grid_spacing(extent: np.ndarray, cfg: ProxyConfig) -> float:
    """The cell size that gives about ``cfg.grid_points`` points over the box ``extent`` (3,)
    padded as the proxy pads it, within the resolution bounds along its longest side."""
    longest = float(extent.max())
    edge = longest / cfg.min_resolution
    for _ in range(4):  # the padding depends on the cell size: a few fixed-point steps
        padded = extent + 2.0 * (cfg.margin_cells + 2.0) * edge
        edge = float(np.prod(padded) / (0.5 * cfg.grid_points)) ** (1.0 / 3.0)
    return float(np.clip(edge, longest / cfg.max_resolution, longest / cfg.min_resolution))


def _proxy_surface(
    scene, unit: np.ndarray, margin: float, edge: float, cfg: ProxyConfig
) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) float64, faces (m, 3) int32) of the level set ``distance = margin`` of the
    soup in ``scene`` (its vertices ``unit`` (k, 3)), simplified within the slack of the margin."""
    import manifold3d as m3d

    lo, hi = unit.min(axis=0), unit.max(axis=0)
    pad = margin + 2.0 * edge
    grid, passed = bcc_grid(lo - pad, hi + pad, edge)
    corner_values = _field(scene, grid.corners(), margin, edge, lo, hi, cfg)
    centre_values = _field(scene, grid.centres(), margin, edge, lo, hi, cfg)
    solid = m3d.Manifold.level_set(grid.lookup(corner_values, centre_values), grid.bounds, passed)
    if solid.is_empty() or status_name(solid) != "NoError":
        raise StageError("proxy", f"the level set of the soup is not a closed manifold ({status_name(solid)})")
    slack = max(margin - edge, 0.0)
    if slack > 0.0:
        solid = solid.simplify(0.25 * slack)
    vertices, faces = from_manifold(solid)
    return vertices, faces


def _field(
    scene, points: np.ndarray, margin: float, edge: float, lo: np.ndarray, hi: np.ndarray, cfg: ProxyConfig
) -> np.ndarray:
    """(a, b, c) float64 field at grid points (a, b, c, 3) of spacing ``edge``: positive inside the proxy.

    Distances are exact up to two cells beyond the margin (the surface's tetrahedra reach one
    cell); beyond, a lower bound stands in: it keeps the sign, which is all that matters there."""
    from scipy import ndimage

    flat = np.ascontiguousarray(points.reshape(-1, 3), dtype=np.float32)
    distance = distances_near(scene, points, margin + 2.0 * edge, 3.0 * edge)
    free = distance > margin
    labels, _ = ndimage.label(free)
    border = np.unique(np.concatenate([
        labels[[0, -1], :, :].ravel(), labels[:, [0, -1], :].ravel(), labels[:, :, [0, -1]].ravel()]))
    reached = np.isin(labels, border[border > 0])
    inside = free & ~reached
    within = np.all((points >= lo) & (points <= hi), axis=-1)
    candidates = np.flatnonzero((reached & within).ravel())
    if len(candidates):
        enclosed = enclosed_mask(scene, flat[candidates], cfg.rays, cfg.enclosed_fraction)
        inside.ravel()[candidates[enclosed]] = True
    return np.where(inside, margin + distance, margin - distance)
