"""Bend sections: where a branch leaves the straight line between two neighbouring
sections by more than ``bend_deviation × radius`` a section is added at the farthest
point (Douglas–Peucker), so curved limbs and skeleton cycles get tubes that follow them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.config import SectionsConfig
from o3dcage.sections.planned import BEND
from o3dcage.skeleton.paths import BranchPath, segment_projection

#: (arc position, kind) of a section along its branch while the branch is planned
ArcKind = tuple[float, object]


@dataclass(frozen=True, eq=False, slots=True)
class Spacing:
    """The minimum spacing of two sections at arc positions s1 and s2 of a branch:
    ``min_spacing ×`` the larger branch radius there."""

    path: BranchPath
    min_spacing: float

    def __call__(self, s1: float, s2: float) -> float:
        return self.min_spacing * float(max(self.path.radius_at(s1), self.path.radius_at(s2)))


def add_bends(
    path: BranchPath, plans: list[ArcKind], cfg: SectionsConfig, gap: Spacing, cyclic: bool, depth: int = 8
) -> list[ArcKind]:
    """Insert Douglas–Peucker sections where the branch bows away from the chord."""
    if cfg.bend_deviation <= 0 or len(plans) == 0:
        return plans
    L = path.length
    out = [plans[0]]
    pairs = list(zip(plans[:-1], plans[1:]))
    if cyclic:
        pairs.append((plans[-1], (plans[0][0] + L, plans[0][1])))
    for (s1, _), (s2, k2) in pairs:
        out.extend(_bend_split(path, s1, s2, cfg, gap, depth))
        if not (cyclic and s2 >= L):
            out.append((s2, k2))
    if cyclic:
        out = sorted(((s % L, k) for s, k in out), key=lambda x: x[0])
    return out


def _bend_split(
    path: BranchPath, s1: float, s2: float, cfg: SectionsConfig, gap: Spacing, depth: int
) -> list[ArcKind]:
    if depth <= 0 or s2 - s1 <= 0:
        return []
    L = path.length
    arcs = path.arc if not path.closed else np.concatenate([path.arc, path.arc[1:] + L])
    inside = arcs[(arcs > s1) & (arcs < s2)]
    if len(inside) == 0:
        return []
    a, b = path.point_at(s1), path.point_at(s2)
    pts = path.point_at(inside)
    _, dev = segment_projection(pts, a[None], b[None])
    i = int(np.argmax(dev[:, 0]))
    sm = float(inside[i])
    if dev[i, 0] <= max(cfg.bend_deviation * float(path.radius_at(sm)), cfg.bend_min_deviation):
        return []
    if sm - s1 < gap(s1, sm) or s2 - sm < gap(sm, s2):
        return []
    return (
        _bend_split(path, s1, sm, cfg, gap, depth - 1)
        + [(sm, BEND)]
        + _bend_split(path, sm, s2, cfg, gap, depth - 1)
    )
