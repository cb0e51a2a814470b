"""Untangling: sections whose quads cross a neighbouring quad are dropped, one at a time.

Two crossing quads leave no room for a tube or junction between them —
typically planes cutting through a blob-like body, where every plane sees the
whole body.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from o3dcage.records import NodeKind
from o3dcage.sections.planned import RANK, CutSection
from o3dcage.sections.quads import half_diagonal
from o3dcage.skeleton.paths import BranchPath


def untangle(cut: list[CutSection], paths: list[BranchPath], degree: np.ndarray) -> list[CutSection]:
    """Drop sections whose quads cross a neighbouring quad, one at a time.

    Neighbours are consecutive sections along a branch (and around a cycle)
    and the boundary sections of one junction.  Of each crossing pair the
    lower-ranked section is the candidate (bend or cycle filler < junction arm;
    leaves and joints are never dropped), ties going to the larger quad; a
    branch keeps at least two sections (a cycle three).  The candidate of
    lowest rank overall is dropped and the crossings are recomputed, until none
    is left.  degree: (q,) node degrees.
    """
    from o3dcage.geometry.intersect import triangle_pairs_intersect

    half = [half_diagonal(c.section.quad) for c in cut]
    alive = [True] * len(cut)
    crossing_cache: dict[tuple[int, int], bool] = {}

    def crosses(x: int, y: int) -> bool:
        key = (min(x, y), max(x, y))
        if key not in crossing_cache:
            crossing_cache[key] = _quads_cross(cut[x].section.quad, cut[y].section.quad, triangle_pairs_intersect)
        return crossing_cache[key]

    while True:
        by_branch = _alive_by_branch(cut, alive)
        best = None
        for x, y in _neighbour_pairs(cut, by_branch, paths, degree):
            if not crosses(x, y):
                continue
            for k in (x, y):
                key = _drop_key(cut, k, by_branch, paths, degree, half)
                if key is not None and (best is None or key < best):
                    best = key
        if best is None:
            break
        alive[best[2]] = False
    return [c for c, keep in zip(cut, alive) if keep]


def _alive_by_branch(cut: list[CutSection], alive: list[bool]) -> dict[int, list[int]]:
    """The alive sections of every branch, by arc length along it."""
    by_branch: dict[int, list[int]] = {}
    for k, c in enumerate(cut):
        if alive[k] and c.plan.branch >= 0:
            by_branch.setdefault(c.plan.branch, []).append(k)
    for ks in by_branch.values():
        ks.sort(key=lambda k: cut[k].plan.s)
    return by_branch


def _neighbour_pairs(
    cut: list[CutSection], by_branch: dict[int, list[int]], paths: list[BranchPath], degree: np.ndarray
) -> list[tuple[int, int]]:
    """Pairs of neighbouring sections: consecutive along a branch (and around a cycle
    of more than three), then the boundary sections of each junction node."""
    pairs: list[tuple[int, int]] = []
    ends: dict[int, list[int]] = {}
    for b, ks in by_branch.items():
        path = paths[b]
        cycle = path.closed and degree[path.start] == 2
        pairs.extend(zip(ks[:-1], ks[1:]))
        if cycle and len(ks) > 3:
            pairs.append((ks[-1], ks[0]))
        if not cycle:
            if degree[path.start] >= 3:
                ends.setdefault(path.start, []).append(ks[0])
            if degree[path.end] >= 3:
                ends.setdefault(path.end, []).append(ks[-1])
    for node in sorted(ends):
        ks = sorted(set(ends[node]))
        pairs.extend((ks[x], ks[y]) for x in range(len(ks)) for y in range(x + 1, len(ks)))
    return pairs


def _drop_key(
    cut: list[CutSection], k: int, by_branch: dict[int, list[int]], paths: list[BranchPath], degree: np.ndarray,
    half: list[float],
) -> tuple[int, float, int] | None:
    """(rank, -half-diagonal, index) of section k as a candidate to drop; None when it is kept
    (a leaf or joint, or its branch has no section to spare)."""
    plan = cut[k].plan
    if plan.kind in (NodeKind.LEAF, NodeKind.JOINT):
        return None
    path = paths[plan.branch]
    keep_min = 3 if (path.closed and degree[path.start] == 2) else 2
    if len(by_branch[plan.branch]) <= keep_min:
        return None
    return (RANK[plan.kind], -half[k], k)


def _quads_cross(qa: np.ndarray, qb: np.ndarray, pairs_intersect: Callable[..., np.ndarray]) -> bool:
    """Whether two (4, 3) quads (two triangles each) cross."""
    ta = np.stack([qa[[0, 1, 2]], qa[[0, 2, 3]]])
    tb = np.stack([qb[[0, 1, 2]], qb[[0, 2, 3]]])
    a = np.repeat(ta, 2, axis=0)
    b = np.tile(tb, (2, 1, 1))
    scale = float(max(np.ptp(qa, axis=0).max(), np.ptp(qb, axis=0).max(), 1e-12))
    return bool(pairs_intersect(a, b, 1e-9 * scale).any())
