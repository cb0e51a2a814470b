"""The last steps of the face budget after cutting: joint sections given up or merged.

A joint section another joint or leaf section of its branch covers (origins
within ``joint_cover``, the acceptance distance: every joint given up still has
a section that close) is given up, nearest first; then two neighbouring joint
sections of a branch within ``2 × joint_cover`` of each other become one halfway
between them along the branch, when that one covers both (a predictor's doubled
joint).  The two end sections of every branch and every uncovered joint stay.
"""
from __future__ import annotations

from typing import Iterator

import numpy as np

from o3dcage.records import NodeKind
from o3dcage.sections.budget_state import BudgetContext, BudgetState
from o3dcage.sections.planned import CutSection, PlannedSection


def drop_covered_joints(state: BudgetState, ctx: BudgetContext) -> None:
    """Give up covered joint sections (in ``state``), nearest first, while over budget;
    a joint goes only while every joint given up keeps a section within ``joint_cover``."""
    cfg = ctx.cfg
    while cfg.joint_cover > 0 and state.over_budget(cfg.max_faces):
        origins = state.origin_matrix()
        chosen = None
        for _, k in sorted(_covered_joint_candidates(state, ctx, origins)):
            remaining = set(range(len(state.cut))) - state.dropped - {k}
            if _covered(origins, remaining & state.steady, state.gone_joints + [k], cfg.joint_cover):
                chosen = k
                break
        if chosen is None:
            break
        state.dropped.add(chosen)
        state.gone_joints.append(chosen)


def merge_joint_pairs(state: BudgetState, ctx: BudgetContext) -> bool:
    """Merge pairs of neighbouring joint sections (in ``state``) while over budget.

    Returns whether any pair merged (the sections then need sorting again)."""
    merged = False
    while ctx.recut is not None and ctx.cfg.joint_cover > 0 and state.over_budget(ctx.cfg.max_faces):
        if not _merge_one_pair(state, ctx):
            break  # no pair could merge
        merged = True
    return merged


def _inner_sections(state: BudgetState, ctx: BudgetContext, min_open: int) -> Iterator[tuple[list[int], list[int]]]:
    """(alive, inner) section indices per branch with at least ``min_open`` sections left
    (a cycle one more): all of them along the branch, and those that are not its ends."""
    for b in state.by_branch:
        alive = state.alive(b)
        if len(alive) >= min_open + int(ctx.paths[b].closed):
            yield alive, (alive if ctx.paths[b].closed else alive[1:-1])


def _covered_joint_candidates(
    state: BudgetState, ctx: BudgetContext, origins: np.ndarray
) -> list[tuple[float, int]]:
    """(distance to the nearest other steady section of its branch, section) of every
    inner joint section within ``joint_cover`` of one."""
    cands = []
    for alive, inner in _inner_sections(state, ctx, 3):
        for k in inner:
            if state.cut[k].plan.kind != NodeKind.JOINT:
                continue
            d = min((float(np.linalg.norm(origins[k] - origins[j])) for j in alive if j != k and j in state.steady),
                    default=np.inf)
            if d <= ctx.cfg.joint_cover:
                cands.append((d, k))
    return cands


def _covered(origins: np.ndarray, covering: set[int], joints: list[int], joint_cover: float) -> bool:
    """Whether every section of ``joints`` has one of ``covering`` within ``joint_cover``.

    origins: (k, 3) float64 of every cut section."""
    idx = np.fromiter(covering, dtype=np.int64)
    if len(idx) == 0:
        return False
    d = np.linalg.norm(origins[joints][:, None] - origins[idx][None], axis=2).min(axis=1)
    return bool(np.all(d <= joint_cover))


def _merge_one_pair(state: BudgetState, ctx: BudgetContext) -> bool:
    """Merge the nearest pair of neighbouring joint sections whose halfway section
    covers both (and every joint given up so far); whether one merged."""
    origins = state.origin_matrix()
    alive_steady = [k for k in state.steady if k not in state.dropped]
    for _, k1, k2 in sorted(_close_joint_pairs(state, ctx, origins)):
        p1 = state.cut[k1].plan
        s_mid = 0.5 * (p1.s + state.cut[k2].plan.s)
        plan = PlannedSection(p1.branch, s_mid, NodeKind.JOINT, ctx.paths[p1.branch].nearest_node(s_mid, ctx.node_degree))
        sec = ctx.recut(plan)
        if sec is None:
            continue
        rest = [k for k in alive_steady if k not in (k1, k2)]
        cover = np.concatenate([origins[rest], np.asarray(sec.origin)[None]])
        need = origins[state.gone_joints + [k1, k2]]
        if np.all(np.linalg.norm(need[:, None] - cover[None], axis=2).min(axis=1) <= ctx.cfg.joint_cover):
            state.add_merged(CutSection(plan, sec), k1, k2)
            return True
    return False


def _close_joint_pairs(
    state: BudgetState, ctx: BudgetContext, origins: np.ndarray
) -> list[tuple[float, int, int]]:
    """(distance, first, second) of the neighbouring inner joint sections of every
    branch of at least four sections whose origins lie within ``2 × joint_cover``."""
    pairs = []
    for _, inner in _inner_sections(state, ctx, 4):
        for k1, k2 in zip(inner[:-1], inner[1:]):
            if state.cut[k1].plan.kind == NodeKind.JOINT and state.cut[k2].plan.kind == NodeKind.JOINT:
                d = float(np.linalg.norm(origins[k1] - origins[k2]))
                if d <= 2.0 * ctx.cfg.joint_cover:
                    pairs.append((d, k1, k2))
    return pairs
