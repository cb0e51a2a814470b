"""The reference paper's labelling rule as a baseline: joints where the radius changes sharply.

Sec. 3.1 of the paper marks as joints "the part where the central axis radius
of the mesh changes sharply".  Along every branch of the skeleton (a path
between leaf / branch nodes, :meth:`Skeleton.branches`) with node radii
``r(s)`` at arc length ``s``:

* the window half-width is ``h = window * median(r)`` over the branch;
* at every interior node ``k`` the radius before and after it are the means of
  the node radii with ``s`` in ``[s_k - h, s_k)`` and ``(s_k, s_k + h]``;
* the relative change is ``|r_after - r_before| / max(r_before, r_after)``;
* a node is a joint when its change is at least ``threshold``, it is at least
  ``end_margin * r_k`` (arc length) away from both ends of the branch (the
  ends are leaf or branch nodes, which carry sections anyway), both windows
  hold a node, and it is the largest change within ``h`` along the branch
  (non-maximum suppression).

Joint radius = the node's radius.  Deterministic; one vectorised pass per
branch.
"""
from __future__ import annotations

import numpy as np

from o3dcage.records import Skeleton


def radius_change_profile(arc: np.ndarray, radii: np.ndarray, half_width: float) -> np.ndarray:
    """Relative radius change at every node of one branch.

    arc: (k,) float64 increasing arc length; radii: (k,) float64; half_width > 0 ->
    (k,) float64 change in [0, 1], ``nan`` where a window holds no node.
    """
    k = len(arc)
    csum = np.concatenate([[0.0], np.cumsum(radii)])
    lo = np.searchsorted(arc, arc - half_width, side="left")
    hi = np.searchsorted(arc, arc + half_width, side="right")
    idx = np.arange(k)
    n_before = idx - lo
    n_after = hi - idx - 1
    before = (csum[idx] - csum[lo]) / np.maximum(n_before, 1)
    after = (csum[hi] - csum[idx + 1]) / np.maximum(n_after, 1)
    change = np.abs(after - before) / np.maximum(np.maximum(before, after), 1e-12)
    change[(n_before == 0) | (n_after == 0)] = np.nan
    return change


def radius_joint_nodes(
    skeleton: Skeleton, threshold: float, window: float = 2.0, end_margin: float = 1.0
) -> np.ndarray:
    """(j,) int64 sorted skeleton node indices marked as joints by the radius rule."""
    nodes = np.asarray(skeleton.nodes)
    radii = np.asarray(skeleton.radii)
    found: list[int] = []
    for path in skeleton.branches():
        if len(path) < 3:
            continue
        p = np.asarray(path, dtype=np.int64)
        seg = np.linalg.norm(np.diff(nodes[p], axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        r = radii[p]
        h = window * float(np.median(r))
        if h <= 0:
            continue
        change = radius_change_profile(arc, r, h)
        margin = end_margin * r
        ok = np.isfinite(change) & (change >= threshold) & (arc >= margin) & (arc[-1] - arc >= margin)
        ok[[0, -1]] = False
        cand = np.flatnonzero(ok)
        if len(cand) == 0:
            continue
        # non-maximum suppression along the branch: strongest first, then by position
        order = cand[np.lexsort((cand, -change[cand]))]
        taken: list[int] = []
        for c in order.tolist():
            if all(abs(arc[c] - arc[t]) > h for t in taken):
                taken.append(c)
        found.extend(p[taken].tolist())
    return np.unique(np.asarray(found, dtype=np.int64))


def radius_joints(
    skeleton: Skeleton, threshold: float, window: float = 2.0, end_margin: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Joint spheres from the radius rule: ((j, 3) float64 centres, (j,) float64 radii)."""
    idx = radius_joint_nodes(skeleton, threshold, window, end_margin)
    return np.asarray(skeleton.nodes)[idx].copy(), np.asarray(skeleton.radii)[idx].copy()
