"""Junction arm sections moved out of the junction body, along their branch.

The junction ball (radius = the node's skeleton radius) can be much thinner
than the junction's body in other directions (a torso is wider than deep), so
an arm plane just outside the ball may still slice the body.  The arm moves
out in half-radius steps until its quad is the branch's own cross-section.
"""
from __future__ import annotations

import numpy as np

from o3dcage.config import SectionsConfig
from o3dcage.geometry.slicing import fit_quad, loop_around
from o3dcage.sections.quads import half_diagonal
from o3dcage.skeleton.paths import BranchPath


def walk_arm(
    vertices: np.ndarray,
    faces: np.ndarray,
    path: BranchPath,
    s0: float,
    direction: int,
    limit: float,
    cfg: SectionsConfig,
) -> float:
    """Arc position of a junction arm section, moved out of the junction body.

    vertices: (n, 3) float64; faces: (m, 3) int of the mesh.  The branch's own
    cross-section size is the smaller of the quad sizes four radii further out
    and at ``limit`` (the far end of the search): the arm moves from ``s0``
    toward ``limit`` in half-radius steps until its quad half-diagonal is at
    most ``arm_ratio ×`` that reference size.  ``s0`` when no step qualifies or
    ``arm_ratio <= 0``.  Only the triangles near the searched stretch are sliced.
    """
    if cfg.arm_ratio <= 0 or (limit - s0) * direction <= 0:
        return s0
    r0 = max(float(path.radius_at(s0)), 1e-3)
    span = abs(limit - s0)
    s_ref = s0 + direction * min(span, 4.0 * r0)
    step = max(0.5 * r0, span / 12.0)
    positions = s0 + direction * step * np.arange(int(span / step) + 1)
    pts = path.point_at(np.append(positions, s_ref))
    center = pts.mean(axis=0)
    reach = cfg.max_loop_distance * max(float(path.radii.max()), 1e-3) + 4.0 * r0
    radius = float(np.linalg.norm(pts - center, axis=1).max()) + reach
    near_v = np.linalg.norm(vertices - center, axis=1) <= radius
    sub = faces[near_v[faces].any(axis=1)]
    if len(sub) == 0:
        return s0
    ref = min(_quad_half_diagonal(vertices, sub, path, s_ref, cfg), _quad_half_diagonal(vertices, sub, path, limit, cfg))
    if not np.isfinite(ref):
        return s0
    for s in positions.tolist():
        if _quad_half_diagonal(vertices, sub, path, s, cfg) <= cfg.arm_ratio * ref:
            return float(s)
    return s0


def _quad_half_diagonal(
    vertices: np.ndarray, faces: np.ndarray, path: BranchPath, s: float, cfg: SectionsConfig
) -> float:
    """Half-diagonal of the quad cut at arc ``s`` from the triangles ``faces`` (inf when the plane misses)."""
    r = max(float(path.radius_at(s)), 1e-3)
    origin = path.point_at(s)
    normal = path.tangent_at(s, cfg.tangent_window * r)
    loop = loop_around(vertices, faces, origin, normal, max_distance=cfg.max_loop_distance * r)
    if loop is None or len(loop.points) < 3:
        return np.inf
    return half_diagonal(fit_quad(loop.points, origin, normal))
