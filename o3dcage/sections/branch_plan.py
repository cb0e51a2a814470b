"""Where the sections of one skeleton branch go (see :mod:`o3dcage.sections.cut`).

A branch runs between two leaf / branch nodes.  Its end sections sit at its
leaves and just outside its junction balls (moved out of the junction body by
an arm walk, replaced by a joint inside the junction zone); its joints get
sections in between, two joints closer than the spacing sharing one; a branch
too short for its end sections gets a short tube; bends add sections where the
branch leaves the chord.  A cycle gets at least three sections.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Literal

import numpy as np

from o3dcage.config import SectionsConfig
from o3dcage.records import NodeKind
from o3dcage.sections.bends import ArcKind, Spacing, add_bends
from o3dcage.sections.planned import FILL, PlannedSection
from o3dcage.skeleton.paths import BranchPath

#: what a branch end is, from its effective degree: a leaf (1), passed through (2), a junction (>= 3)
EndType = Literal["leaf", "pass", "junction"]
#: ``arm_fit(path, s, direction, limit) -> s'``: a junction arm section moved out of the junction body
ArmFit = Callable[[BranchPath, float, int, float], float]


@dataclass(frozen=True, slots=True)
class _End:
    """The end section of a branch at one of its ends: arc position (None: no end
    section there), kind, and whether it is a joint's section."""

    s: float | None
    kind: object
    joint: bool = False


#: the end sections of a branch at its start and at its end
_Ends = tuple[_End, _End]


def plan_branch(
    path: BranchPath,
    degree: np.ndarray,
    radii: np.ndarray,
    joint_s: list[float],
    cfg: SectionsConfig,
    arm_fit: ArmFit | None = None,
    original_degree: np.ndarray | None = None,
) -> list[PlannedSection]:
    """Arc positions and kinds of the sections of one branch (see module docstring).

    ``degree`` (q,) is the effective degree (after leaf pruning): an end of
    degree 1 is a leaf, >= 3 a junction, 2 a junction that lost its other arms
    and is passed through (no end section there).  radii: (q,) node radii;
    joint_s: the sorted arc positions of the branch's joints.  ``arm_fit``
    moves a junction arm section outward until its cross-section is the
    branch's own (None: no move).
    """
    L = path.length
    gap = Spacing(path, cfg.min_spacing)
    node_degree = original_degree if original_degree is not None else degree
    if path.closed and node_degree[path.start] == 2:
        return _plan_cycle(path, joint_s, cfg, gap, node_degree)
    t0, t1 = _end_type(degree, path.start), _end_type(degree, path.end)
    if t0 == "leaf" and t1 == "leaf" and L < gap(0.0, L):
        return [PlannedSection(path.index, 0.5 * L, NodeKind.LEAF, path.nearest_node(0.5 * L, node_degree))]
    ends = _initial_ends(path, radii, cfg, t0, t1)
    ends = _junction_ends(path, radii, joint_s, cfg, gap, arm_fit, (t0, t1), ends)
    ends = _arms_off_leaves(path, cfg, gap, (t0, t1), ends)
    ends = _arms_onto_near_joints(joint_s, gap, ends)
    short = _short_tube_ends(path, radii, cfg, gap, (t0, t1), ends)
    if short is None:
        return []
    first, last = short
    interior, lo, hi = _interior_joints(joint_s, short, cfg, gap)
    arcs: list[ArcKind] = (
        ([(lo, first.kind)] if first.s is not None else [])
        + [(s, NodeKind.JOINT) for s in interior]
        + ([(hi, last.kind)] if last.s is not None else [])
    )
    if len(arcs) >= 2:
        arcs = add_bends(path, arcs, cfg, gap, cyclic=False)
    return _with_nodes(path, arcs, node_degree)


def _cyc_dist(a: float, b: float, L: float) -> float:
    d = abs(a - b) % L if L > 0 else 0.0
    return min(d, L - d)


def _plan_cycle(
    path: BranchPath, joint_s: list[float], cfg: SectionsConfig, gap: Spacing, node_degree: np.ndarray
) -> list[PlannedSection]:
    """The sections of a cycle: its joints (spaced), filled up to three, and its bends."""
    L = path.length
    interior: list[float] = []
    for s in joint_s:
        if all(_cyc_dist(s, k, L) >= gap(s, k) for k in interior):
            interior.append(s)
    # a cycle needs at least three sections, or its tubes would fill the hole
    if len(interior) == 0:
        interior = [0.0, L / 3.0, 2.0 * L / 3.0]
    elif len(interior) == 1:
        interior = [interior[0], interior[0] + L / 3.0, interior[0] + 2.0 * L / 3.0]
    elif len(interior) == 2:
        a, b = sorted(interior)
        interior = [a, b, 0.5 * (a + b) if b - a >= L - (b - a) else 0.5 * (b + a + L)]
    plans = sorted(
        ((s % L if L > 0 else 0.0, NodeKind.JOINT if s in joint_s else FILL) for s in interior),
        key=lambda x: x[0],
    )
    plans = add_bends(path, plans, cfg, gap, cyclic=True)
    return [PlannedSection(path.index, s, k, path.nearest_node(s, node_degree)) for s, k in plans]


def _end_type(degree: np.ndarray, node: int) -> EndType:
    return "leaf" if degree[node] <= 1 else ("pass" if degree[node] == 2 else "junction")


def _initial_ends(
    path: BranchPath, radii: np.ndarray, cfg: SectionsConfig, t0: EndType, t1: EndType
) -> _Ends:
    """A leaf section at each leaf, a junction arm section ``junction_scale ×`` the
    junction's radius out of each junction, nothing at an end passed through."""
    L = path.length
    first = last = _End(None, None)
    if t0 == "leaf":
        first = _End(0.0, NodeKind.LEAF)
    elif t0 == "junction":
        first = _End(cfg.junction_scale * float(radii[path.start]), NodeKind.JUNCTION_ARM)
    if t1 == "leaf":
        last = _End(L, NodeKind.LEAF)
    elif t1 == "junction":
        last = _End(L - cfg.junction_scale * float(radii[path.end]), NodeKind.JUNCTION_ARM)
    return first, last


def _junction_ends(
    path: BranchPath, radii: np.ndarray, joint_s: list[float], cfg: SectionsConfig, gap: Spacing,
    arm_fit: ArmFit | None, types: tuple[EndType, EndType], ends: _Ends,
) -> _Ends:
    """Joints inside a junction ball (or within its spacing of the arm plane): the
    one nearest the junction becomes its boundary (the others stay as joints along
    the branch); otherwise the arm walks out of the junction body, but never past
    the next joint."""
    L = path.length
    t0, t1 = types
    first, last = ends
    if t0 == "junction":
        arm_gap = cfg.min_spacing * float(radii[path.start])
        zone = [j for j in joint_s if j < first.s + arm_gap]
        if zone:
            first = _End(min(zone), NodeKind.JOINT, True)
        elif arm_fit is not None:
            limit = L - gap(L, L) if t1 == "leaf" else 0.5 * L
            first = replace(first, s=arm_fit(path, first.s, 1, min([limit] + [j - gap(j, j) for j in joint_s])))
    if t1 == "junction":
        arm_gap = cfg.min_spacing * float(radii[path.end])
        zone = [j for j in joint_s if j > last.s - arm_gap and not (first.joint and j <= first.s)]
        if zone:
            last = _End(max(zone), NodeKind.JOINT, True)
        elif arm_fit is not None:
            limit = gap(0.0, 0.0) if t0 == "leaf" else 0.5 * L
            last = replace(last, s=arm_fit(path, last.s, -1, max([limit] + [j + gap(j, j) for j in joint_s])))
    return first, last


def _arms_off_leaves(
    path: BranchPath, cfg: SectionsConfig, gap: Spacing, types: tuple[EndType, EndType], ends: _Ends
) -> _Ends:
    """A junction arm keeps at least one gap from a leaf section; on a leaf branch
    too short for that the two sections make one short tube at the tip (the arm
    never closer to the junction than ``1 - short_tube_fraction`` of the branch)."""
    L = path.length
    t0, t1 = types
    first, last = ends
    if t0 == "junction" and t1 == "leaf" and not first.joint:
        first = replace(first, s=min(first.s, max(L - gap(first.s, L), (1.0 - cfg.short_tube_fraction) * L)))
    if t1 == "junction" and t0 == "leaf" and not last.joint:
        last = replace(last, s=max(last.s, min(gap(0.0, last.s), cfg.short_tube_fraction * L)))
    return first, last


def _arms_onto_near_joints(joint_s: list[float], gap: Spacing, ends: _Ends) -> _Ends:
    """A joint within one gap of an arm section (just beyond where the walk stopped) replaces it."""
    first, last = ends
    if first.kind == NodeKind.JUNCTION_ARM:
        near = [j for j in joint_s if abs(j - first.s) < gap(j, first.s)]
        if near:
            first = _End(near[0], NodeKind.JOINT, True)
    if last.kind == NodeKind.JUNCTION_ARM:
        near = [j for j in joint_s if abs(j - last.s) < gap(j, last.s) and not (first.joint and j <= first.s)]
        if near:
            last = _End(near[-1], NodeKind.JOINT, True)
    return first, last


def _short_tube(path: BranchPath, mid: float, cfg: SectionsConfig) -> tuple[float, float]:
    """(lo, hi) arc range of a short tube ``short_tube_length ×`` the radius long about
    ``mid`` (at most ``short_tube_fraction`` of the branch, kept inside it)."""
    L = path.length
    half = min(0.5 * cfg.short_tube_length * float(path.radius_at(mid)), 0.5 * cfg.short_tube_fraction * L)
    mid = min(max(mid, half), L - half)
    return mid - half, mid + half


def _short_tube_ends(
    path: BranchPath, radii: np.ndarray, cfg: SectionsConfig, gap: Spacing, types: tuple[EndType, EndType],
    ends: _Ends,
) -> _Ends | None:
    """The end sections of a link between two junctions too short for two arm
    sections: one short tube, centred where the two junction balls meet, or on its
    joint when a joint took the place of one arm section and left no room for the
    other beyond it.  None when the branch gets no section (its two end sections
    met, and no joint needs one)."""
    L = path.length
    t0, t1 = types
    first, last = ends
    both_junctions = t0 == "junction" and t1 == "junction"
    lo = first.s if first.s is not None else -np.inf
    hi = last.s if last.s is not None else np.inf
    if both_junctions and not (first.joint or last.joint) and hi - lo < gap(lo, hi):
        r0, r1 = float(radii[path.start]), float(radii[path.end])
        mid = L * r0 / max(r0 + r1, 1e-12) if hi < lo else 0.5 * (lo + hi)
        lo, hi = _short_tube(path, mid, cfg)
        first, last = replace(first, s=lo), replace(last, s=hi)
    if first.s is not None and last.s is not None and hi - lo <= 1e-9 * max(L, 1e-12):
        if not (both_junctions and (first.joint or last.joint)):
            return None
        # a joint on a link between two junctions, with no room for an arm section beyond
        # it: one short tube around the joint (else the link had no section and the two
        # junctions became one, the joint without a section); both stand for the joint,
        # neither sits on it
        lo, hi = _short_tube(path, lo if first.joint else hi, cfg)
        first, last = replace(first, s=lo, joint=False), replace(last, s=hi, joint=False)
    return first, last


def _interior_joints(
    joint_s: list[float], ends: _Ends, cfg: SectionsConfig, gap: Spacing
) -> tuple[list[float], float, float]:
    """(the joint sections between the end sections, lo, hi: the end sections' arc positions).

    A joint next to an end section (or inside a junction ball behind it) gets no
    section of its own; a joint end section stands for it too when halfway between
    them covers both (and the end section moves there).  A joint closer than the
    spacing to the previous joint section shares one halfway between the joints it
    stands for, when that lies within ``joint_cover`` of each (a predictor's doubled
    joint, or knee and ankle of a short leg)."""
    first, last = ends
    has_lo, has_hi = first.s is not None, last.s is not None
    lo = first.s if has_lo else -np.inf
    hi = last.s if has_hi else np.inf
    interior: list[float] = []
    covers: list[list[float]] = []  # the joints each interior section stands for
    lo_joint, hi_joint = (lo if first.joint else None), (hi if last.joint else None)
    for s in joint_s:
        if s == lo_joint or s == hi_joint:
            continue
        if has_lo and s - lo < gap(s, lo):
            if lo_joint is not None and lo == lo_joint and s - lo_joint <= 2.0 * cfg.joint_cover:
                mid = 0.5 * (lo_joint + s)
                if not has_hi or hi - mid >= gap(mid, hi):
                    lo = mid
            continue
        if has_hi and hi - s < gap(s, hi):
            if hi_joint is not None and hi == hi_joint and hi_joint - s <= 2.0 * cfg.joint_cover:
                mid = 0.5 * (s + hi_joint)
                before = interior[-1] if interior else (lo if has_lo else None)
                if before is None or mid - before >= gap(mid, before):
                    hi = mid
            continue
        if s < lo or s > hi:
            continue
        if interior and s - interior[-1] < gap(s, interior[-1]):
            group = covers[-1] + [s]
            mid = 0.5 * (group[0] + group[-1])
            before = interior[-2] if len(interior) > 1 else (lo if has_lo else None)
            if group[-1] - group[0] <= 2.0 * cfg.joint_cover and (before is None or mid - before >= gap(mid, before)):
                interior[-1], covers[-1] = mid, group
            continue
        interior.append(s)
        covers.append([s])
    return interior, lo, hi


def _with_nodes(path: BranchPath, arcs: list[ArcKind], node_degree: np.ndarray) -> list[PlannedSection]:
    """Planned sections at the arc positions: a leaf section at a branch end on its
    leaf node, the others on the nearest skeleton node."""
    L = path.length
    out = []
    for i, (s, k) in enumerate(arcs):
        if i == 0 and k == NodeKind.LEAF and s == 0.0:
            node = path.start
        elif i == len(arcs) - 1 and k == NodeKind.LEAF and s == L:
            node = path.end
        else:
            node = path.nearest_node(s, node_degree)
        out.append(PlannedSection(path.index, float(s), k, node))
    return out
