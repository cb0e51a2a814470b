"""The face budget: sections given up while the coarse cage would exceed ``max_faces``.

Before any plane is cut, short joint-free leaf branches may be absorbed
(``min_leaf_length``) and the bend sections are given up when the plan is over
budget (:func:`fit_budget`).  After cutting, leaf sections go
(:mod:`o3dcage.sections.leaf_drop`), then covered joint sections, then close
pairs of joint sections merge (:mod:`o3dcage.sections.joint_drop`)
(:func:`drop_for_budget`).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from o3dcage.config import SectionsConfig
from o3dcage.sections.branch_plan import plan_branch
from o3dcage.sections.budget_state import BudgetContext, BudgetState, estimated_faces
from o3dcage.sections.joint_drop import drop_covered_joints, merge_joint_pairs
from o3dcage.sections.leaf_drop import drop_leaves
from o3dcage.sections.planned import CutSection
from o3dcage.skeleton.paths import BranchPath


@dataclass(frozen=True, eq=False, slots=True)
class PlanBudget:
    """What the face budget decided before cutting: absorbed: the leaf branches that get
    no section; degree: (q,) node degrees without them; cfg: the config the final plan uses."""

    absorbed: set[int]
    degree: np.ndarray
    cfg: SectionsConfig


def prune_leaves(
    paths: list[BranchPath], degree: np.ndarray, joint_arcs: list[list[float]], cfg: SectionsConfig
) -> tuple[set[int], np.ndarray]:
    """Leaf branches too small for the cage, and the node degrees without them.

    A leaf branch (leaf to junction) shorter than ``min_leaf_length`` (unit
    space) that carries no joint is absorbed by its junction: it gets no
    sections, and the junction loses one arm.  Repeated while any is found
    (a hand whose short fingers are all absorbed becomes a leaf end itself).
    Returns (absorbed branch indices, (q,) effective degree).
    """
    eff = np.array(degree, dtype=np.int64)
    absorbed: set[int] = set()
    if cfg.min_leaf_length <= 0:
        return absorbed, eff
    order = sorted(paths, key=lambda p: (p.length, p.index))
    changed = True
    while changed:
        changed = False
        for p in order:
            if p.index in absorbed or p.closed or joint_arcs[p.index] or p.length >= cfg.min_leaf_length:
                continue
            a, z = p.start, p.end
            if eff[a] == 1 and eff[z] >= 3:
                leaf, other = a, z
            elif eff[z] == 1 and eff[a] >= 3:
                leaf, other = z, a
            else:
                continue
            absorbed.add(p.index)
            eff[leaf] -= 1
            eff[other] -= 1
            changed = True
    return absorbed, eff


def fit_budget(
    paths: list[BranchPath], degree: np.ndarray, radii: np.ndarray, joint_arcs: list[list[float]],
    cfg: SectionsConfig,
) -> PlanBudget:
    """Leaf pruning, then the first step of the face budget (bends).

    When a genus-0 cage on the planned sections would exceed ``max_faces``
    triangles the bend sections are given up (the bend rule is switched off);
    the count uses plans without the (costly) arm walk, which changes where
    sections go, not how many.  Every branch keeps its end sections and every
    joint its section.  degree, radii: (q,) of the skeleton nodes.
    """
    absorbed, eff = prune_leaves(paths, degree, joint_arcs, cfg)
    if cfg.max_faces <= 0 or cfg.bend_deviation <= 0:
        return PlanBudget(absorbed, eff, cfg)
    count = sum(
        len(plan_branch(p, eff, radii, joint_arcs[p.index], cfg, None, original_degree=degree))
        for p in paths
        if p.index not in absorbed
    ) + int(np.count_nonzero(degree == 0))
    if estimated_faces(count) <= cfg.max_faces:
        return PlanBudget(absorbed, eff, cfg)
    return PlanBudget(absorbed, eff, replace(cfg, bend_deviation=0.0))


def drop_for_budget(cut: list[CutSection], ctx: BudgetContext) -> list[CutSection]:
    """Give up leaf, then covered joint sections, then merge close joint pairs, while the
    estimated coarse faces exceed ``max_faces``.  Returns the remaining sections."""
    if ctx.cfg.max_faces <= 0:
        return cut
    state = BudgetState.start(cut)
    drop_leaves(state, ctx)
    drop_covered_joints(state, ctx)
    merged = merge_joint_pairs(state, ctx)
    return state.remaining(reorder=merged)
