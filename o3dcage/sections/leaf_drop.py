"""The first step of the face budget after cutting: leaf sections given up.

The coarse cage closes a branch whose leaf section went with a tip pyramid
over its last section (one vertex instead of four), or, for a leaf branch left
with its junction section only, one tapered tube from that quad to the tip
apex.  Candidates are the leaf sections whose neighbouring section lies close
(within ``leaf_drop_ratio`` of its quad half-size) and whose tip beyond it is
straight, so the pyramid follows it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from o3dcage.geometry.hull_depth import hull_depth
from o3dcage.records import NodeKind, Section
from o3dcage.sections.budget_state import BudgetContext, BudgetState
from o3dcage.skeleton.paths import BranchPath

#: a candidate goes with the best one when its ratio is within this factor of the best ratio
_GROUP_RATIO = 1.15


@dataclass(frozen=True, slots=True)
class _LeafCandidate:
    """A leaf section that may go: ratio = distance to its neighbouring section over
    that section's half-size; tapered: its branch would become one tapered tube."""

    ratio: float
    section: int
    branch: int
    neighbour: int
    tapered: bool


def drop_leaves(state: BudgetState, ctx: BudgetContext) -> None:
    """Give up leaf sections (in ``state``) while the estimated coarse faces exceed ``max_faces``.

    Candidates: the leaf section of a branch that keeps at least two other
    sections (its tube stays; :mod:`o3dcage.coarse.build` closes the branch with
    a tip pyramid over the last one), or of a leaf branch whose one other section
    is its junction's (with ``ctx.tip``: the branch becomes one tapered tube,
    when the tip has an apex that clears the hulls of the other parts, see
    :func:`_tapered_ok`), whose neighbouring section is at most
    ``leaf_drop_ratio`` times that section's quad half-size away, and whose tip
    beyond it stays within that half-size of its axis; never a leaf section that
    stands for a joint merged into it (a joint between it and its neighbour).
    The leaf nearest to its neighbour (distance over half-size) goes first,
    together with every candidate within 15 % of that ratio, so mirror-image
    limbs are treated alike (the ratio comes from the mesh contours, which a
    slightly asymmetric skeleton hardly changes); the best ratio is that of the
    best candidate that passes its tip test.
    """
    while state.over_budget(ctx.cfg.max_faces):
        group = _leaf_group(state, ctx)
        if not group:
            break
        state.dropped.update(group)
        state.leaves.update(group)


def _half(sec: Section) -> float:
    return max(sec.half_size, 1e-6)


def _leaf_group(state: BudgetState, ctx: BudgetContext) -> set[int]:
    """The leaf sections that go together this round (the tip test of a tapered
    tube, a mesh cut, only for the candidates that would go)."""
    group: set[int] = set()
    best = np.inf
    for cand in sorted(_leaf_candidates(state, ctx), key=lambda c: (c.ratio, c.section)):
        if cand.ratio > _GROUP_RATIO * best + 1e-12:
            break
        if cand.tapered and not _tapered_ok(state, ctx, cand.branch, cand.section, cand.neighbour):
            continue
        best = min(best, cand.ratio)
        group.add(cand.section)
    return group


def _leaf_candidates(state: BudgetState, ctx: BudgetContext) -> list[_LeafCandidate]:
    """The leaf sections at either end of every open branch that keeps a tube without
    them: two more sections, or one more (its junction's) and a tip apex."""
    cands: list[_LeafCandidate] = []
    for b in state.by_branch:
        path = ctx.paths[b]
        if path.closed:
            continue
        alive = state.alive(b)
        ends = sorted(int(ctx.node_degree[n]) for n in (path.start, path.end))
        tapered = len(alive) == 2 and ctx.tip is not None and ends[0] <= 1 and ends[1] >= 3
        if len(alive) < 3 and not tapered:
            continue
        for k, nb in ((alive[0], alive[1]), (alive[-1], alive[-2])):
            cand = _leaf_candidate(state, ctx, b, k, nb, tapered)
            if cand is not None:
                cands.append(cand)
    return cands


def _leaf_candidate(
    state: BudgetState, ctx: BudgetContext, b: int, k: int, nb: int, tapered: bool
) -> _LeafCandidate | None:
    """Section k of branch b (next to section nb) as a candidate, or None when it is
    no leaf section at a leaf, stands for a joint, lies too far or has a bent tip."""
    path = ctx.paths[b]
    plan, sec = state.cut[k].plan, state.cut[k].section
    at_leaf = (plan.s <= 0.0 and ctx.degree[path.start] <= 1) or (plan.s >= path.length and ctx.degree[path.end] <= 1)
    s_nb = state.cut[nb].plan.s
    between = [j for j in ctx.branch_joints(b) if min(s_nb, plan.s) < j < max(s_nb, plan.s) and abs(j - s_nb) > 1e-9]
    if not (plan.kind == NodeKind.LEAF and at_leaf and not between):  # a joint the leaf section stands for
        return None
    other = state.cut[nb].section
    ratio = float(np.linalg.norm(np.asarray(sec.origin) - np.asarray(other.origin))) / _half(other)
    if ratio > ctx.cfg.leaf_drop_ratio or not straight_tip(path, s_nb, plan.s, other, 2.0 * _half(other)):
        return None
    return _LeafCandidate(ratio, k, b, nb, tapered)


def _tapered_ok(state: BudgetState, ctx: BudgetContext, b: int, k: int, nb: int) -> bool:
    """Whether leaf section k of branch b (whose one other section is nb, at its junction)
    can go: the tip has an apex (:func:`o3dcage.sections.tip_apex.tip_apex`) that stands
    clear, by a quarter of nb's half-size, of the hulls the other parts of the coarse cage
    will roughly fill (:func:`_part_hulls`), so the tapered tube of
    :mod:`o3dcage.coarse.build` keeps faces of its own.  The hulls are those of this
    round (they change as sections go).  Records the apex and, when it can go, its tube."""
    path, plan, other = ctx.paths[b], state.cut[k].plan, state.cut[nb].section
    if k not in state.apexes:
        leaf = path.point_at(plan.s)
        side = 1 if float((leaf - np.asarray(other.origin)) @ np.asarray(other.normal)) >= 0 else -1
        state.apexes[k] = ctx.tip(other, side, leaf)
    apex = state.apexes[k]
    if apex is None:
        return False
    margin = 0.25 * _half(other)
    if any(near_hull(apex, pts, margin) for pts in _part_hulls(state, ctx, b)):
        return False
    state.pyramids[k] = np.concatenate([np.asarray(other.quad), apex[None]])
    return True


def _part_hulls(state: BudgetState, ctx: BudgetContext, skip: int) -> Iterator[np.ndarray]:
    """Corner sets (m, 3) of the parts other than branch ``skip``'s own: consecutive
    quads of every other branch, the nearest quads of the branches at each junction
    node, and the tapered tubes of the leaf sections given up so far."""
    ends: dict[int, list[np.ndarray]] = {}
    for b2, ks in state.by_branch.items():
        quads = [np.asarray(state.cut[j].section.quad) for j in state.alive(b2)]
        closed = ctx.paths[b2].closed
        if b2 != skip:
            pairs = list(zip(quads[:-1], quads[1:])) + ([(quads[-1], quads[0])] if closed else [])
            for qa, qb in pairs:
                yield np.concatenate([qa, qb])
            for j in ks:
                if j in state.dropped and j in state.pyramids:
                    yield state.pyramids[j]
        if quads and not closed:
            ends.setdefault(ctx.paths[b2].start, []).append(quads[0])
            ends.setdefault(ctx.paths[b2].end, []).append(quads[-1])
    for node, quads in ends.items():
        if ctx.node_degree[node] >= 3 and len(quads) >= 2:
            yield np.concatenate(quads)


def near_hull(point: np.ndarray, corners: np.ndarray, margin: float) -> bool:
    """Whether point (3,) lies in the convex hull of corners (k, 3) or within ``margin``
    outside its facet planes (a flat set is joggled into a thin hull; False for fewer
    than four corners)."""
    return bool(hull_depth(point, corners)[0] < margin)


def straight_tip(path: BranchPath, s_from: float, s_leaf: float, section: Section, tolerance: float) -> bool:
    """Whether the branch from ``s_from`` to its leaf stays within ``tolerance`` of the section's axis.

    The axis is the line through the section's origin along its normal; a
    tip pyramid over that section (:func:`o3dcage.sections.tip_apex.tip_apex`) follows
    a tip that does not bend away from it.
    """
    lo, hi = sorted((s_from, s_leaf))
    arcs = np.concatenate([[lo, hi], path.arc[(path.arc > lo) & (path.arc < hi)]])
    rel = path.point_at(arcs) - np.asarray(section.origin)
    n = np.asarray(section.normal, dtype=np.float64)
    off = np.linalg.norm(rel - np.outer(rel @ n, n), axis=1)
    return bool(off.max() <= tolerance)
