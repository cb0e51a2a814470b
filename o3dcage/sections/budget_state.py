"""The records the face budget works on: what it reads, and the sections it gives up.

A genus-0 coarse cage whose vertices are the quad corners has ``8 × sections - 4``
triangles (:func:`estimated_faces`); each leaf section given up closes its branch
with a tip pyramid, two faces more than that estimate.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from o3dcage.config import SectionsConfig
from o3dcage.records import NodeKind, Section
from o3dcage.sections.planned import CutSection, PlannedSection
from o3dcage.sections.tip_apex import TipApexes
from o3dcage.skeleton.paths import BranchPath


def estimated_faces(n_sections: int) -> int:
    """Triangles of a genus-0 coarse cage whose vertices are the corners of ``n_sections`` quads."""
    return max(8 * int(n_sections) - 4, 0)


@dataclass(frozen=True, eq=False, slots=True)
class BudgetContext:
    """What the face budget reads besides the sections.

    paths: the skeleton branches; degree: (q,) node degrees without absorbed
    branches; node_degree: (q,) the skeleton's own (leaf and junction ends of a
    tapered tube are judged on it, as :mod:`o3dcage.coarse.build` does);
    joint_arcs: the joints' arc positions per branch (None: no joints);
    recut: cuts a planned section from the mesh (None: no joint merges);
    tip: the tip apexes of the mesh (None: no tapered tubes).
    """

    paths: list[BranchPath]
    degree: np.ndarray
    node_degree: np.ndarray
    cfg: SectionsConfig
    joint_arcs: list[list[float]] | None
    recut: Callable[[PlannedSection], Section | None] | None
    tip: TipApexes | None

    def branch_joints(self, branch: int) -> list[float]:
        """The arc positions of the joints of ``branch``."""
        return self.joint_arcs[branch] if self.joint_arcs else []


@dataclass(frozen=True, eq=False, slots=True)
class BudgetState:
    """The cut sections and those the face budget gave up so far (containers updated in place).

    cut: every cut section (grows when two joint sections merge into a new one);
    by_branch: the indices into ``cut`` of each branch's sections; origins: (3,)
    float64 origin of every cut section; dropped: the sections given up;
    leaves: the leaf sections given up; steady: the joint and leaf sections (only
    they cover joints: the untangling after the budget may still drop arms and
    bends); gone_joints: the joint sections given up, in order; apexes: leaf
    section -> its tip apex (a mesh cut: once); pyramids: dropped tapered leaf
    section -> the (5, 3) corners of its tube (quad + apex).
    """

    cut: list[CutSection]
    by_branch: dict[int, list[int]]
    origins: list[np.ndarray]
    dropped: set[int]
    leaves: set[int]
    steady: set[int]
    gone_joints: list[int]
    apexes: dict[int, np.ndarray | None]
    pyramids: dict[int, np.ndarray]

    @staticmethod
    def start(cut: list[CutSection]) -> "BudgetState":
        """Nothing given up yet."""
        by_branch: dict[int, list[int]] = {}
        for k, c in enumerate(cut):
            if c.plan.branch >= 0:
                by_branch.setdefault(c.plan.branch, []).append(k)
        return BudgetState(
            cut=list(cut), by_branch=by_branch, origins=[np.asarray(c.section.origin) for c in cut],
            dropped=set(), leaves=set(),
            steady={k for k, c in enumerate(cut) if c.plan.kind in (NodeKind.JOINT, NodeKind.LEAF)},
            gone_joints=[], apexes={}, pyramids={},
        )

    def over_budget(self, max_faces: int) -> bool:
        """Whether the coarse cage on the remaining sections would exceed ``max_faces`` triangles."""
        return estimated_faces(len(self.cut) - len(self.dropped)) + 2 * len(self.leaves) > max_faces

    def alive(self, branch: int) -> list[int]:
        """The remaining sections of ``branch``, by arc length along it."""
        return sorted((k for k in self.by_branch[branch] if k not in self.dropped), key=lambda k: self.cut[k].plan.s)

    def origin_matrix(self) -> np.ndarray:
        """(k, 3) float64 origins of every cut section."""
        return np.array(self.origins).reshape(-1, 3)

    def add_merged(self, merged: CutSection, first: int, second: int) -> None:
        """Replace the joint sections ``first`` and ``second`` by ``merged``, which covers both."""
        self.cut.append(merged)
        self.origins.append(np.asarray(merged.section.origin))
        k_new = len(self.cut) - 1
        self.by_branch[merged.plan.branch].append(k_new)
        self.steady.add(k_new)
        self.dropped.update((first, second))
        self.gone_joints.extend([first, second])

    def remaining(self, reorder: bool) -> list[CutSection]:
        """The sections not given up; with ``reorder`` back in branch order, then by arc
        length (isolated nodes last)."""
        out = [(k, c) for k, c in enumerate(self.cut) if k not in self.dropped]
        if reorder:
            out.sort(key=lambda kc: (kc[1].plan.branch < 0, kc[1].plan.branch, kc[1].plan.s, kc[0]))
        return [c for _, c in out]
