"""The eq5 method: the paper's Sec. 3.6 on the coarse cage's own faces.

1. every face gets its anchor plane from the farthest mesh point of its part
   along its normal (:mod:`o3dcage.inflate.anchors`; ``cfg.eq5.support`` picks
   the paper's whole part M' or the points nearest to the face);
2. all vertices move at once to the sparse least-squares solution of Eq. 5
   (``cfg.eq5.iterations`` passes, each on the faces' current normals), then to
   the exact one-sided projection onto their planes
   (:mod:`o3dcage.inflate.solve`): every face ends on the outer side of its
   anchor plane;
3. repair rounds (≤ ``cfg.repair_budget``): :class:`o3dcage.inflate.probe.MeshProbe`
   finds every place where the mesh still crosses or lies outside the cage and
   gives those points to the faces involved (targeted anchor updates over all
   mesh points, local by construction); faces that cross each other give up
   half their clearance (step control); the solve runs again.  A repair that
   stalls stops early.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from o3dcage.config import InflateConfig, SupportMode
from o3dcage.inflate.anchors import anchor_offsets, face_support, nearest_face_pairs, part_points
from o3dcage.inflate.built import BuiltCage, Eq5Facts, InflationInputs, RepairRound
from o3dcage.inflate.clean import triangle_heights
from o3dcage.inflate.probe import cage_self_crossings
from o3dcage.geometry.welding import vertex_clusters
from o3dcage.inflate.solve import face_frames, incident_table, project_feasible, solve_planes
from o3dcage.records import Cage

#: (faces (k,), points (k, 3)) offenders -> the same with the planeless faces' points moved to their neighbours
Redirect = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(slots=True)
class _Problem:
    """Data of one eq5 inflation; ``points``/``pairs``/``delta`` change in the repair rounds."""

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
    """Eq. 5: ``cfg.eq5.iterations`` passes of anchors + sparse least squares.

    With ``cfg.eq5.update_normals`` each pass takes the faces' current normals
    (a face whose normal turned by more than 60° keeps its coarse one) and
    ends with the one-sided projection; otherwise the coarse normals are kept
    and the passes only reweight the normal term, with one projection at the
    end.  Returns (c, 3) vertices and the worst remaining plane violation."""
    eq5 = cfg.eq5
    y = x
    normals = prob.normals
    violation = np.zeros(1)
    for it in range(eq5.iterations):
        if eq5.update_normals and it > 0:
            current, _, _ = face_frames(y, prob.faces)
            keep = np.einsum("fd,fd->f", current, prob.normals) > 0.5
            normals = np.where(keep[:, None], current, prob.normals)
        offsets = _planes(prob, normals, cfg)
        y = solve_planes(y, prob.faces, normals, offsets, eq5.lambda_normal, eq5.plane_weight, reference=prob.coarse)
        if eq5.update_normals or it == eq5.iterations - 1:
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


def _sorted(pairs: np.ndarray) -> np.ndarray:
    """(k, 2) pairs sorted by face (stable)."""
    return pairs[np.argsort(pairs[:, 0], kind="stable")]


def _stalled(history: list[RepairRound], faces: int) -> bool:
    """Stop eq5's repair when it cannot converge: the cage crosses itself in
    more than a tenth of its faces, or two rounds brought no improvement."""
    if history[-1].self_crossings > 0.1 * faces:
        return True
    if len(history) < 3:
        return False
    score = [h.misses for h in history[-3:]]
    return score[2] >= score[0]


def _planeless_redirect(faces: np.ndarray, planeless: np.ndarray) -> Redirect:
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


@dataclass(frozen=True, eq=False, slots=True)
class _Ties:
    """Coarse vertices closer than the tie tolerance move as one: cluster (c,) of
    every vertex, the clusters' mean positions (k, 3), the faces over the
    clusters (f, 3), and the faces thinner than the tolerance (no plane)."""

    cluster: np.ndarray
    centers: np.ndarray
    faces: np.ndarray
    planeless: np.ndarray


def _ties(x0: np.ndarray, cf: np.ndarray, tie: float) -> _Ties:
    cluster = vertex_clusters(x0, tie)
    k = int(cluster.max()) + 1
    xc = np.zeros((k, 3))
    np.add.at(xc, cluster, x0)
    xc /= np.bincount(cluster, minlength=k)[:, None]
    return _Ties(cluster, xc, cluster[cf], triangle_heights(x0, cf) < tie)


def _problem(inputs: InflationInputs, x0: np.ndarray, cf: np.ndarray, ties: _Ties, cfg: InflateConfig) -> _Problem:
    """The eq5 problem on the tied coarse cage x0 (c, 3), cf (f, 3)."""
    face_part, points, labels = inputs.face_part, inputs.points, inputs.labels
    normals, centroids, _ = face_frames(x0, cf)
    k = len(ties.centers)
    n_parts = int(max(labels.max(initial=-1), face_part.max(initial=-1))) + 1
    support = cfg.eq5.support
    sets = part_points(points, labels, n_parts) if support is SupportMode.part else [np.zeros((0, 3))] * n_parts
    return _Problem(
        faces=ties.faces, face_part=face_part, table=incident_table(ties.faces, k), coarse=ties.centers.copy(),
        normals=normals, centroids=centroids, points=points, point_sets=sets,
        pairs=_sorted(_base_pairs(x0, cf, face_part, points, labels, support)), delta=np.full(len(cf), inputs.delta),
        tol=1e-9 * inputs.diag, planeless=ties.planeless,
    )


def _give_points(prob: _Problem, faces_o: np.ndarray, pts_o: np.ndarray) -> None:
    """Add the offending points to the problem, each supporting its face."""
    base = len(prob.points)
    prob.points = np.concatenate([prob.points, pts_o])
    new = np.stack([faces_o, base + np.arange(len(pts_o))], axis=1)
    pairs = np.concatenate([prob.pairs, new])
    prob.pairs = pairs[np.argsort(pairs[:, 0], kind="stable")]


def build_eq5(inputs: InflationInputs, cfg: InflateConfig) -> BuiltCage:
    """The eq5 cage: the coarse cage's faces on their anchor planes, repaired (module doc)."""
    coarse = inputs.coarse
    x0 = np.array(coarse.cage.vertices, dtype=np.float64, copy=True)
    cf = np.asarray(coarse.cage.faces, dtype=np.int64)
    # near-coincident vertices move as one; faces thinner than that have no plane
    ties = _ties(x0, cf, cfg.clean.tie_tolerance * inputs.diag)
    prob = _problem(inputs, x0, cf, ties, cfg)
    redirect = _planeless_redirect(cf, ties.planeless)
    min_delta = cfg.min_clearance * inputs.diag
    x, worst = _solve(prob, ties.centers, cfg)
    history: list[RepairRound] = []
    rounds = 0
    for rounds in range(1, cfg.repair_budget + 1):
        full = x[ties.cluster]
        found = inputs.probe.offenders(full, cf)
        selfx = cage_self_crossings(full, cf)
        history.append(RepairRound.of(found, self_crossings=int(len(selfx))))
        if len(found.faces) == 0 and len(selfx) == 0:
            rounds -= 1
            break
        if _stalled(history, len(cf)):
            break
        if len(selfx):
            # step control: faces that cross each other give up part of their clearance
            hit = np.unique(selfx)
            prob.delta[hit] = np.maximum(0.5 * prob.delta[hit], min_delta)
        if len(found.faces):
            _give_points(prob, *redirect(found.faces, found.points))
        x, worst = _solve(prob, x, cfg)
    facts = Eq5Facts(plane_violation=worst, repair_history=tuple(history), support_pairs=int(len(prob.pairs)),
                     tied_vertices=int(len(x0) - len(ties.centers)), planeless_faces=int(ties.planeless.sum()))
    return BuiltCage(Cage(vertices=x[ties.cluster], faces=cf, face_part=coarse.cage.face_part), rounds, facts)
