"""Cage inflation: anchors (Eq. 3–4), vertex solve (Eq. 5), iterations, repair.

:func:`inflate_cage` takes the coarse cage (built inside / on the mesh) and
pushes it out until it encloses the mesh.  The coarse cage is first cleaned
(manifold3d simplification within ``cfg.coarse_simplify``, near-coincident
vertices welded: the slivers of a welded union otherwise fold in the solve).
Then the methods of ``cfg.methods`` are tried in order (default: mesh,
split, parts, eq5, hull — eq5 folds on most
real coarse cages and, where it verifies, is looser than split):

**mesh** — a mesh with at most ``cfg.mesh_max_faces`` faces (already as
coarse as a cage) is offset by Δd along its vertex normals.

**eq5** — the paper's Sec. 3.6 on the coarse cage's own faces:

1. every face gets its anchor plane from the farthest mesh point of its part
   along its normal (:mod:`o3dcage.inflate.anchors`; ``cfg.support`` picks the
   paper's whole part M' or the points nearest to the face);
2. all vertices move at once to the sparse least-squares solution of Eq. 5
   (``cfg.iterations`` passes, each on the faces' current normals), then to
   the exact one-sided projection onto their planes
   (:mod:`o3dcage.inflate.solve`): every face ends on the outer side of its
   anchor plane;
3. repair rounds (≤ ``cfg.repair_budget``): :class:`o3dcage.inflate.probe.MeshProbe`
   finds every place where the mesh still crosses or lies outside the cage and
   gives those points to the faces involved (targeted anchor updates over all
   mesh points, local by construction); faces that cross each other give up
   half their clearance (step control); the solve runs again.  A repair that
   stalls stops early.

**split / parts** — when eq5 does not verify (:mod:`o3dcage.inflate.parts`):
every convex piece of the coarse cage becomes the hull of the mesh points
nearest to it (``split``: pieces whose hull strays far from their points are
cut in two first), pushed out by Δd, and the pieces are re-welded with a
manifold3d union — watertight and free of self-intersections by construction;
the same probe repairs what the union misses (seams, cavities).  A split /
parts cage that fails because it crosses itself (manifold3d's hull of a
near-degenerate piece can fold) is built once more with qhull-triangulated
piece hulls (``cfg.robust_hulls``; :func:`o3dcage.inflate.parts.hull_manifold`).

**hull** — the last resort: one coarse convex hull (facets merged within
``cfg.hull_angle``), pushed out by Δd.

Every candidate then goes through rounds of enclosing decimation down to
``cfg.max_faces`` (:mod:`o3dcage.inflate.decimate`: edge collapses that only grow the
cage, the cheapest collapses placed exactly by a small LP, each collapse
capped at ``cfg.decimate_max_cost`` × the mesh volume, the cap growing when
the collapses stall above the target) each followed by a shrink
(:mod:`o3dcage.inflate.shrink`: vertices moved back towards the mesh while the swept
region stays free of it; ``cfg.shrink_sweeps`` sweeps, ``cfg.shrink_sweeps_between``
while the cage is still above the target).  A cage stuck above
``cfg.max_faces`` at a cap level (from ``cfg.mesh_collapse_level`` on) first
gets collapses tested against the mesh rather than the old cage
(:mod:`o3dcage.inflate.mesh_collapse`, ``cfg.mesh_collapse``; they may cut into the
old cage, so they cost far less volume) and a shrink of its own, before the
cap is raised; a cage still above the target after the last level gets the
full ``cfg.shrink_sweeps`` shrink too.  This ladder first runs with its
intermediate cages presumed verified and the cage it ends with verified
exactly (:func:`o3dcage.verify.checks.verify_arrays`); when that one fails, the
ladder runs again with every round's cage verified: a shrunk cage the mesh
pokes out of gets the vertices around the leak (the parts of ``mesh -
cage``) put back and is verified again (``cfg.shrink_repairs`` times), after
that the decimated cage it came from is verified instead; the last one that
verifies is kept (a failing round stops the refinement).  When none does,
the cage as built is verified instead.  The first method whose cage
verifies is kept; the methods of ``cfg.compete`` (cheap ones: the decimated
hull wins on blobby shapes) then run too — the hull not at all when the
mesh's convex hull (which it holds) is already at least as loose as the
best, any one whose cage as built is already that loose stops before its
decimation — and the best verified cage (lowest c/v, then fewest faces) is
returned.
When no method verifies, the last cage is returned with its failing facts
(``verification.ok`` False) — the pipeline reports it, never silently.
``stats`` holds, per method tried, ``ok``, ``volume_ratio``, ``faces``,
``time``, the repair history and the decimation / shrink facts.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from o3dcage.inflate.anchors import (
    anchor_offsets,
    face_support,
    nearest_face_pairs,
    part_points,
    resolve_face_parts,
)
from o3dcage.inflate.clean import clean_cage, tidy_cage, triangle_heights, weld_close_vertices
from o3dcage.inflate.solve import face_frames, incident_table, project_feasible, solve_planes
from o3dcage.config import InflateConfig, InflateMethod, PiecePlanes, SupportMode, VerifyConfig
from o3dcage.inflate.decimate import decimate_enclosing
from o3dcage.mesh.surface_points import surface_points
from o3dcage.errors import StageError
from o3dcage.geometry.welding import vertex_clusters
from o3dcage.inflate.parts import Piece, coarse_pieces, inflate_piece, split_concave, support_planes, weld
from o3dcage.records import Cage, CoarseCage, Shape, Verification, mesh_volume
from o3dcage.inflate.probe import MeshProbe, cage_self_crossings
from o3dcage.verify.checks import outside_points, verify_arrays


@dataclass(frozen=True, eq=False, slots=True)
class InflationResult:
    """The inflated cage (unit space) and what it took.

    cage: the inflated cage (eq5 keeps the coarse faces and face_part; parts
    re-welds them); verification: facts of the final cage against the shape;
    iterations: Eq. 5 least-squares passes per solve; repair_rounds: repair
    rounds of the returned method; stats: ``method`` and per-method facts and
    timings.
    """

    cage: Cage
    verification: Verification
    iterations: int
    repair_rounds: int
    stats: dict[str, Any] = field(default_factory=dict)


@dataclass(slots=True)
class _Problem:
    """Data of one eq5 inflation; ``points``/``pairs`` grow in the repair rounds."""

    faces: np.ndarray
    face_part: np.ndarray
    table: np.ndarray
    coarse: np.ndarray
    normals: np.ndarray
    centroids: np.ndarray
    points: np.ndarray
    point_sets: list[np.ndarray]
    pairs: np.ndarray
    delta: np.ndarray
    tol: float
    planeless: np.ndarray


def _planes(prob: _Problem, normals: np.ndarray, cfg: InflateConfig) -> np.ndarray:
    """(f,) anchor-plane offsets d_t along ``normals`` (Eq. 3–4); -inf = no plane.
    Eq. 4's floor is the coarse face's centroid."""
    support = face_support(normals, prob.face_part, prob.point_sets, prob.points, prob.pairs)
    offsets = anchor_offsets(normals, prob.centroids, support, prob.delta, cfg.inward)
    return np.where(prob.planeless, -np.inf, offsets)


def _solve(prob: _Problem, x: np.ndarray, cfg: InflateConfig) -> tuple[np.ndarray, float]:
    """Eq. 5: ``cfg.iterations`` passes of anchors + sparse least squares.

    With ``cfg.update_normals`` each pass takes the faces' current normals
    (a face whose normal turned by more than 60° keeps its coarse one) and
    ends with the one-sided projection; otherwise the coarse normals are kept
    and the passes only reweight the normal term, with one projection at the
    end.  Returns (c, 3) vertices and the worst remaining plane violation."""
    y = x
    normals = prob.normals
    violation = np.zeros(1)
    for it in range(cfg.iterations):
        if cfg.update_normals and it > 0:
            current, _, _ = face_frames(y, prob.faces)
            keep = np.einsum("fd,fd->f", current, prob.normals) > 0.5
            normals = np.where(keep[:, None], current, prob.normals)
        offsets = _planes(prob, normals, cfg)
        y = solve_planes(y, prob.faces, normals, offsets, cfg.lambda_normal, cfg.plane_weight, reference=prob.coarse)
        if cfg.update_normals or it == cfg.iterations - 1:
            y, violation = project_feasible(y, prob.table, normals, offsets, prob.tol)
    return y, float(violation.max(initial=0.0))


def _base_pairs(
    x: np.ndarray, faces: np.ndarray, face_part: np.ndarray, points: np.ndarray, labels: np.ndarray, mode: SupportMode
) -> np.ndarray:
    """(k, 2) (face, point) support pairs of the nearest-feature modes."""
    if mode is SupportMode.part:
        return np.zeros((0, 2), dtype=np.int64)
    if mode is SupportMode.nearest:
        return nearest_face_pairs(x, faces, points)
    out = []
    covered = np.zeros(len(points), dtype=bool)
    for p in np.unique(face_part).tolist():  # parts are few; each query vectorised
        sel = np.flatnonzero(face_part == p)
        ids = np.flatnonzero(labels == p)
        covered[ids] = True
        if len(ids):
            sub = nearest_face_pairs(x, faces[sel], points[ids], ids)
            out.append(np.stack([sel[sub[:, 0]], sub[:, 1]], axis=1))
    rest = np.flatnonzero(~covered)  # points of parts without faces: any face
    if len(rest):
        out.append(nearest_face_pairs(x, faces, points[rest], rest))
    return np.unique(np.concatenate(out), axis=0) if out else np.zeros((0, 2), dtype=np.int64)


def _inflate_eq5(
    coarse: CoarseCage, face_part: np.ndarray, points: np.ndarray, labels: np.ndarray,
    probe: MeshProbe, delta: float, diag: float, cfg: InflateConfig,
) -> tuple[Cage, int, dict[str, Any]]:
    x0 = np.array(coarse.cage.vertices, dtype=np.float64, copy=True)
    cf = np.asarray(coarse.cage.faces, dtype=np.int64)
    normals, centroids, _ = face_frames(x0, cf)
    # near-coincident vertices move as one; faces thinner than that have no plane
    tie = cfg.tie_tolerance * diag
    cluster = vertex_clusters(x0, tie)
    k = int(cluster.max()) + 1
    xc = np.zeros((k, 3))
    np.add.at(xc, cluster, x0)
    xc /= np.bincount(cluster, minlength=k)[:, None]
    fc = cluster[cf]
    planeless = triangle_heights(x0, cf) < tie
    n_parts = int(max(labels.max(initial=-1), face_part.max(initial=-1))) + 1
    sets = part_points(points, labels, n_parts) if cfg.support is SupportMode.part else [np.zeros((0, 3))] * n_parts
    prob = _Problem(
        faces=fc, face_part=face_part, table=incident_table(fc, k), coarse=xc.copy(),
        normals=normals, centroids=centroids, points=points, point_sets=sets,
        pairs=_sorted(_base_pairs(x0, cf, face_part, points, labels, cfg.support)), delta=np.full(len(cf), delta),
        tol=1e-9 * diag, planeless=planeless,
    )
    redirect = _planeless_redirect(cf, planeless)
    min_delta = cfg.min_clearance * diag
    x, worst = _solve(prob, xc, cfg)
    history, rounds = [], 0
    for rounds in range(1, cfg.repair_budget + 1):
        full = x[cluster]
        faces_o, pts_o, facts = probe.offenders(full, cf)
        selfx = cage_self_crossings(full, cf)
        facts["self_crossings"] = int(len(selfx))
        history.append(facts)
        if len(faces_o) == 0 and len(selfx) == 0:
            rounds -= 1
            break
        if _stalled(history, len(cf)):
            break
        if len(selfx):
            # step control: faces that cross each other give up part of their clearance
            hit = np.unique(selfx)
            prob.delta[hit] = np.maximum(0.5 * prob.delta[hit], min_delta)
        if len(faces_o):
            faces_o, pts_o = redirect(faces_o, pts_o)
            base = len(prob.points)
            prob.points = np.concatenate([prob.points, pts_o])
            new = np.stack([faces_o, base + np.arange(len(pts_o))], axis=1)
            pairs = np.concatenate([prob.pairs, new])
            prob.pairs = pairs[np.argsort(pairs[:, 0], kind="stable")]
        x, worst = _solve(prob, x, cfg)
    stats = {
        "plane_violation": worst, "repair_history": history, "support_pairs": int(len(prob.pairs)),
        "tied_vertices": int(len(x0) - k), "planeless_faces": int(planeless.sum()),
    }
    return Cage(vertices=x[cluster], faces=cf, face_part=coarse.cage.face_part), rounds, stats


def _sorted(pairs: np.ndarray) -> np.ndarray:
    """(k, 2) pairs sorted by face (stable)."""
    return pairs[np.argsort(pairs[:, 0], kind="stable")]


def _stalled(history: list[dict[str, int]], faces: int) -> bool:
    """Stop eq5's repair when it cannot converge: the cage crosses itself in
    more than a tenth of its faces, or two rounds brought no improvement."""
    last = history[-1]
    if last["self_crossings"] > 0.1 * faces:
        return True
    if len(history) < 3:
        return False
    score = [h["self_crossings"] + h["outside_points"] + h["mesh_edge_hits"] + h["cavity_points"] for h in history[-3:]]
    return score[2] >= score[0]


def _planeless_redirect(faces: np.ndarray, planeless: np.ndarray):
    """A function mapping (faces, points) offenders so that a point given to a
    planeless face goes to every face sharing a vertex with it instead."""
    if not np.any(planeless):
        return lambda f, p: (f, p)
    table = incident_table(faces, int(faces.max()) + 1)

    def redirect(f: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        bad = planeless[f]
        if not np.any(bad):
            return f, p
        around = table[faces[f[bad]]].reshape(int(bad.sum()), -1)  # (b, 3K)
        rep = np.repeat(np.flatnonzero(bad), around.shape[1])
        flat = around.ravel()
        ok = flat >= 0
        ok[ok] &= ~planeless[flat[ok]]
        return np.concatenate([f[~bad], flat[ok]]), np.concatenate([p[~bad], p[rep[ok]]])

    return redirect


def _inflate_parts(
    coarse: CoarseCage, face_part: np.ndarray, points: np.ndarray, labels: np.ndarray,
    probe: MeshProbe, delta: float, diag: float, cfg: InflateConfig,
) -> tuple[Cage, int, dict[str, Any]]:
    """Parts inflation; when manifold3d's simplification of the weld leaves the
    union crossing itself, the weld is redone without it (the same pieces when
    it is the first weld, else the whole pass)."""
    return _parts(coarse, face_part, points, labels, probe, delta, diag, cfg, split_depth=0)


def _inflate_split(
    coarse: CoarseCage, face_part: np.ndarray, points: np.ndarray, labels: np.ndarray,
    probe: MeshProbe, delta: float, diag: float, cfg: InflateConfig,
) -> tuple[Cage, int, dict[str, Any]]:
    """Parts inflation with concave pieces split (``cfg.split_depth`` cuts)."""
    return _parts(coarse, face_part, points, labels, probe, delta, diag, cfg, split_depth=cfg.split_depth)


def _parts(
    coarse: CoarseCage, face_part: np.ndarray, points: np.ndarray, labels: np.ndarray,
    probe: MeshProbe, delta: float, diag: float, cfg: InflateConfig, split_depth: int,
) -> tuple[Cage, int, dict[str, Any]]:
    args = (coarse, face_part, points, labels, probe, delta, diag, cfg)
    cage, rounds, stats = _inflate_parts_once(*args, cfg.weld_simplify * diag, split_depth)
    redone = stats.get("weld_simplify") == 0.0  # its first weld crossed: the rest was welded plainly
    if cfg.weld_simplify > 0 and not redone and len(cage_self_crossings(cage.vertices, cage.faces)):
        # a later (repair) weld crossed itself: the whole pass again without the simplification
        cage, rounds, stats = _inflate_parts_once(*args, 0.0, split_depth)
        stats["weld_simplify"] = 0.0
    return cage, rounds, stats


def _inflate_parts_once(
    coarse: CoarseCage, face_part: np.ndarray, points: np.ndarray, labels: np.ndarray,
    probe: MeshProbe, delta: float, diag: float, cfg: InflateConfig, simplify: float, split_depth: int,
) -> tuple[Cage, int, dict[str, Any]]:
    pieces = coarse_pieces(coarse.cage.vertices, coarse.cage.faces, face_part, cfg.piece_angle)
    index = {piece.part: k for k, piece in enumerate(pieces)}
    # every point supports the piece of the coarse face nearest to it (among parts with a piece)
    with_piece = np.isin(np.asarray(face_part), list(index))
    sub = np.flatnonzero(with_piece)
    pairs = nearest_face_pairs(coarse.cage.vertices, np.asarray(coarse.cage.faces)[sub], points)
    owner = np.asarray(face_part)[sub][pairs[:, 0]]
    support = [points[np.unique(pairs[owner == piece.part, 1])] for piece in pieces]
    if cfg.piece_planes is PiecePlanes.points:
        # the planes of each piece: the hull of its own points, facets merged within piece_angle
        # (a cavity this may leave inside is found by the probe's interior points)
        for piece, pts in zip(pieces, support):
            planes = support_planes(pts, cfg.piece_angle) if len(pts) >= 4 else None
            if planes is not None:
                piece.normals, piece.base, piece.center = planes
                piece.offsets = piece.base.copy()
    for piece, pts in zip(pieces, support):
        inflate_piece(piece, pts, delta + simplify, cfg.inward)
    if split_depth > 0 and cfg.piece_planes is PiecePlanes.points:
        pieces = split_concave(pieces, cfg.split_concavity * diag, split_depth, cfg.piece_angle, cfg.split_budget)
        for piece in pieces:
            inflate_piece(piece, piece.points, delta + simplify, cfg.inward)
    support = [piece.points for piece in pieces]
    solids: dict[int, tuple] = {}  # the pieces' solids, reused by the welds while a piece is unchanged
    v, f, fp, fk = weld(pieces, simplify, cfg.robust_hulls, solids)
    weld_simplify = simplify
    if simplify > 0 and len(cage_self_crossings(v, f)):
        # manifold3d's simplification made the union cross itself: these pieces (inflated
        # with the simplification's margin too) are welded without it from here on
        weld_simplify = 0.0
        v, f, fp, fk = weld(pieces, 0.0, cfg.robust_hulls, solids)
    history, rounds = [], 0
    for rounds in range(1, cfg.repair_budget + 1):
        faces_o, pts_o, facts = probe.offenders(v, f)
        history.append(facts)
        if len(faces_o) == 0:
            rounds -= 1
            break
        owner = fk[faces_o]
        touched = []
        for k in np.unique(owner[owner >= 0]).tolist():  # pieces: tens
            support[k] = np.concatenate([support[k], pts_o[owner == k]])
            inflate_piece(pieces[k], support[k], delta + simplify, cfg.inward)
            touched.append(k)
        if not touched:
            break
        v, f, fp, fk = weld(pieces, weld_simplify, cfg.robust_hulls, solids)
    stats = {"repair_history": history, "pieces": len(pieces)}
    if weld_simplify != simplify:
        stats["weld_simplify"] = weld_simplify
    return tidy_cage(Cage(vertices=v, faces=f, face_part=fp), cfg.tidy_tolerance * diag), rounds, stats


def _inflate_hull(
    coarse: CoarseCage, face_part: np.ndarray, points: np.ndarray, labels: np.ndarray,
    probe: MeshProbe, delta: float, diag: float, cfg: InflateConfig,
) -> tuple[Cage, int, dict[str, Any]]:
    """The last resort: one convex piece around all mesh points (a coarse
    hull: hull facets merged within ``cfg.piece_angle``), pushed out by Δd."""
    planes = support_planes(points, cfg.hull_angle)
    if planes is None:
        raise StageError("inflate", "the mesh points span no volume")
    normals, offsets, center = planes
    piece = Piece(-1, normals, offsets, offsets.copy(), center)
    inflate_piece(piece, points, delta, inward=False)
    v, f, _, _ = weld([piece], 0.0)
    cage = tidy_cage(Cage.unlabelled(v, f), cfg.tidy_tolerance * diag)
    return cage, 0, {"repair_history": [], "planes": int(len(normals))}


def _inflate_mesh(
    coarse: CoarseCage, face_part: np.ndarray, points: np.ndarray, labels: np.ndarray,
    probe: MeshProbe, delta: float, diag: float, cfg: InflateConfig,
) -> tuple[Cage, int, dict[str, Any]]:
    """The mesh itself, every vertex pushed out by Δd along its (area-weighted)
    normal — each incident face plane moves out by Δd × the cosine between
    the normals; for meshes of at most ``cfg.mesh_max_faces`` faces (an
    already coarse mesh is its own tightest cage).  Whether it encloses
    without crossing itself (thin features, sharp creases) is left to the
    verification, before any decimation."""
    mv, mf = probe.vertices, probe.faces
    if len(mf) > cfg.mesh_max_faces:
        raise StageError("inflate", f"the mesh has {len(mf)} faces (mesh method: at most {cfg.mesh_max_faces})")
    from o3dcage.inflate.shrink import vertex_normals

    v = mv + max(delta, cfg.min_clearance * diag) * vertex_normals(mv, mf)
    vlab = labels[: len(mv)]
    return Cage(vertices=v, faces=mf, face_part=vlab[mf[:, 0]].astype(np.int32)), 0, {"repair_history": []}


class _Checker:
    """Exact verification of cages against one mesh (its manifold3d object and
    Open3D scene built once): ``checker(v, f) -> Verification``."""

    def __init__(self, mv: np.ndarray, mf: np.ndarray, verify_cfg: VerifyConfig, scene) -> None:
        from o3dcage.geometry.manifold_ops import to_manifold

        self.mv, self.mf, self.cfg, self.scene = mv, mf, verify_cfg, scene
        self.manifold = to_manifold(mv, mf)

    def __call__(self, v: np.ndarray, f: np.ndarray) -> Verification:
        return verify_arrays(self.mv, self.mf, v, f, self.cfg, mesh_manifold=self.manifold, mesh_scene=self.scene)


class _Presumed:
    """Stand-in for :class:`_Checker` on the intermediate cages of the decimation
    ladder: every cage is taken as verified (its c/v measured, nothing else).
    :func:`_decimate` verifies the cage the ladder ends with exactly and runs the
    ladder again with the exact checker when that fails."""

    def __init__(self, volume: float) -> None:
        self.mesh_volume = float(volume)

    def __call__(self, v: np.ndarray, f: np.ndarray) -> Verification:
        cage_volume = mesh_volume(v, f)
        return Verification(
            watertight=True, enclosing=True, self_intersecting=False, cage_volume=cage_volume,
            mesh_volume=self.mesh_volume, volume_ratio=cage_volume / self.mesh_volume, faces=int(len(f)),
            outside_volume=0.0, max_outside_distance=0.0, min_gap=float("nan"), vertices=int(len(v)),
            details={"presumed": True},
        )


def _decimate(
    cage: Cage, shape: Shape, probe: MeshProbe, cfg: InflateConfig, verify: _Checker
) -> tuple[Cage, Verification | None, dict[str, Any]]:
    """The decimation ladder of :func:`_decimate_ladder` with its intermediate
    cages presumed verified and the last one verified exactly; when that one
    fails, the ladder runs again verifying every cage (each one that verifies
    is then a fallback, a failing one stops the refinement).  On the measured
    meshes no intermediate cage ever failed (the shrink and the mesh collapses
    test locally; the decimation encloses the cage it simplifies), and the
    exact checks were a tenth of the ladder's time.  The cage returned is
    always verified exactly; it is the eager ladder's cage whenever no
    intermediate cage would fail (one that would is not repaired on the
    presumed run: when the cages after it still end verified, those are
    kept).  The facts say which way it went (``verified``: ``last`` or
    ``every``; ``presumed_failed``: the facts of a presumed run's failing
    last cage, else None; rows of a presumed run carry ``presumed``)."""
    out, ver, facts = _decimate_ladder(cage, shape, probe, cfg, _Presumed(shape.volume))
    if ver is not None:
        exact = verify(out.vertices, out.faces)
        if exact.ok:
            facts.update(verified="last", presumed_failed=None)
            return out, exact, facts
        failed = {"faces": exact.faces, "volume_ratio": exact.volume_ratio, "watertight": exact.watertight,
                  "enclosing": exact.enclosing, "self_intersecting": exact.self_intersecting}
    else:
        failed = None
    out, ver, facts = _decimate_ladder(cage, shape, probe, cfg, verify)
    facts.update(verified="every", presumed_failed=failed)
    return out, ver, facts


def _decimate_ladder(
    cage: Cage, shape: Shape, probe: MeshProbe, cfg: InflateConfig,
    verify: Callable[[np.ndarray, np.ndarray], Verification],
) -> tuple[Cage, Verification | None, dict[str, Any]]:
    """Enclosing decimation of a verified cage down to ``cfg.max_faces``
    (:mod:`o3dcage.inflate.decimate`), interleaved with shrinking back onto the mesh
    (:mod:`o3dcage.inflate.shrink`).

    Rounds of (decimate with each collapse adding at most
    ``cfg.decimate_max_cost`` × the mesh volume, then shrink, then verify; at
    most ``cfg.shrink_rounds`` per level) run until the target is met; a level
    whose rounds stall above it first gets collapses tested against the mesh
    (from ``cfg.mesh_collapse_level`` on), then the cap grows by
    ``cfg.decimate_cap_growth`` (at most ``cfg.decimate_cap_levels`` times), so
    a shape that cannot be wrapped in ``max_faces`` faces without a large
    bulge keeps more faces.  A shrunk cage that leaks is put back around the
    leak (``cfg.shrink_repairs`` times) before the shrink is undone.  Every
    intermediate cage that verifies is a fallback; the last verified one is
    returned with its verification; a round whose cage fails stops the
    refinement.  Face parts follow the nearest face of the input cage.
    ``verify(v, f) -> Verification``: a :class:`_Checker` or a :class:`_Presumed`
    (leaks are then neither found nor repaired: the caller checks the result)."""
    from scipy.spatial import cKDTree

    from o3dcage.inflate.shrink import MeshSide, revert_near, shrink_cage

    mv = np.asarray(shape.vertices, dtype=np.float64)
    mf = np.asarray(shape.faces, dtype=np.int64)
    diag = shape.bbox_diagonal
    cap = cfg.decimate_max_cost * abs(shape.volume)
    clearance = cfg.delta * diag
    v, f = np.asarray(cage.vertices, dtype=np.float64), np.asarray(cage.faces, dtype=np.int64)
    best = None
    facts: dict[str, Any] = {"rounds": [], "shrink": []}
    side = MeshSide(mv, mf, probe.points, probe.scene)  # the mesh side of the shrink / mesh-collapse tests

    def shrink_and_verify(
        v2: np.ndarray, f2: np.ndarray, sweeps: int | None = None
    ) -> tuple[np.ndarray, Verification, bool]:
        """Shrink (``sweeps``; by default cfg.shrink_sweeps, cfg.shrink_sweeps_between while
        above max_faces) and verify; the shrink's tests are local (float32 rays), so when
        its cage fails the unshrunk one is verified instead (then True)."""
        if sweeps is None:
            sweeps = cfg.shrink_sweeps if len(f2) <= cfg.max_faces else cfg.shrink_sweeps_between
        if cfg.shrink_sweeps <= 0 or sweeps <= 0:
            return v2, verify(v2, f2), False
        v3, sfacts = shrink_cage(v2, f2, mv, mf, probe.points, clearance, sweeps=sweeps, mesh_side=side)
        facts["shrink"].append(sfacts)
        ver = verify(v3, f2)
        for _ in range(cfg.shrink_repairs):
            if ver.ok or not ver.watertight or ver.self_intersecting:
                break
            # the mesh pokes out somewhere: the vertices around it go back, the rest stay shrunk
            leaks = outside_points(mv, mf, v3, f2, verify.manifold)  # (a _Presumed never fails)
            if len(leaks) == 0:
                break
            v3 = revert_near(v3, v2, f2, leaks, rings=1)
            ver = verify(v3, f2)
            sfacts["repairs"] = sfacts.get("repairs", 0) + 1
        if ver.ok:
            return v3, ver, False
        return v2, verify(v2, f2), True

    def collapse_on_mesh(v0: np.ndarray, f0: np.ndarray, level: int):
        """Collapses tested against the mesh (this level's cap), shrink, verify:
        (vertices, faces, verification) when they verify with fewer faces, else None."""
        from o3dcage.inflate.mesh_collapse import collapse_against_mesh

        v2, f2, mfacts = collapse_against_mesh(
            v0, f0, side, cfg.max_faces, clearance,
            max_cost=cap * cfg.decimate_cap_growth**level,
        )
        mfacts["level"] = level
        facts.setdefault("mesh_collapse", []).append(mfacts)
        if len(f2) >= len(f0):
            return None
        v2, ver, rejected = shrink_and_verify(v2, f2)
        mfacts.update(faces=int(len(f2)), volume_ratio=ver.volume_ratio, ok=ver.ok, shrink_rejected=rejected)
        if ver.details.get("presumed"):
            mfacts["presumed"] = True
        if not ver.ok:
            mfacts.update(watertight=ver.watertight, enclosing=ver.enclosing,
                          self_intersecting=ver.self_intersecting, outside_volume=ver.outside_volume,
                          max_outside_distance=ver.max_outside_distance)
            return None
        return v2, f2, ver

    done = False  # the target is met, or a cage failed its verification
    for level in range(cfg.decimate_cap_levels + 1):  # the cap grows by decimate_cap_growth per level
        for _ in range(max(1, cfg.shrink_rounds)):  # rounds of decimate + shrink at this cap
            if len(f) > cfg.max_faces:
                v2, f2, dfacts = decimate_enclosing(
                    v, f, cfg.max_faces, clearance=cfg.tidy_tolerance * diag,
                    max_cost=cap * cfg.decimate_cap_growth**level, lp_planes=cfg.decimate_lp_planes,
                    lp_faces_factor=cfg.decimate_lp_faces, max_rounds=cfg.decimate_rounds,
                )
                facts["rounds"].append(dict(dfacts, level=level))
            else:
                v2, f2 = v, f  # already at the target: shrink it once
            v2, ver, rejected = shrink_and_verify(v2, f2)
            row = {"faces": int(len(f2)), "volume_ratio": ver.volume_ratio, "ok": ver.ok}
            if ver.details.get("presumed"):
                row["presumed"] = True
            if rejected:
                row["shrink_rejected"] = True
            facts["rounds"].append(row)
            if not ver.ok:
                done = True
                break
            progress = len(f2) < len(f)
            v, f = v2, f2
            best = (v, f, ver)
            if len(f) <= cfg.max_faces:
                done = True
            if done or not progress:
                break
        if done:
            break
        # stuck at this level: collapses tested against the mesh rather than the old cage
        # (from cfg.mesh_collapse_level on), then dearer enclosing collapses
        if cfg.mesh_collapse and level >= cfg.mesh_collapse_level:
            got = collapse_on_mesh(v, f, level)
            if got is not None:
                v, f, _ = best = got
                if len(f) <= cfg.max_faces:
                    break
    if best is None:
        return cage, None, facts
    v, f, ver = best
    if len(f) > cfg.max_faces and cfg.shrink_sweeps > cfg.shrink_sweeps_between:
        # stalled above the target: the last cage gets the full shrink too
        v3, ver3, rejected = shrink_and_verify(v, f, sweeps=cfg.shrink_sweeps)
        facts["final_shrink"] = {"ok": ver3.ok, "rejected": rejected, "volume_ratio": ver3.volume_ratio}
        if ver3.details.get("presumed"):
            facts["final_shrink"]["presumed"] = True
        if ver3.ok:
            v, ver = v3, ver3
    _, nearest = cKDTree(np.asarray(cage.vertices)[np.asarray(cage.faces)].mean(axis=1)).query(v[f].mean(axis=1))
    return Cage(vertices=v, faces=f, face_part=np.asarray(cage.face_part)[nearest]), ver, facts


def inflate_cage(
    shape: Shape, coarse: CoarseCage, cfg: InflateConfig, verify_cfg: VerifyConfig
) -> InflationResult:
    """Inflate ``coarse`` around ``shape`` (both in unit space); see module doc."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    mv = np.asarray(shape.vertices, dtype=np.float64)
    mf = np.asarray(shape.faces, dtype=np.int64)
    diag = float(np.linalg.norm(mv.max(axis=0) - mv.min(axis=0)))
    delta = cfg.delta * diag
    vpart = np.asarray(coarse.vertex_part, dtype=np.int64)
    cage_in = coarse.cage
    cleaned = clean_cage(coarse.cage, cfg.coarse_simplify * diag)
    welded = weld_close_vertices(cleaned.vertices, cleaned.faces, cleaned.face_part, cfg.tie_tolerance * diag)
    if welded is not None:
        cleaned = Cage(vertices=welded[0], faces=welded[1], face_part=welded[2])
    coarse = CoarseCage(cage=cleaned, vertex_part=vpart, part_kind=coarse.part_kind)
    points, labels = surface_points(mv, mf, vpart, cfg.point_spacing * diag, cfg.point_budget)
    _, centroids, _ = face_frames(coarse.cage.vertices, coarse.cage.faces)
    n_parts = int(max(vpart.max(initial=-1), np.asarray(coarse.cage.face_part).max(initial=-1))) + 1
    counts = np.bincount(labels[labels >= 0], minlength=n_parts)
    face_part = resolve_face_parts(
        coarse.cage.face_part, centroids, mv, vpart, [np.zeros((c, 3)) for c in counts]
    )
    probe = MeshProbe(mv, mf, points, interior=coarse.cage.vertices)
    verify = _Checker(mv, mf, verify_cfg, probe.scene)
    stats: dict[str, Any] = {
        "coarse_faces_in": int(len(cage_in.faces)),
        "coarse_faces": int(len(coarse.cage.faces)),
        "coarse_welded": welded is not None,
        "points": int(len(points)),
        "time_setup": time.perf_counter() - t0,
    }
    methods = [InflateMethod(m) for m in cfg.methods]
    if not methods:
        methods = [InflateMethod.eq5]
    runners = {
        InflateMethod.eq5: _inflate_eq5,
        InflateMethod.split: _inflate_split,
        InflateMethod.parts: _inflate_parts,
        InflateMethod.hull: _inflate_hull,
        InflateMethod.mesh: _inflate_mesh,
    }

    def convex_hull_ratio() -> float:
        """Volume of the mesh's convex hull over the mesh's (qhull): no cage holding it is tighter."""
        from scipy.spatial import QhullError

        from o3dcage.geometry.hulls import qhull_volume

        try:
            return qhull_volume(mv) / abs(shape.volume)
        except (QhullError, ValueError):
            return 0.0

    def attempt(method: InflateMethod, beat: float = np.inf, run_cfg: InflateConfig = cfg):
        """Build, refine and verify one method's cage: (cage, verification, rounds, method) or None.

        A competitor whose cage as built is already at least as loose as
        ``beat`` (the c/v to beat) stops there (None): decimation only grows
        a cage, and the shrink after it barely moves the vertices of a hull
        (they sit on the mesh's extreme points).  The hull is not even built
        when the mesh's convex hull (which it holds) is already that loose.  A parts / split cage that
        fails crossing itself is built once more with qhull's piece hulls
        (``robust_hulls``: manifold3d's hull can fold on near-degenerate
        points); the first try's facts go under ``first_try``."""
        t1 = time.perf_counter()
        if method is InflateMethod.hull and np.isfinite(beat):
            # the hull cage holds the mesh's convex hull: when that is already as loose, it is not built
            bound = convex_hull_ratio()
            if bound >= beat * (1.0 + 1e-4):
                stats[method.value] = {"ok": False, "time": time.perf_counter() - t1, "convex_hull_ratio": bound,
                                       "skipped": f"convex hull c/v {bound:.3f} >= {beat:.3f} to beat"}
                return None
        try:
            cage, rounds, facts = runners[method](coarse, face_part, points, labels, probe, delta, diag, run_cfg)
        except StageError as exc:  # this method could not build a cage: try the next one
            stats[method.value] = {"ok": False, "error": exc.message, "time": time.perf_counter() - t1}
            return None
        t2 = time.perf_counter()
        facts.update(time=t2 - t1, faces_built=int(len(cage.faces)))
        built_ratio = mesh_volume(cage.vertices, cage.faces) / abs(shape.volume)
        facts["volume_ratio_built"] = built_ratio
        if built_ratio >= beat:
            facts.update(ok=False, skipped=f"built c/v {built_ratio:.3f} >= {beat:.3f} to beat")
            stats[method.value] = facts
            return None
        verification = None
        if method is InflateMethod.mesh:
            # an offset mesh may cross itself: verify before refining it
            verification = verify(cage.vertices, cage.faces)
        if (verification is None or verification.ok) and (len(cage.faces) > cfg.max_faces or cfg.shrink_sweeps > 0):
            verification = None
            # decimate / shrink first and verify the result; the cage as built is verified
            # only when that fails (it is then the fallback)
            fewer, fewer_v, dfacts = _decimate(cage, shape, probe, cfg, verify)
            if fewer_v is not None:
                cage, verification = fewer, fewer_v
            dfacts.update(ok=fewer_v is not None, time=time.perf_counter() - t2)
            facts["decimate"] = dfacts
        t3 = time.perf_counter()
        if verification is None:
            verification = verify(cage.vertices, cage.faces)
        facts.update(time_verify=time.perf_counter() - t3, ok=verification.ok,
                     volume_ratio=verification.volume_ratio, faces=verification.faces)
        stats[method.value] = facts
        if (not verification.ok and verification.self_intersecting and not run_cfg.robust_hulls
                and method in (InflateMethod.parts, InflateMethod.split)):
            retry = attempt(method, beat, replace(run_cfg, robust_hulls=True))
            stats[method.value]["first_try"] = {
                "ok": False, "self_intersecting": True, "volume_ratio": verification.volume_ratio,
                "faces": verification.faces, "time": facts["time"],
            }
            if retry is not None:
                return retry
        return cage, verification, rounds, method

    def score(res) -> tuple[float, int]:
        """The tighter cage first, then fewer faces (a cage stays above max_faces only
        where every further collapse would add more than the growing cap allows)."""
        return res[1].volume_ratio, res[1].faces

    result = None
    for method in methods:
        res = attempt(method)
        if res is None:
            continue
        result = res
        if res[1].ok:
            break
    if result is not None and result[1].ok:
        # cheap competitors (cfg.compete) also run; the best verified cage wins
        for method in [InflateMethod(m) for m in cfg.compete]:
            if method.value in stats:
                continue
            res = attempt(method, beat=result[1].volume_ratio)
            if res is not None and res[1].ok and score(res) < score(result):
                result = res
    if result is None:
        raise StageError(
            "inflate", "no inflation method produced a cage: "
            + "; ".join(f"{m}: {stats[m.value].get('error', '?')}" for m in methods),
        )
    cage, verification, rounds, method = result
    stats["method"] = method.value
    stats["time_total"] = time.perf_counter() - t0
    stats["cpu_total"] = time.process_time() - c0
    return InflationResult(
        cage=cage, verification=verification, iterations=cfg.iterations, repair_rounds=rounds, stats=stats
    )
