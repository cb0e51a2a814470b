"""The cut of one planned section: its plane, the contour loop around its origin, its quad.

The plane goes through the branch point at the section's arc position, its
normal the branch tangent there (an isolated node: the principal axis of the
mesh vertices near it).  The quad is the SVD-aligned bounding rectangle of the
loop points (:func:`o3dcage.geometry.slicing.fit_quad`), so every contour point
lies inside it.
"""
from __future__ import annotations

import numpy as np

from o3dcage.config import SectionsConfig
from o3dcage.geometry.slicing import fit_quad, loop_around
from o3dcage.records import Section, Skeleton
from o3dcage.sections.planned import PlannedSection
from o3dcage.skeleton.paths import BranchPath


def cut_planned(
    vertices: np.ndarray,
    faces: np.ndarray,
    skeleton: Skeleton,
    paths: list[BranchPath],
    plan: PlannedSection,
    cfg: SectionsConfig,
) -> Section | None:
    """Plane, contour loop and quad of one planned section (None if the plane misses).

    vertices: (n, 3) float64; faces: (m, 3) int of the mesh.
    """
    if plan.branch < 0:
        origin = np.array(skeleton.nodes[plan.node], dtype=np.float64)
        radius = float(skeleton.radii[plan.node])
        normal = isolated_axis(vertices, origin, radius)
    else:
        path = paths[plan.branch]
        origin = path.point_at(plan.s)
        radius = float(path.radius_at(plan.s))
        normal = path.tangent_at(plan.s, cfg.tangent_window * max(radius, 1e-3))
    reach = cfg.max_loop_distance * max(radius, 1e-3)
    loop = loop_around(vertices, faces, origin, normal, max_distance=reach)
    if loop is None or len(loop.points) < 3:
        return None
    quad = fit_quad(loop.points, origin, normal, min_half=cfg.min_quad_half)
    return Section(node=plan.node, kind=plan.node_kind, origin=origin, normal=normal, quad=quad)


def isolated_axis(vertices: np.ndarray, origin: np.ndarray, radius: float) -> np.ndarray:
    """(3,) principal (largest-variance) axis of the mesh vertices near an isolated node."""
    d = np.linalg.norm(vertices - origin, axis=1)
    near = vertices[d <= max(3.0 * radius, np.sort(d)[min(len(d) - 1, 63)])]
    _, _, vt = np.linalg.svd(near - near.mean(axis=0), full_matrices=False)
    axis = vt[0]
    return axis if axis[int(np.argmax(np.abs(axis)))] > 0 else -axis


def half_diagonal(quad: np.ndarray) -> float:
    """Half the diagonal of a (4, 3) quad (corners 0 and 2)."""
    return 0.5 * float(np.linalg.norm(quad[2] - quad[0]))
