"""Tubes: between two consecutive sections along a skeleton branch.

The paper takes the convex hull of the two quads; here the quads are *lofted*
(corners matched by the rotation with the smallest total distance, each side
quad split along its convex diagonal), which is the same solid whenever that
hull has both quads as faces, and otherwise (sharp bends, a quad crossing its
neighbour's plane) stays attached to both quads instead of bulging over them.
A branch with ``k`` sections has ``k - 1`` tubes (``k`` on a cycle).  If a loft
is invalid (twisted into itself) the convex hull is used.  A leaf branch left
with one section has one *tapered* tube, a pyramid (:mod:`o3dcage.coarse.caps`).
"""
from __future__ import annotations

import numpy as np

from o3dcage.coarse.parts import Mesh, Part
from o3dcage.coarse.solids import quad_faces
from o3dcage.geometry.vec3 import cross
from o3dcage.records import Section


def loft(part: Part, sections: tuple[Section, ...]) -> Mesh | None:
    """Tube between two quads: matched corners, convex side diagonals (None when the
    two quads face away from each other)."""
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
    faces = [quad_faces(sections[i], -si, 0), quad_faces(sections[j], -sj, 4)]
    for m in range(4):
        a0, a1, b0, b1 = A[m], A[(m + 1) % 4], B[m], B[(m + 1) % 4]
        n1 = cross(v[a1] - v[a0], v[b1] - v[a0])
        if np.dot(v[b0] - v[a0], n1) <= 0:  # b0 behind (a0, a1, b1): that diagonal is convex
            faces.append(np.array([[a0, a1, b1], [a0, b1, b0]]))
        else:
            faces.append(np.array([[a0, a1, b0], [a1, b1, b0]]))
    return v, np.concatenate(faces)
