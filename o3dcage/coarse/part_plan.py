"""Which tubes, junctions and caps the coarse cage is made of (before any is meshed).

The sections are located on the skeleton branches; consecutive sections of a
branch bound a tube, the extremal sections of the branches meeting at a branch
node (or a cluster of branch nodes joined by branches that carry no section)
bound a junction, and the extremal section at a leaf a cap.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.coarse.caps import pyramid_apex
from o3dcage.coarse.disjoint_sets import DisjointSets
from o3dcage.coarse.parts import Part
from o3dcage.records import NodeKind, Section, Shape, Skeleton
from o3dcage.sections.tip_apex import TipApexes
from o3dcage.skeleton.paths import BranchPath, branch_paths, locate, node_branch_index

#: the pyramid height (× the quad's smaller half-size) of caps that must be solid when ``cap_height = 0``
_CLOSED_CAP_HEIGHT = 0.5


@dataclass(frozen=True, order=True, slots=True)
class _BranchEnd:
    """The extremal section of a branch at one of its end nodes, and the side of its
    plane toward that node."""

    node: int
    section: int
    side: int


@dataclass(frozen=True, eq=False, slots=True)
class _PartPlanning:
    """What the part planning reads: the skeleton, its branches and node degrees (q,),
    the sections, each located section's side toward increasing arc (``inc``), the cap
    height and the tip apexes of the mesh (None without a shape)."""

    skeleton: Skeleton
    paths: list[BranchPath]
    degree: np.ndarray
    sections: tuple[Section, ...]
    inc: dict[int, int]
    cap_height: float
    tips: TipApexes | None

    @property
    def closed_height(self) -> float:
        """The pyramid height of caps that must be solid."""
        return self.cap_height if self.cap_height > 0 else _CLOSED_CAP_HEIGHT


def plan_parts(
    skeleton: Skeleton, sections: tuple[Section, ...], *, cap_height: float = 0.0, shape: Shape | None = None
) -> list[Part]:
    """The tubes, junctions and caps of the coarse cage, in a deterministic order.

    Order: tubes (by branch, then along it), junctions (by smallest branch
    node), caps (by leaf node), then the double caps of isolated sections.
    With ``shape``, a leaf branch whose last section stops short of its leaf
    (the section budget gave the leaf section up) is closed by a tip pyramid
    (:func:`o3dcage.sections.tip_apex.tip_apex`) instead of a flat cap; the part list is the same.
    """
    paths = branch_paths(skeleton)
    by_node = node_branch_index(paths, len(skeleton.nodes))
    degree = skeleton.degree
    on_branch: dict[int, list[tuple[float, int]]] = {}
    isolated: list[int] = []
    for i, sec in enumerate(sections):
        b, s, _ = locate(paths, by_node, int(sec.node), np.asarray(sec.origin))
        if b < 0:
            isolated.append(i)
        else:
            on_branch.setdefault(b, []).append((s, i))
    inc = _increasing_sides(paths, on_branch, sections)
    ctx = _PartPlanning(skeleton, paths, degree, sections, inc, cap_height, None if shape is None else TipApexes(shape))
    clusters = DisjointSets(int(n) for n in np.flatnonzero(degree >= 3))
    tubes, ends = _plan_tubes(ctx, on_branch, clusters)
    junctions, caps = _plan_junctions(ctx, ends, clusters)
    solid_borders = {i for p in tubes + junctions for i, _ in p.borders}
    cap_parts = [_cap(ctx, end, solid_borders) for end in sorted(caps)]
    cap_parts += [_isolated_cap(ctx, i) for i in isolated]
    return tubes + junctions + cap_parts


def _increasing_sides(
    paths: list[BranchPath], on_branch: dict[int, list[tuple[float, int]]], sections: tuple[Section, ...]
) -> dict[int, int]:
    """Side (+1 / -1) of each located section's plane toward increasing arc of its branch.

    From the branch tangent; where the plane is almost along the branch, from
    the position of the neighbouring section.  Sorts ``on_branch`` lists in place.
    """
    inc: dict[int, int] = {}
    for b, lst in on_branch.items():
        lst.sort()
        path = paths[b]
        for k, (s, i) in enumerate(lst):
            sec = sections[i]
            t = path.tangent_at(s, max(float(path.radius_at(s)), 1e-3))
            dot = float(np.dot(sec.normal, t))
            if abs(dot) < 0.2 and len(lst) > 1:
                j = lst[k + 1][1] if k + 1 < len(lst) else lst[k - 1][1]
                dot = float(np.dot(sections[j].origin - sec.origin, sec.normal)) * (1 if k + 1 < len(lst) else -1)
            inc[i] = 1 if dot >= 0 else -1
    return inc


def _plan_tubes(
    ctx: _PartPlanning, on_branch: dict[int, list[tuple[float, int]]], clusters: DisjointSets
) -> tuple[list[Part], list[_BranchEnd]]:
    """The tubes of every branch, and the branches' extremal sections at their end nodes.

    A branch without sections joins its two junction nodes into one cluster."""
    degree, sections, inc = ctx.degree, ctx.sections, ctx.inc
    tubes: list[Part] = []
    ends: list[_BranchEnd] = []
    for path in ctx.paths:
        lst = on_branch.get(path.index, [])
        cycle = path.closed and degree[path.start] == 2
        if not lst:
            if degree[path.start] >= 3 and degree[path.end] >= 3:
                clusters.union(path.start, path.end)
            continue
        leaf_ends = [n for n in (path.start, path.end) if degree[n] <= 1]
        if not cycle and len(lst) == 1 and len(leaf_ends) == 1 and sections[lst[0][1]].kind != NodeKind.LEAF:
            tube, end = _tapered_tube(ctx, path, lst[0][1], leaf_ends[0])
            tubes.append(tube)
            ends.append(end)
            continue
        pairs = list(zip(lst[:-1], lst[1:]))
        if cycle and len(lst) >= 2:
            pairs.append((lst[-1], lst[0]))
        for (_, i), (_, j) in pairs:
            pts = np.concatenate([sections[i].quad, sections[j].quad])
            tubes.append(Part("tube", pts, ((i, inc[i]), (j, -inc[j])), branch=path.index))
        if not cycle:
            ends.append(_BranchEnd(path.start, lst[0][1], -inc[lst[0][1]]))
            ends.append(_BranchEnd(path.end, lst[-1][1], inc[lst[-1][1]]))
    return tubes, ends


def _tapered_tube(ctx: _PartPlanning, path: BranchPath, i: int, leaf: int) -> tuple[Part, _BranchEnd]:
    """A leaf branch left with one section ``i`` (the face budget gave its leaf section
    up): one tapered tube from that quad to a tip apex, which is also the branch's cap;
    and the branch's end at its other node."""
    section = ctx.sections[i]
    side = -ctx.inc[i] if leaf == path.start else ctx.inc[i]
    tip = None
    if ctx.cap_height <= 0 and ctx.tips is not None:
        tip = ctx.tips(section, side, np.asarray(ctx.skeleton.nodes[leaf]))
    if tip is None:  # no shape, pyramid caps asked for, or no room for the tip apex
        tip = pyramid_apex(section, side, ctx.closed_height)
    tube = Part("tube", np.concatenate([section.quad, tip[None]]), ((i, side),),
                branch=path.index, nodes=(int(leaf),), apexes=(((i, side), tip),))
    other = path.end if leaf == path.start else path.start
    return tube, _BranchEnd(other, i, -side)


def _plan_junctions(
    ctx: _PartPlanning, ends: list[_BranchEnd], clusters: DisjointSets
) -> tuple[list[Part], list[_BranchEnd]]:
    """The junctions (one per cluster of branch nodes, by smallest node) and the
    branch ends that need a cap."""
    borders_of: dict[int, list[tuple[int, int]]] = {}
    nodes_of: dict[int, list[int]] = {}
    caps: list[_BranchEnd] = []
    for end in ends:
        if ctx.degree[end.node] >= 3:
            root = clusters.find(end.node)
            borders_of.setdefault(root, []).append((end.section, end.side))
            nodes_of.setdefault(root, []).append(end.node)
        else:
            caps.append(end)
    junctions = [_junction(ctx, borders_of[root], nodes_of[root]) for root in sorted(borders_of)]
    return junctions, caps


def _junction(ctx: _PartPlanning, cluster_borders: list[tuple[int, int]], cluster_nodes: list[int]) -> Part:
    """The junction spanned by the quads of a cluster; one quad only is closed like a
    leaf on every side the cluster lies."""
    sections = ctx.sections
    borders = tuple(dict.fromkeys(cluster_borders))  # unique, in order
    secs = list(dict.fromkeys(i for i, _ in borders))
    nodes = tuple(sorted(set(cluster_nodes)))
    center = np.asarray(ctx.skeleton.nodes)[list(nodes)].mean(axis=0)
    if len(secs) >= 2:
        pts = np.concatenate([sections[i].quad for i in secs])
        return Part("junction", pts, borders, nodes=nodes, center=center)
    i = secs[0]
    apexes = tuple(((i, side), pyramid_apex(sections[i], side, ctx.closed_height)) for _, side in borders)
    pts = np.concatenate([sections[i].quad] + [a[None] for _, a in apexes])
    return Part("junction", pts, borders, nodes=nodes, center=center, apexes=apexes)


def _cap(ctx: _PartPlanning, end: _BranchEnd, solid_borders: set[int]) -> Part:
    """The cap at a leaf end: a tip pyramid to the mesh's tip apex, a flat cap (the quad
    closes its tube), or a pyramid cap (``cap_height > 0``, or nothing solid behind)."""
    node, i, side = end.node, end.section, end.side
    section = ctx.sections[i]
    tip = None
    if ctx.cap_height <= 0 and i in solid_borders and ctx.tips is not None:
        tip = ctx.tips(section, side, np.asarray(ctx.skeleton.nodes[node]))
    if tip is not None:
        return Part("cap", np.concatenate([section.quad, tip[None]]), ((i, side),), nodes=(node,),
                    apexes=(((i, side), tip),))
    if ctx.cap_height <= 0 and i in solid_borders:
        return Part("cap", np.array(section.quad), ((i, side),), nodes=(node,), flat=True)
    apex = pyramid_apex(section, side, ctx.closed_height)
    return Part("cap", np.concatenate([section.quad, apex[None]]), ((i, side),), nodes=(node,),
                apexes=(((i, side), apex),))


def _isolated_cap(ctx: _PartPlanning, i: int) -> Part:
    """The double cap of a section on no branch: a pyramid on each side of its quad."""
    section = ctx.sections[i]
    apexes = tuple(((i, side), pyramid_apex(section, side, ctx.closed_height)) for side in (1, -1))
    pts = np.concatenate([section.quad] + [a[None] for _, a in apexes])
    return Part("cap", pts, ((i, 1), (i, -1)), nodes=(int(section.node),), apexes=apexes)
