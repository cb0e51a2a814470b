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
  :mod:`o3dcage.coarse` one quad per incident branch.  The junction ball
  (radius = the node's skeleton radius) can be much thinner than the
  junction's body in other directions (a torso is wider than deep), so an arm
  plane is moved further out along its branch, in half-radius steps, until
  its quad's half-diagonal is at most ``arm_ratio ×`` that of the branch's own
  cross-section (the smaller of the quads four radii further out and at the
  end of the search: the next joint or mid-branch) — the first plane whose contour is the
  branch's own rather than a slice of the junction body.  A joint within
  ``min_spacing`` of an arm plane replaces it (the joint becomes the junction
  boundary); a joint deeper inside the junction ball is represented by the
  junction itself;
- **bends**: where a branch leaves the straight line between two neighbouring
  sections by more than ``bend_deviation × radius`` a section is added at the
  farthest point (Douglas–Peucker), so curved limbs without predicted joints
  and skeleton cycles still get tubes that follow them (kind ``JOINT``).

Junction arm sections whose quads cross another boundary quad of the same
junction are dropped (the next joint or bend along the branch becomes the
boundary).  Sections closer than ``min_spacing × radius`` merge (leaf and junction
sections win over joints, joints over bends).  A branch too short for its
end sections is absorbed by its junction (no sections on it); in particular a
branch between two junctions whose tube would be shorter than
``min_tube_length ×`` the larger junction radius (a stub no longer than the
junctions are thick) carries no sections, and :mod:`o3dcage.coarse` merges the
two junctions into one.

The cross-section of a plane is the contour loop of the plane–mesh
intersection that surrounds the section's origin (:func:`slicing.loop_around`);
its quad is the SVD-aligned bounding rectangle of the loop points
(:func:`slicing.fit_quad`), so every contour point lies inside the quad.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import SectionsConfig
from .errors import StageError
from .records import Joints, NodeKind, Section, Shape, Skeleton
from .skelpath import BranchPath, branch_paths, segment_projection
from .slicing import fit_quad, loop_around


@dataclass(frozen=True, slots=True)
class _Plan:
    """A planned section: branch (or -1 for an isolated node), arc position, kind, node."""

    branch: int
    s: float
    kind: NodeKind
    node: int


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

    for path in paths:
        plans.extend(_plan_branch(path, degree, skeleton.radii, joint_arcs[path.index], cfg, arm_fit))
    for node in np.flatnonzero(degree == 0).tolist():
        plans.append(_Plan(-1, 0.0, NodeKind.LEAF, int(node)))
    cut: list[tuple[_Plan, Section]] = []
    for plan in plans:
        section = _cut(vertices, faces, skeleton, paths, plan, cfg)
        if section is not None:
            cut.append((plan, section))
    cut = _untangle_junctions(cut, paths, degree)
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
            from .errors import ConfigError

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


def _plan_branch(
    path: BranchPath,
    degree: np.ndarray,
    radii: np.ndarray,
    joint_s: list[float],
    cfg: SectionsConfig,
    arm_fit=None,
) -> list[_Plan]:
    """Arc positions and kinds of the sections of one branch (see module docstring).

    ``arm_fit(path, s, direction, limit) -> s'`` moves a junction arm section
    outward until its cross-section is the branch's own (None: no move).
    """
    L = path.length
    gap = lambda s1, s2: cfg.min_spacing * float(max(path.radius_at(s1), path.radius_at(s2)))  # noqa: E731
    cycle = path.closed and degree[path.start] == 2
    plans: list[tuple[float, NodeKind]] = []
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
        plans = sorted(((s % L if L > 0 else 0.0, NodeKind.JOINT) for s in interior), key=lambda x: x[0])
        plans = _add_bends(path, plans, cfg, gap, cyclic=True)
        return [_Plan(path.index, s, k, path.nearest_node(s)) for s, k in plans]

    start_leaf = degree[path.start] <= 1
    end_leaf = degree[path.end] <= 1
    s_start = 0.0 if start_leaf else cfg.junction_scale * float(radii[path.start])
    s_end = L if end_leaf else L - cfg.junction_scale * float(radii[path.end])
    kind_start = NodeKind.LEAF if start_leaf else NodeKind.JUNCTION_ARM
    kind_end = NodeKind.LEAF if end_leaf else NodeKind.JUNCTION_ARM
    if arm_fit is not None and not (start_leaf and end_leaf):
        # walk each arm out of its junction body, but never past a joint: a
        # joint met on the way becomes the junction boundary instead
        arm_gap0 = cfg.min_spacing * float(radii[path.start])
        arm_gap1 = cfg.min_spacing * float(radii[path.end])
        if not start_leaf:
            limit = L - gap(L, L) if end_leaf else 0.5 * L
            ahead = [j for j in joint_s if j >= s_start - arm_gap0]
            if not ahead or ahead[0] - s_start >= arm_gap0:
                stop = min([limit] + [j - gap(j, j) for j in ahead])
                s_start = arm_fit(path, s_start, 1, stop)
        if not end_leaf:
            limit = gap(0.0, 0.0) if start_leaf else 0.5 * L
            ahead = [j for j in joint_s if j <= s_end + arm_gap1]
            if not ahead or s_end - ahead[-1] >= arm_gap1:
                stop = max([limit] + [j + gap(j, j) for j in ahead])
                s_end = arm_fit(path, s_end, -1, stop)
    if start_leaf and end_leaf:
        if L < gap(0.0, L):
            return [_Plan(path.index, 0.5 * L, NodeKind.LEAF, path.nearest_node(0.5 * L))]
    elif start_leaf or end_leaf:
        # one junction: keep its arm at least one gap away from the leaf
        if end_leaf:
            wanted = s_start
            s_start = min(s_start, L - gap(s_start, L))
            if s_start < 0.5 * wanted:
                return []
        else:
            wanted = L - s_end
            s_end = max(s_end, gap(0.0, s_end))
            if L - s_end < 0.5 * wanted:
                return []
    elif s_end - s_start < max(
        gap(s_start, s_end), cfg.min_tube_length * float(max(radii[path.start], radii[path.end]))
    ):
        return []  # both ends junctions, too close for a tube: the junctions merge

    interior: list[float] = []
    moved_start = moved_end = False
    # a joint replaces an arm section when closer than the junction's own spacing
    arm_gap_start = 0.0 if start_leaf else cfg.min_spacing * float(radii[path.start])
    arm_gap_end = 0.0 if end_leaf else cfg.min_spacing * float(radii[path.end])
    for s in joint_s:
        if not start_leaf and not moved_start and abs(s - s_start) < max(gap(s, s_start), arm_gap_start):
            s_start, kind_start, moved_start = s, NodeKind.JOINT, True
            continue
        if not end_leaf and not moved_end and abs(s - s_end) < max(gap(s, s_end), arm_gap_end):
            s_end, kind_end, moved_end = s, NodeKind.JOINT, True
            continue
        if s - s_start < gap(s, s_start) or s_end - s < gap(s, s_end):
            continue  # inside a junction ball or next to a leaf section
        if interior and s - interior[-1] < gap(s, interior[-1]):
            continue
        interior.append(s)
    if s_end - s_start <= 1e-9 * max(L, 1e-12):
        return []  # both ends moved onto each other: absorbed by the junction(s)
    interior = [s for s in interior if s - s_start >= gap(s, s_start) and s_end - s >= gap(s, s_end)]
    plans = [(s_start, kind_start)] + [(s, NodeKind.JOINT) for s in interior] + [(s_end, kind_end)]
    plans = _add_bends(path, plans, cfg, gap, cyclic=False)
    out = []
    for i, (s, k) in enumerate(plans):
        if i == 0 and k == NodeKind.LEAF:
            node = path.start
        elif i == len(plans) - 1 and k == NodeKind.LEAF:
            node = path.end
        else:
            node = path.nearest_node(s)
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
    if dev[i, 0] <= cfg.bend_deviation * float(path.radius_at(sm)):
        return []
    if sm - s1 < gap(s1, sm) or s2 - sm < gap(sm, s2):
        return []
    return (
        _bend_split(path, s1, sm, cfg, gap, depth - 1)
        + [(sm, NodeKind.JOINT)]
        + _bend_split(path, sm, s2, cfg, gap, depth - 1)
    )


def _untangle_junctions(
    cut: list[tuple[_Plan, Section]], paths: list[BranchPath], degree: np.ndarray
) -> list[tuple[_Plan, Section]]:
    """Drop junction arm sections whose quads cross another boundary quad of the same junction.

    Two boundary quads of one junction that cross each other (both planes cut
    through the junction body) leave no room for a junction between them; the
    arm section is dropped so that the next section along its branch (a joint
    or bend) becomes the boundary.  Only ``JUNCTION_ARM`` sections on branches
    that keep at least two sections are dropped; repeated until no such
    crossing is left.
    """
    from .intersect import triangle_pairs_intersect

    alive = [True] * len(cut)
    while True:
        ends: dict[int, list[int]] = {}  # junction node -> boundary section indices
        by_branch: dict[int, list[int]] = {}
        for k, (plan, _) in enumerate(cut):
            if alive[k] and plan.branch >= 0:
                by_branch.setdefault(plan.branch, []).append(k)
        for b, ks in by_branch.items():
            ks.sort(key=lambda k: cut[k][0].s)
            path = paths[b]
            if degree[path.start] >= 3:
                ends.setdefault(path.start, []).append(ks[0])
            if degree[path.end] >= 3:
                ends.setdefault(path.end, []).append(ks[-1])
        drop: set[int] = set()
        for node in sorted(ends):
            ks = sorted(set(ends[node]))
            for x in range(len(ks)):
                for y in range(x + 1, len(ks)):
                    if _quads_cross(cut[ks[x]][1].quad, cut[ks[y]][1].quad, triangle_pairs_intersect):
                        for k in (ks[x], ks[y]):
                            plan = cut[k][0]
                            if plan.kind == NodeKind.JUNCTION_ARM and len(by_branch[plan.branch]) >= 3:
                                drop.add(k)
        if not drop:
            break
        for k in drop:
            alive[k] = False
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
    return Section(node=plan.node, kind=plan.kind, origin=origin, normal=normal, quad=quad)


def _isolated_axis(vertices: np.ndarray, origin: np.ndarray, radius: float) -> np.ndarray:
    """(3,) principal (largest-variance) axis of the mesh vertices near an isolated node."""
    d = np.linalg.norm(vertices - origin, axis=1)
    near = vertices[d <= max(3.0 * radius, np.sort(d)[min(len(d) - 1, 63)])]
    _, _, vt = np.linalg.svd(near - near.mean(axis=0), full_matrices=False)
    axis = vt[0]
    return axis if axis[int(np.argmax(np.abs(axis)))] > 0 else -axis
