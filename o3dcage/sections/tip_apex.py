"""The apex of a tip pyramid: where a limb whose leaf section was given up ends.

A leaf branch whose last section stops short of its leaf (the face budget of
:mod:`o3dcage.sections.cut` gave the leaf section up) is closed by a pyramid over
that section's quad; its apex comes from the mesh (the piece the section's
contour cuts off), not from the skeleton, so mirror-image sections of a
symmetric mesh get mirror-image apexes.  :mod:`o3dcage.sections.cut` asks whether
there is one before it gives a leaf section up; :mod:`o3dcage.coarse.build` places it.
"""
from __future__ import annotations

import numpy as np

from o3dcage.records import Section, Shape
from o3dcage.geometry.slicing import loop_around
from o3dcage.mesh.topology import cut_vertex_components, undirected_edges
from o3dcage.geometry.vec3 import cross


def tip_apex(
    shape: Shape, section: Section, side: int, leaf: np.ndarray, edges: np.ndarray | None = None
) -> np.ndarray | None:
    """(3,) apex of a tip pyramid over a section that stops short of its leaf, or None.

    Used when the leaf node (3,) lies beyond the quad on side ``side`` by more
    than the quad's smaller half-size.  The mesh piece beyond the section is
    the component of the mesh, cut along the section's contour loop, on that
    side; the apex sits on the quad's axis, that half-size short of where the
    axis leaves the piece (inside the tip, as a leaf section would be; the
    inflation pushes it out), found by an exact float64 ray test.  Depends on the mesh and the section only,
    so mirror-image sections of a symmetric mesh get mirror-image apexes.
    None when the leaf is not beyond the quad, the loop does not cut a piece
    off (the piece reaches the other side of the plane), or the apex would be
    less than half that half-size above the quad.  ``edges``: the mesh's
    undirected edges (:func:`o3dcage.mesh.topology.undirected_edges`) when the
    caller asks for many sections of one mesh.
    """
    q = np.asarray(section.quad)
    n = side * np.asarray(section.normal, dtype=np.float64)
    centre = q.mean(axis=0)
    half = section.half_size
    if float((leaf - centre) @ n) <= max(half, 1e-4):
        return None
    v, f = np.asarray(shape.vertices), np.asarray(shape.faces)
    loop = loop_around(v, f, section.origin, section.normal)
    if loop is None:
        return None
    e = loop.edges
    if edges is None:
        edges, _, _ = undirected_edges(f)
    _, comp = cut_vertex_components(edges, len(v), e)
    start = e[:, 1] if side > 0 else e[:, 0]  # loop-edge ends on the cap's side
    piece = np.isin(comp, np.unique(comp[start]))
    if float(((v[piece] - centre) @ n).min()) < -1e-9:
        return None  # the loop does not cut the tip off
    tri = v[f[piece[f].all(axis=1)]]
    t = ray_hits(centre, n, tri)
    if len(t) == 0:
        return None
    h = float(t.min()) - half  # one half-size inside the surface, along the quad's axis
    if h <= max(0.5 * half, 1e-4):
        return None  # hardly beyond the quad: a flat cap does as well with one vertex less
    return centre + h * n


class TipApexes:
    """:func:`tip_apex` for many sections of one shape: ``self(section, side, leaf)``,
    with the mesh's undirected edges computed on the first call (most shapes need none)."""

    def __init__(self, shape: Shape) -> None:
        self.shape = shape
        self._edges: np.ndarray | None = None

    def __call__(self, section: Section, side: int, leaf: np.ndarray) -> np.ndarray | None:
        if self._edges is None:
            self._edges = undirected_edges(np.asarray(self.shape.faces))[0]
        return tip_apex(self.shape, section, side, leaf, edges=self._edges)


def ray_hits(origin: np.ndarray, direction: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(k,) distances t > 0 at which the ray origin + t direction meets triangles (t, 3, 3) (float64)."""
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = cross(direction, e2)
    det = np.einsum("kd,kd->k", e1, p)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - tri[:, 0]
    u = np.einsum("kd,kd->k", s, p) * inv
    q = cross(s, e1)
    w = np.einsum("d,kd->k", direction, q) * inv
    t = np.einsum("kd,kd->k", e2, q) * inv
    hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0)
    return t[hit]
