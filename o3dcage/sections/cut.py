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
``8 × sections - 4`` triangles
(:func:`o3dcage.sections.budget_state.estimated_faces`).  While that exceeds
``max_faces`` (default 150: the T-pose acceptance bound; the reference paper
averages 156) the bend sections are given up, then leaf sections of branches
that keep a tube without them and whose previous section lies within
``leaf_drop_ratio`` of its quad half-sizes (:mod:`o3dcage.sections.leaf_drop`;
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
intersection that surrounds the section's origin
(:func:`o3dcage.geometry.slicing.loop_around`); its quad is the SVD-aligned
bounding rectangle of the loop points (:func:`o3dcage.geometry.slicing.fit_quad`),
so every contour point lies inside the quad (:mod:`o3dcage.sections.quads`).
"""
from __future__ import annotations

import numpy as np

from o3dcage.config import SectionsConfig
from o3dcage.errors import ConfigError, StageError
from o3dcage.records import Joints, NodeKind, Section, Shape, Skeleton
from o3dcage.sections.arm_walk import walk_arm
from o3dcage.sections.branch_plan import plan_branch
from o3dcage.sections.budget_state import BudgetContext, estimated_faces
from o3dcage.sections.face_budget import drop_for_budget, fit_budget
from o3dcage.sections.planned import CutSection, PlannedSection
from o3dcage.sections.quads import cut_planned
from o3dcage.sections.tip_apex import TipApexes
from o3dcage.sections.untangle import untangle
from o3dcage.skeleton.paths import BranchPath, branch_paths, segment_projection

__all__ = ["cut_sections", "estimated_faces"]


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
    vertices = np.asarray(shape.vertices)
    faces = np.asarray(shape.faces)

    def arm_fit(path: BranchPath, s0: float, direction: int, limit: float) -> float:
        return walk_arm(vertices, faces, path, s0, direction, limit, cfg)

    def recut(plan: PlannedSection) -> Section | None:
        return cut_planned(vertices, faces, skeleton, paths, plan, cfg)

    budget = fit_budget(paths, degree, skeleton.radii, joint_arcs, cfg)
    plans: list[PlannedSection] = []
    for path in paths:
        if path.index not in budget.absorbed:
            plans.extend(plan_branch(
                path, budget.degree, skeleton.radii, joint_arcs[path.index], budget.cfg, arm_fit, original_degree=degree
            ))
    for node in np.flatnonzero(degree == 0).tolist():
        plans.append(PlannedSection(-1, 0.0, NodeKind.LEAF, int(node)))
    cut: list[CutSection] = []
    for plan in plans:
        section = recut(plan)
        if section is not None:
            cut.append(CutSection(plan, section))
    ctx = BudgetContext(paths=paths, degree=budget.degree, node_degree=degree, cfg=cfg, joint_arcs=joint_arcs,
                        recut=recut, tip=TipApexes(shape))
    cut = untangle(drop_for_budget(cut, ctx), paths, degree)
    if not cut:
        raise StageError(
            "sections",
            f"none of the {len(plans)} cutting planes meets the mesh around the skeleton",
            planes=len(plans),
            skeleton_nodes=int(len(skeleton.nodes)),
        )
    return tuple(c.section for c in cut)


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
            raise ConfigError(message)


def _snap_joints(paths: list[BranchPath], centers: np.ndarray, n_nodes: int) -> list[list[float]]:
    """Arc positions of the joints on each branch (nearest point of any skeleton edge).

    centers: (j, 3). Returns one sorted list of arc positions per branch.  A joint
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
