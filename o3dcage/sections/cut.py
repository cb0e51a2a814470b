"""Cutting planes and quad cross-sections (reference paper Sec. 3.2–3.3).

Where the planes go, per skeleton branch (a path between leaf / branch nodes):

- **leaf nodes**: a plane through the leaf, normal = branch direction there;
- **joints**: each joint is snapped to the nearest point of the skeleton (on a
  node or inside an edge) and gets a plane there, normal = branch direction;
- **branch nodes (junctions)**: one plane per incident branch, *just outside
  the junction ball*: ``junction_scale × radius`` along that branch from the
  branch node.  The paper instead cuts once through the branch node with the
  minimum-variance principal direction of the k unit tangents; for the
  common planar junctions (a T-pose chest: up, down, left, right) that
  direction is the normal of the plane of the tangents, and the plane then
  slices lengthwise through every limb meeting there, so "the contour loop
  around the node" becomes the whole silhouette.  Per-branch arm planes are
  well defined for every junction and give the junction hull of
  :mod:`o3dcage.coarse.build` one quad per incident branch.  The junction ball
  (radius = the node's skeleton radius) can be much thinner than the
  junction's body in other directions (a torso is wider than deep), so an arm
  plane is moved further out along its branch, in half-radius steps, until
  its quad's half-diagonal is at most ``arm_ratio ×`` that of the branch's own
  cross-section (the smaller of the quads four radii further out and at the
  end of the search: the next joint or mid-branch) — the first plane whose contour is the
  branch's own rather than a slice of the junction body; it never walks
  past a joint.  A joint inside the junction ball or within ``min_spacing``
  of the arm plane replaces the arm section (the joint nearest to the
  junction becomes its boundary; the others stay joints along the branch);
- **bends**: where a branch leaves the straight line between two neighbouring
  sections by more than ``bend_deviation × radius`` a section is added at the
  farthest point (Douglas–Peucker), so curved limbs without predicted joints
  and skeleton cycles still get tubes that follow them (kind ``BEND``; so are
  the fillers that give a joint-free cycle its three sections).

Sections whose quads cross a neighbour's quad (the next one along the
branch, or another boundary quad of the same junction) are dropped one at a
time, lowest rank first: bends, then junction arms (the next section along the
branch becomes the junction boundary); leaves and joints are always kept, and
a branch keeps two sections (a cycle three).  Sections closer than
``min_spacing × radius`` merge (leaf and junction sections win over joints,
joints over bends); two joints that close share one section halfway between
them when it lies within ``joint_cover`` of both (a joint section ending a
branch at a junction included), so neither loses its section.

One tube per branch.  Every branch of the skeleton keeps at least two
sections (or, under the face budget, a leaf branch one section and a tip
apex), so :mod:`o3dcage.coarse.build` gives it a tube.  A leaf branch too short
for its junction-arm section gets a *short tube* at its tip (the arm section
moves out to at most one gap before the leaf, never closer to the junction than
``1 - short_tube_fraction`` of the branch); a branch between two junctions
whose arm sections would meet (a link no longer than the junctions are thick)
gets one short tube ``short_tube_length ×`` the radius long, centred where the
two junction balls meet — or on its joint, when a joint inside a junction zone
took the place of one arm section and left no room for the other beyond it.
Only ``min_leaf_length > 0`` (off by default) absorbs joint-free leaf
branches into their junction, for skeletons that resolve more than the cage
should (fingers of a full-body scan).

Face budget.  A genus-0 coarse cage whose vertices are the quad corners has
``8 × sections - 4`` triangles (:func:`estimated_faces`).  While that exceeds
``max_faces`` (default 150: the T-pose acceptance bound; the reference paper
averages 156) the bend sections are given up, then leaf sections of branches
that keep a tube without them and whose previous section lies within
``leaf_drop_ratio`` of its quad half-sizes (:func:`_drop_leaf_sections`;
mirror-image limbs go together); the coarse cage closes such a branch with a
tip pyramid (one vertex instead of four).  A leaf branch left with its
junction section only becomes one *tapered tube* from that quad to the tip
apex; its leaf section goes only when the mesh gives the tip an apex
(:func:`o3dcage.sections.tip_apex.tip_apex`) at least a quarter of the quad's
half-size outside the hulls the other parts will roughly fill (consecutive
quads of the other branches, the quads around each junction), so the tube
keeps faces of its own.  Then joint sections that another
joint or leaf section of their branch covers (origins within
``joint_cover``, the acceptance distance 0.05: every joint given up still has
a section that close); then two neighbouring joint sections of a branch
within ``2 × joint_cover`` of each other become one halfway between them
along the branch, when that one covers both (a predictor's doubled joint).
The two
sections of every branch and every uncovered joint are never given up, so a
skeleton with many branches or joints stays over budget.

The cross-section of a plane is the contour loop of the plane–mesh
intersection that surrounds the section's origin (:func:`slicing.loop_around`);
its quad is the SVD-aligned bounding rectangle of the loop points
(:func:`slicing.fit_quad`), so every contour point lies inside the quad.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from o3dcage.config import SectionsConfig
from o3dcage.errors import StageError
from o3dcage.geometry.hull_depth import hull_depth
from o3dcage.records import Joints, NodeKind, Section, Shape, Skeleton
from o3dcage.skeleton.paths import BranchPath, branch_paths, segment_projection
from o3dcage.geometry.slicing import fit_quad, loop_around
from o3dcage.sections.tip_apex import TipApexes


#: planning-only kinds: sections added for bends / to split a cycle (both reported as BEND)
_BEND = "bend"
_FILL = "fill"
#: which section of two crossing ones is dropped first (lowest rank)
_RANK = {_BEND: 0, _FILL: 0, NodeKind.JUNCTION_ARM: 1, NodeKind.JOINT: 2, NodeKind.LEAF: 3}


@dataclass(frozen=True, slots=True)
class _Plan:
    """A planned section: branch (or -1 for an isolated node), arc position, kind, node.

    ``kind`` is a NodeKind or one of the planning-only kinds ``_BEND`` / ``_FILL``.
    """

    branch: int
    s: float
    kind: object
    node: int

    @property
    def node_kind(self) -> NodeKind:
        return NodeKind.BEND if self.kind in (_BEND, _FILL) else NodeKind(self.kind)


def cut_sections(shape: Shape, skeleton: Skeleton, joints: Joints, cfg: SectionsConfig) -> tuple[Section, ...]:
    """Cutting planes with their fitted quads, all in unit space.

    shape: the mesh; skeleton: curve skeleton (nodes (q, 3), radii (q,));
    joints: joint centres (j, 3) (may be empty; snapped onto the skeleton).
    Returns the sections ordered by branch (``Skeleton.branches`` order), then
    by arc length along it; sections of isolated skeleton nodes come last.
    Raises :class:`StageError` when no plane meets the mesh.
    """
    _check_cfg(cfg)
    if len(skeleton.nodes) == 0:
        raise StageError("sections", "the skeleton has no nodes")
    paths = branch_paths(skeleton)
    degree = skeleton.degree
    joint_arcs = _snap_joints(paths, joints.centers, len(skeleton.nodes))
    plans: list[_Plan] = []
    vertices = np.asarray(shape.vertices)
    faces = np.asarray(shape.faces)

    def arm_fit(path: BranchPath, s0: float, direction: int, limit: float) -> float:
        return _walk_arm(vertices, faces, path, s0, direction, limit, cfg)

    absorbed, eff, plan_cfg = _fit_budget(paths, degree, skeleton.radii, joint_arcs, cfg)
    for path in paths:
        if path.index not in absorbed:
            plans.extend(
                _plan_branch(path, eff, skeleton.radii, joint_arcs[path.index], plan_cfg, arm_fit, original_degree=degree)
            )
    for node in np.flatnonzero(degree == 0).tolist():
        plans.append(_Plan(-1, 0.0, NodeKind.LEAF, int(node)))
    cut: list[tuple[_Plan, Section]] = []
    for plan in plans:
        section = _cut(vertices, faces, skeleton, paths, plan, cfg)
        if section is not None:
            cut.append((plan, section))
    cut = _drop_leaf_sections(cut, paths, eff, cfg, joint_arcs,
                              recut=lambda plan: _cut(vertices, faces, skeleton, paths, plan, cfg), node_degree=degree,
                              tip=TipApexes(shape))
    cut = _untangle(cut, paths, degree)
    sections = [sec for _, sec in cut]
    if not sections:
        raise StageError(
            "sections",
            f"none of the {len(plans)} cutting planes meets the mesh around the skeleton",
            planes=len(plans),
            skeleton_nodes=int(len(skeleton.nodes)),
        )
    return tuple(sections)


def _check_cfg(cfg: SectionsConfig) -> None:
    checks = [
        (cfg.min_spacing >= 0, f"sections.min_spacing must be >= 0, got {cfg.min_spacing}"),
        (cfg.junction_scale > 0, f"sections.junction_scale must be > 0, got {cfg.junction_scale}"),
        (cfg.bend_deviation >= 0, f"sections.bend_deviation must be >= 0, got {cfg.bend_deviation}"),
        (cfg.tangent_window > 0, f"sections.tangent_window must be > 0, got {cfg.tangent_window}"),
        (cfg.min_quad_half >= 0, f"sections.min_quad_half must be >= 0, got {cfg.min_quad_half}"),
    ]
    for ok, message in checks:
        if not ok:
            from o3dcage.errors import ConfigError

            raise ConfigError(message)


def _snap_joints(paths: list[BranchPath], centers: np.ndarray, n_nodes: int) -> list[list[float]]:
    """Arc positions of the joints on each branch (nearest point of any skeleton edge).

    centers: (j, 3). Returns one list of arc positions per branch.  A joint
    whose nearest point is a node shared by several branches (a branch node)
    is put on each of them at arc 0 / length, where the junction rules drop it.
    """
    out: list[list[float]] = [[] for _ in paths]
    if len(centers) == 0 or not paths:
        return out
    seg_a = np.concatenate([p.points[:-1] for p in paths])
    seg_b = np.concatenate([p.points[1:] for p in paths])
    seg_branch = np.concatenate([np.full(len(p.points) - 1, p.index) for p in paths])
    seg_s0 = np.concatenate([p.arc[:-1] for p in paths])
    seg_len = np.concatenate([np.diff(p.arc) for p in paths])
    t, dist = segment_projection(np.asarray(centers, dtype=np.float64), seg_a, seg_b)
    best = np.argmin(dist, axis=1)
    for j, e in enumerate(best.tolist()):
        out[int(seg_branch[e])].append(float(seg_s0[e] + t[j, e] * seg_len[e]))
    return [sorted(a) for a in out]


def _prune_leaves(paths: list[BranchPath], degree: np.ndarray, joint_arcs: list[list[float]], cfg: SectionsConfig):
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


def _fit_budget(paths, degree, radii, joint_arcs, cfg: SectionsConfig):
    """Leaf pruning, then the first step of the face budget (bends).

    When a genus-0 cage on the planned sections would exceed ``max_faces``
    triangles the bend sections are given up (the bend rule is switched off);
    the count uses plans without the (costly) arm walk, which changes where
    sections go, not how many.  Every branch keeps its end sections and every
    joint its section.  Returns (absorbed branches, effective degree, the
    config the final plan uses).
    """
    absorbed, eff = _prune_leaves(paths, degree, joint_arcs, cfg)
    if cfg.max_faces <= 0 or cfg.bend_deviation <= 0:
        return absorbed, eff, cfg
    count = sum(
        len(_plan_branch(p, eff, radii, joint_arcs[p.index], cfg, None, original_degree=degree))
        for p in paths
        if p.index not in absorbed
    ) + int(np.count_nonzero(degree == 0))
    if estimated_faces(count) <= cfg.max_faces:
        return absorbed, eff, cfg
    return absorbed, eff, replace(cfg, bend_deviation=0.0)


def estimated_faces(n_sections: int) -> int:
    """Triangles of a genus-0 coarse cage whose vertices are the corners of ``n_sections`` quads."""
    return max(8 * int(n_sections) - 4, 0)


def _drop_leaf_sections(
    cut: list[tuple[_Plan, Section]], paths: list[BranchPath], degree: np.ndarray, cfg: SectionsConfig,
    joint_arcs: list[list[float]] | None = None, recut=None, node_degree: np.ndarray | None = None,
    tip=None,
) -> list[tuple[_Plan, Section]]:
    """Give up leaf sections while the estimated coarse faces exceed ``max_faces``.

    Candidates: the leaf section of a branch that keeps at least two other
    sections (its tube stays; :mod:`o3dcage.coarse.build` closes the branch with a
    tip pyramid over the last one), or of a leaf branch whose one other
    section is its junction's (``tip`` given: the branch becomes one tapered
    tube, when ``tip`` (section, side, leaf) -> apex | None finds an apex that
    clears the hulls of the other parts, see ``tapered_ok``), whose neighbouring section is at most
    ``leaf_drop_ratio`` times that section's quad half-size away, and whose
    tip beyond it stays within that half-size of its axis (straight, so the
    pyramid follows it); never a leaf section that stands for a joint merged
    into it (a joint between it and its neighbour, ``joint_arcs`` per branch).  The leaf
    nearest to its neighbour (distance over half-size) goes first, together
    with every candidate within 15 % of that ratio, so mirror-image limbs are
    treated alike (the ratio comes from the mesh contours, which a slightly
    asymmetric skeleton hardly changes); the best ratio is that of the best
    candidate that passes its tip test.  ``degree``: node degrees without
    absorbed branches; ``node_degree``: the skeleton's own (leaf and junction
    ends of a tapered tube are judged on it, as :mod:`o3dcage.coarse.build` does).
    Returns the remaining sections.
    """
    if cfg.max_faces <= 0:
        return cut
    by_branch: dict[int, list[int]] = {}
    for k, (plan, _) in enumerate(cut):
        if plan.branch >= 0:
            by_branch.setdefault(plan.branch, []).append(k)

    def half(sec: Section) -> float:
        return max(sec.half_size, 1e-6)

    own_degree = degree if node_degree is None else node_degree
    apexes: dict[int, np.ndarray | None] = {}  # leaf section k -> its tip apex (a mesh cut: once)
    pyramids: dict[int, np.ndarray] = {}  # dropped tapered leaf k -> corners of its tube (quad + apex)

    def tapered_ok(b: int, k: int, nb: int) -> bool:
        """Whether leaf section k of branch b (whose one other section is nb, at its junction)
        can go: the tip has an apex (:func:`o3dcage.sections.tip_apex.tip_apex`) that stands clear,
        by a quarter of nb's half-size, of the hulls the other parts of the coarse cage
        will roughly fill (each pair of consecutive quads of another branch, the quads
        around every junction node, the tapered tubes given up before), so the tapered
        tube of :mod:`o3dcage.coarse.build` keeps faces of its own.  The hulls are those of this
        round (they change as sections go)."""
        path, plan, other = paths[b], cut[k][0], cut[nb][1]
        if k not in apexes:
            leaf = path.point_at(plan.s)
            side = 1 if float((leaf - np.asarray(other.origin)) @ np.asarray(other.normal)) >= 0 else -1
            apexes[k] = tip(other, side, leaf)
        apex = apexes[k]
        if apex is None:
            return False
        margin = 0.25 * half(other)
        if any(_near_hull(apex, pts, margin) for pts in part_hulls(b)):
            return False
        pyramids[k] = np.concatenate([np.asarray(other.quad), apex[None]])
        return True

    def part_hulls(skip: int):
        """Corner sets (m, 3) of the parts other than branch ``skip``'s own: consecutive
        quads of every other branch, the nearest quads of the branches at each node, and
        the tapered tubes of the leaf sections given up so far."""
        ends: dict[int, list[np.ndarray]] = {}
        for b2, ks in by_branch.items():
            alive2 = sorted((j for j in ks if j not in dropped), key=lambda j: cut[j][0].s)
            quads = [np.asarray(cut[j][1].quad) for j in alive2]
            if b2 != skip:
                pairs = list(zip(quads[:-1], quads[1:])) + ([(quads[-1], quads[0])] if paths[b2].closed else [])
                for qa, qb in pairs:
                    yield np.concatenate([qa, qb])
                for j in ks:
                    if j in dropped and j in pyramids:
                        yield pyramids[j]
            if quads and not paths[b2].closed:
                ends.setdefault(paths[b2].start, []).append(quads[0])
                ends.setdefault(paths[b2].end, []).append(quads[-1])
        for node, quads in ends.items():
            if own_degree[node] >= 3 and len(quads) >= 2:
                yield np.concatenate(quads)

    dropped: set[int] = set()
    leaves_dropped = 0  # each closes its branch with a tip pyramid: 2 faces more than the estimate

    def over_budget() -> bool:
        return estimated_faces(len(cut) - len(dropped)) + 2 * leaves_dropped > cfg.max_faces

    while over_budget():
        cands: list[tuple[float, int, tuple[int, int] | None]] = []
        for b, ks in by_branch.items():
            path = paths[b]
            if path.closed:
                continue
            alive = sorted((k for k in ks if k not in dropped), key=lambda k: cut[k][0].s)
            # a branch keeps a tube: two more sections, or one more (its junction's) and a tip apex
            ends = sorted(int(own_degree[n]) for n in (path.start, path.end))
            tapered = len(alive) == 2 and tip is not None and ends[0] <= 1 and ends[1] >= 3
            if len(alive) < 3 and not tapered:
                continue
            for k, nb in ((alive[0], alive[1]), (alive[-1], alive[-2])):
                plan, sec = cut[k]
                at_leaf = (plan.s <= 0.0 and degree[path.start] <= 1) or (plan.s >= path.length and degree[path.end] <= 1)
                s_nb = cut[nb][0].s
                between = [j for j in (joint_arcs[b] if joint_arcs else []) if min(s_nb, plan.s) < j < max(s_nb, plan.s)
                           and abs(j - s_nb) > 1e-9]
                if plan.kind == NodeKind.LEAF and at_leaf and not between:  # no joint the leaf section stands for
                    other = cut[nb][1]
                    ratio = float(np.linalg.norm(np.asarray(sec.origin) - np.asarray(other.origin))) / half(other)
                    if ratio > cfg.leaf_drop_ratio or not _straight_tip(path, cut[nb][0].s, plan.s, other, 2.0 * half(other)):
                        continue
                    cands.append((ratio, k, (b, nb) if tapered else None))
        # the tip test of a tapered tube (a mesh cut) only for the candidates that would go
        group: set[int] = set()
        best = np.inf
        for ratio, k, bn in sorted(cands, key=lambda c: (c[0], c[1])):
            if ratio > 1.15 * best + 1e-12:
                break
            if bn is not None and not tapered_ok(bn[0], k, bn[1]):
                continue
            best = min(best, ratio)
            group.add(k)
        if not group:
            break
        dropped.update(group)
        leaves_dropped += len(group)
    # still over budget: joints that another section of their branch already
    # covers (origin within joint_cover) are given up, nearest first; a joint
    # goes only while every joint given up keeps a section that close
    origins = np.array([np.asarray(sec.origin) for _, sec in cut]).reshape(-1, 3)
    gone_joints: list[int] = []

    # only joints and leaves cover: the untangling after this may still drop arms and bends
    steady = {k for k, (plan, _) in enumerate(cut) if plan.kind in (NodeKind.JOINT, NodeKind.LEAF)}

    def covered(alive_set: set[int], joints_: list[int]) -> bool:
        idx = np.fromiter(alive_set & steady, dtype=np.int64)
        if len(idx) == 0:
            return False
        d = np.linalg.norm(origins[joints_][:, None] - origins[idx][None], axis=2).min(axis=1)
        return bool(np.all(d <= cfg.joint_cover))

    def inner_sections(min_open: int):
        """(alive, inner) section indices per branch with at least ``min_open`` sections left
        (a cycle one more): all of them along the branch, and those that are not its ends."""
        for b, ks in by_branch.items():
            alive = sorted((k for k in ks if k not in dropped), key=lambda k: cut[k][0].s)
            if len(alive) >= min_open + int(paths[b].closed):
                yield alive, (alive if paths[b].closed else alive[1:-1])

    while cfg.joint_cover > 0 and over_budget():
        cands = []
        for alive, inner in inner_sections(3):
            for k in inner:
                if cut[k][0].kind != NodeKind.JOINT:
                    continue
                d = min((float(np.linalg.norm(origins[k] - origins[j])) for j in alive if j != k and j in steady),
                        default=np.inf)
                if d <= cfg.joint_cover:
                    cands.append((d, k))
        chosen = None
        for d, k in sorted(cands):
            if covered(set(range(len(cut))) - dropped - {k}, gone_joints + [k]):
                chosen = k
                break
        if chosen is None:
            break
        dropped.add(chosen)
        gone_joints.append(chosen)
    # still over budget: two neighbouring joint sections of a branch whose origins are
    # within 2 x joint_cover become one, halfway along the branch between them, when
    # it covers both (and every joint given up so far stays covered)
    merged = False
    while recut is not None and cfg.joint_cover > 0 and over_budget():
        alive_steady = [k for k in steady if k not in dropped]
        pairs = []
        for _, inner in inner_sections(4):
            for k1, k2 in zip(inner[:-1], inner[1:]):
                if cut[k1][0].kind == NodeKind.JOINT and cut[k2][0].kind == NodeKind.JOINT:
                    d = float(np.linalg.norm(origins[k1] - origins[k2]))
                    if d <= 2.0 * cfg.joint_cover:
                        pairs.append((d, k1, k2))
        for _, k1, k2 in sorted(pairs):
            p1 = cut[k1][0]
            s_mid = 0.5 * (p1.s + cut[k2][0].s)
            plan = _Plan(p1.branch, s_mid, NodeKind.JOINT,
                         paths[p1.branch].nearest_node(s_mid, degree if node_degree is None else node_degree))
            sec = recut(plan)
            if sec is None:
                continue
            rest = [k for k in alive_steady if k not in (k1, k2)]
            cover = np.concatenate([origins[rest], np.asarray(sec.origin)[None]])
            need = origins[gone_joints + [k1, k2]]
            if np.all(np.linalg.norm(need[:, None] - cover[None], axis=2).min(axis=1) <= cfg.joint_cover):
                cut.append((plan, sec))
                origins = np.concatenate([origins, np.asarray(sec.origin)[None]])
                k_new = len(cut) - 1
                by_branch[p1.branch].append(k_new)
                steady.add(k_new)
                dropped.update((k1, k2))
                gone_joints.extend([k1, k2])
                merged = True
                break
        else:
            break  # no pair could merge
    out = [(k, c) for k, c in enumerate(cut) if k not in dropped]
    if merged:  # back to branch order, then arc length; isolated nodes last
        out.sort(key=lambda kc: (kc[1][0].branch < 0, kc[1][0].branch, kc[1][0].s, kc[0]))
    return [c for _, c in out]


def _near_hull(point: np.ndarray, corners: np.ndarray, margin: float) -> bool:
    """Whether point (3,) lies in the convex hull of corners (k, 3) or within ``margin``
    outside its facet planes (a flat set is joggled into a thin hull; False for fewer
    than four corners)."""
    return bool(hull_depth(point, corners)[0] < margin)


def _straight_tip(path: BranchPath, s_from: float, s_leaf: float, section: Section, tolerance: float) -> bool:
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


def _plan_branch(
    path: BranchPath,
    degree: np.ndarray,
    radii: np.ndarray,
    joint_s: list[float],
    cfg: SectionsConfig,
    arm_fit=None,
    original_degree: np.ndarray | None = None,
) -> list[_Plan]:
    """Arc positions and kinds of the sections of one branch (see module docstring).

    ``degree`` is the effective degree (after leaf pruning): an end of degree
    1 is a leaf, >= 3 a junction, 2 a junction that lost its other arms and is
    passed through (no end section there).  ``arm_fit(path, s, direction,
    limit) -> s'`` moves a junction arm section outward until its
    cross-section is the branch's own (None: no move).
    """
    L = path.length
    gap = lambda s1, s2: cfg.min_spacing * float(max(path.radius_at(s1), path.radius_at(s2)))  # noqa: E731
    node_degree = original_degree if original_degree is not None else degree
    cycle = path.closed and node_degree[path.start] == 2
    plans: list[tuple[float, object]] = []
    if cycle:
        interior = []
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
            ((s % L if L > 0 else 0.0, NodeKind.JOINT if s in joint_s else _FILL) for s in interior),
            key=lambda x: x[0],
        )
        plans = _add_bends(path, plans, cfg, gap, cyclic=True)
        return [_Plan(path.index, s, k, path.nearest_node(s, node_degree)) for s, k in plans]

    def end_type(node: int) -> str:
        return "leaf" if degree[node] <= 1 else ("pass" if degree[node] == 2 else "junction")

    t0, t1 = end_type(path.start), end_type(path.end)
    ends: list[list] = [[None, None, False], [None, None, False]]  # [s, kind, is a joint]
    if t0 == "leaf":
        ends[0][:2] = [0.0, NodeKind.LEAF]
    elif t0 == "junction":
        ends[0][:2] = [cfg.junction_scale * float(radii[path.start]), NodeKind.JUNCTION_ARM]
    if t1 == "leaf":
        ends[1][:2] = [L, NodeKind.LEAF]
    elif t1 == "junction":
        ends[1][:2] = [L - cfg.junction_scale * float(radii[path.end]), NodeKind.JUNCTION_ARM]
    if t0 == "leaf" and t1 == "leaf" and L < gap(0.0, L):
        return [_Plan(path.index, 0.5 * L, NodeKind.LEAF, path.nearest_node(0.5 * L, node_degree))]

    # joints inside a junction ball (or within its spacing of the arm plane):
    # the one nearest the junction becomes its boundary (the others stay as
    # joints along the branch); otherwise the arm walks out of the junction
    # body, but never past the next joint
    if t0 == "junction":
        arm_gap = cfg.min_spacing * float(radii[path.start])
        zone = [j for j in joint_s if j < ends[0][0] + arm_gap]
        if zone:
            ends[0] = [min(zone), NodeKind.JOINT, True]
        elif arm_fit is not None:
            limit = L - gap(L, L) if t1 == "leaf" else 0.5 * L
            ends[0][0] = arm_fit(path, ends[0][0], 1, min([limit] + [j - gap(j, j) for j in joint_s]))
    if t1 == "junction":
        arm_gap = cfg.min_spacing * float(radii[path.end])
        zone = [j for j in joint_s if j > ends[1][0] - arm_gap and not (ends[0][2] and j <= ends[0][0])]
        if zone:
            ends[1] = [max(zone), NodeKind.JOINT, True]
        elif arm_fit is not None:
            limit = gap(0.0, 0.0) if t0 == "leaf" else 0.5 * L
            ends[1][0] = arm_fit(path, ends[1][0], -1, max([limit] + [j + gap(j, j) for j in joint_s]))

    # a junction arm keeps at least one gap from a leaf section; on a leaf
    # branch too short for that the two sections make one short tube at the tip
    for k, (tk, other) in enumerate(((t0, t1), (t1, t0))):
        if tk == "junction" and other == "leaf" and not ends[k][2]:
            if k == 0:
                ends[0][0] = min(ends[0][0], max(L - gap(ends[0][0], L), (1.0 - cfg.short_tube_fraction) * L))
            else:
                ends[1][0] = max(ends[1][0], min(gap(0.0, ends[1][0]), cfg.short_tube_fraction * L))
    # a joint within one gap of an arm section (just beyond where the walk stopped) replaces it
    if ends[0][1] == NodeKind.JUNCTION_ARM:
        near = [j for j in joint_s if abs(j - ends[0][0]) < gap(j, ends[0][0])]
        if near:
            ends[0] = [near[0], NodeKind.JOINT, True]
    if ends[1][1] == NodeKind.JUNCTION_ARM:
        near = [j for j in joint_s if abs(j - ends[1][0]) < gap(j, ends[1][0]) and not (ends[0][2] and j <= ends[0][0])]
        if near:
            ends[1] = [near[-1], NodeKind.JOINT, True]
    lo = ends[0][0] if ends[0][0] is not None else -np.inf
    hi = ends[1][0] if ends[1][0] is not None else np.inf
    if t0 == "junction" and t1 == "junction" and not (ends[0][2] or ends[1][2]) and hi - lo < gap(lo, hi):
        # both ends junctions, too close for two arm sections: one short tube
        # between them, centred where the two junction balls meet
        r0, r1 = float(radii[path.start]), float(radii[path.end])
        mid = L * r0 / max(r0 + r1, 1e-12) if hi < lo else 0.5 * (lo + hi)
        half = min(0.5 * cfg.short_tube_length * float(path.radius_at(mid)), 0.5 * cfg.short_tube_fraction * L)
        mid = min(max(mid, half), L - half)
        lo, hi = mid - half, mid + half
        ends[0][0], ends[1][0] = lo, hi
    if ends[0][0] is not None and ends[1][0] is not None and hi - lo <= 1e-9 * max(L, 1e-12):
        if not (t0 == "junction" and t1 == "junction" and (ends[0][2] or ends[1][2])):
            return []
        # a joint on a link between two junctions, with no room for an arm section beyond
        # it: one short tube around the joint (else the link had no section and the two
        # junctions became one, the joint without a section)
        mid = lo if ends[0][2] else hi
        half = min(0.5 * cfg.short_tube_length * float(path.radius_at(mid)), 0.5 * cfg.short_tube_fraction * L)
        mid = min(max(mid, half), L - half)
        lo, hi = mid - half, mid + half
        ends[0][0], ends[1][0] = lo, hi
        ends[0][2] = ends[1][2] = False  # both stand for the joint, neither sits on it

    interior: list[float] = []
    covers: list[list[float]] = []  # the joints each interior section stands for
    lo_joint, hi_joint = (lo if ends[0][2] else None), (hi if ends[1][2] else None)
    for s in joint_s:
        if s == lo_joint or s == hi_joint:
            continue
        if ends[0][0] is not None and s - lo < gap(s, lo):
            # next to the first end section (or inside a junction ball behind it); a joint
            # end section stands for this joint too when halfway between them covers both
            if lo_joint is not None and lo == lo_joint and s - lo_joint <= 2.0 * cfg.joint_cover:
                mid = 0.5 * (lo_joint + s)
                if ends[1][0] is None or hi - mid >= gap(mid, hi):
                    lo = ends[0][0] = mid
            continue
        if ends[1][0] is not None and hi - s < gap(s, hi):
            if hi_joint is not None and hi == hi_joint and hi_joint - s <= 2.0 * cfg.joint_cover:
                mid = 0.5 * (s + hi_joint)
                before = interior[-1] if interior else (lo if ends[0][0] is not None else None)
                if before is None or mid - before >= gap(mid, before):
                    hi = ends[1][0] = mid
            continue
        if s < lo or s > hi:
            continue
        if interior and s - interior[-1] < gap(s, interior[-1]):
            # closer than the spacing to the previous joint section: one section halfway
            # between the joints it stands for and this one, when it lies within joint_cover
            # of each (a predictor's doubled joint, or knee and ankle of a short leg)
            group = covers[-1] + [s]
            mid = 0.5 * (group[0] + group[-1])
            before = interior[-2] if len(interior) > 1 else (lo if ends[0][0] is not None else None)
            if group[-1] - group[0] <= 2.0 * cfg.joint_cover and (before is None or mid - before >= gap(mid, before)):
                interior[-1], covers[-1] = mid, group
            continue
        interior.append(s)
        covers.append([s])
    plans = (
        ([(lo, ends[0][1])] if ends[0][0] is not None else [])
        + [(s, NodeKind.JOINT) for s in interior]
        + ([(hi, ends[1][1])] if ends[1][0] is not None else [])
    )
    if len(plans) >= 2:
        plans = _add_bends(path, plans, cfg, gap, cyclic=False)
    out = []
    for i, (s, k) in enumerate(plans):
        if i == 0 and k == NodeKind.LEAF and s == 0.0:
            node = path.start
        elif i == len(plans) - 1 and k == NodeKind.LEAF and s == L:
            node = path.end
        else:
            node = path.nearest_node(s, node_degree)
        out.append(_Plan(path.index, float(s), k, node))
    return out


def _cyc_dist(a: float, b: float, L: float) -> float:
    d = abs(a - b) % L if L > 0 else 0.0
    return min(d, L - d)


def _add_bends(path, plans, cfg, gap, cyclic: bool, depth: int = 8):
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


def _bend_split(path: BranchPath, s1: float, s2: float, cfg, gap, depth: int) -> list[tuple[float, NodeKind]]:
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
        + [(sm, _BEND)]
        + _bend_split(path, sm, s2, cfg, gap, depth - 1)
    )


def _untangle(
    cut: list[tuple[_Plan, Section]], paths: list[BranchPath], degree: np.ndarray
) -> list[tuple[_Plan, Section]]:
    """Drop sections whose quads cross a neighbouring quad, one at a time.

    Neighbours are consecutive sections along a branch (and around a cycle)
    and the boundary sections of one junction.  Two crossing quads leave no
    room for a tube or junction between them — typically planes cutting
    through a blob-like body, where every plane sees the whole body.  Of each
    crossing pair the lower-ranked section is the candidate (bend or cycle
    filler < junction arm; leaves and joints are never dropped), ties going
    to the larger quad; a branch keeps at least two
    sections (a cycle three).  The candidate of lowest rank overall is dropped
    and the crossings are recomputed, until none is left.
    """
    from o3dcage.geometry.intersect import triangle_pairs_intersect

    half = [0.5 * float(np.linalg.norm(sec.quad[2] - sec.quad[0])) for _, sec in cut]
    alive = [True] * len(cut)
    crossing_cache: dict[tuple[int, int], bool] = {}

    def crosses(x: int, y: int) -> bool:
        key = (min(x, y), max(x, y))
        if key not in crossing_cache:
            crossing_cache[key] = _quads_cross(cut[x][1].quad, cut[y][1].quad, triangle_pairs_intersect)
        return crossing_cache[key]

    while True:
        by_branch: dict[int, list[int]] = {}
        for k, (plan, _) in enumerate(cut):
            if alive[k] and plan.branch >= 0:
                by_branch.setdefault(plan.branch, []).append(k)
        pairs: list[tuple[int, int, bool]] = []  # (a, b, at a junction)
        ends: dict[int, list[int]] = {}
        for b, ks in by_branch.items():
            ks.sort(key=lambda k: cut[k][0].s)
            path = paths[b]
            cycle = path.closed and degree[path.start] == 2
            pairs.extend((x, y, False) for x, y in zip(ks[:-1], ks[1:]))
            if cycle and len(ks) > 3:
                pairs.append((ks[-1], ks[0], False))
            if not cycle:
                if degree[path.start] >= 3:
                    ends.setdefault(path.start, []).append(ks[0])
                if degree[path.end] >= 3:
                    ends.setdefault(path.end, []).append(ks[-1])
        for node in sorted(ends):
            ks = sorted(set(ends[node]))
            pairs.extend((ks[x], ks[y], True) for x in range(len(ks)) for y in range(x + 1, len(ks)))
        best = None
        for x, y, at_junction in pairs:
            if not crosses(x, y):
                continue
            for k in (x, y):
                plan = cut[k][0]
                if plan.kind in (NodeKind.LEAF, NodeKind.JOINT):
                    continue
                path = paths[plan.branch]
                keep_min = 3 if (path.closed and degree[path.start] == 2) else 2
                if len(by_branch[plan.branch]) <= keep_min:
                    continue
                key = (_RANK[plan.kind], -half[k], k)
                if best is None or key < best:
                    best = key
        if best is None:
            break
        alive[best[2]] = False
    return [c for c, keep in zip(cut, alive) if keep]


def _quads_cross(qa: np.ndarray, qb: np.ndarray, pairs_intersect) -> bool:
    ta = np.stack([qa[[0, 1, 2]], qa[[0, 2, 3]]])
    tb = np.stack([qb[[0, 1, 2]], qb[[0, 2, 3]]])
    a = np.repeat(ta, 2, axis=0)
    b = np.tile(tb, (2, 1, 1))
    scale = float(max(np.ptp(qa, axis=0).max(), np.ptp(qb, axis=0).max(), 1e-12))
    return bool(pairs_intersect(a, b, 1e-9 * scale).any())


def _walk_arm(
    vertices: np.ndarray,
    faces: np.ndarray,
    path: BranchPath,
    s0: float,
    direction: int,
    limit: float,
    cfg: SectionsConfig,
) -> float:
    """Arc position of a junction arm section, moved out of the junction body.

    The branch's own cross-section size is the smaller of the quad sizes four
    radii further out and at ``limit`` (the far end of the search): the arm moves from ``s0`` toward ``limit`` in
    half-radius steps until its quad half-diagonal is at most ``arm_ratio ×``
    that reference size.  ``s0`` when no step qualifies or ``arm_ratio <= 0``.
    Only the triangles near the searched stretch are sliced.
    """
    if cfg.arm_ratio <= 0 or (limit - s0) * direction <= 0:
        return s0
    r0 = max(float(path.radius_at(s0)), 1e-3)
    span = abs(limit - s0)
    s_ref = s0 + direction * min(span, 4.0 * r0)
    step = max(0.5 * r0, span / 12.0)
    positions = s0 + direction * step * np.arange(int(span / step) + 1)
    pts = path.point_at(np.append(positions, s_ref))
    center = pts.mean(axis=0)
    reach = cfg.max_loop_distance * max(float(path.radii.max()), 1e-3) + 4.0 * r0
    radius = float(np.linalg.norm(pts - center, axis=1).max()) + reach
    near_v = np.linalg.norm(vertices - center, axis=1) <= radius
    sub = faces[near_v[faces].any(axis=1)]

    def half_diagonal(s: float) -> float:
        r = max(float(path.radius_at(s)), 1e-3)
        origin = path.point_at(s)
        normal = path.tangent_at(s, cfg.tangent_window * r)
        loop = loop_around(vertices, sub, origin, normal, max_distance=cfg.max_loop_distance * r)
        if loop is None or len(loop.points) < 3:
            return np.inf
        quad = fit_quad(loop.points, origin, normal)
        return 0.5 * float(np.linalg.norm(quad[2] - quad[0]))

    if len(sub) == 0:
        return s0
    ref = min(half_diagonal(s_ref), half_diagonal(limit))
    if not np.isfinite(ref):
        return s0
    for s in positions.tolist():
        if half_diagonal(s) <= cfg.arm_ratio * ref:
            return float(s)
    return s0


def _cut(
    vertices: np.ndarray,
    faces: np.ndarray,
    skeleton: Skeleton,
    paths: list[BranchPath],
    plan: _Plan,
    cfg: SectionsConfig,
) -> Section | None:
    """Plane, contour loop and quad of one planned section (None if the plane misses)."""
    if plan.branch < 0:
        origin = np.array(skeleton.nodes[plan.node], dtype=np.float64)
        radius = float(skeleton.radii[plan.node])
        normal = _isolated_axis(vertices, origin, radius)
    else:
        path = paths[plan.branch]
        origin = path.point_at(plan.s)
        radius = float(path.radius_at(plan.s))
        normal = path.tangent_at(plan.s, cfg.tangent_window * max(radius, 1e-3))
    reach = cfg.max_loop_distance * max(radius, 1e-3)
    loop = loop_around(vertices, faces, origin, normal, max_distance=reach)
    if loop is None or len(loop.points) < 3:
        return None
    quad = fit_quad(loop.points, origin, normal, min_half=cfg.min_quad_half)
    return Section(node=plan.node, kind=plan.node_kind, origin=origin, normal=normal, quad=quad)


def _isolated_axis(vertices: np.ndarray, origin: np.ndarray, radius: float) -> np.ndarray:
    """(3,) principal (largest-variance) axis of the mesh vertices near an isolated node."""
    d = np.linalg.norm(vertices - origin, axis=1)
    near = vertices[d <= max(3.0 * radius, np.sort(d)[min(len(d) - 1, 63)])]
    _, _, vt = np.linalg.svd(near - near.mean(axis=0), full_matrices=False)
    axis = vt[0]
    return axis if axis[int(np.argmax(np.abs(axis)))] > 0 else -axis
