"""Shrinking-ball medial axis (Ma, Bae & Choi 2012) with an Embree start.

For every surface sample ``p`` with outward normal ``n`` we want the largest
ball tangent at ``p`` with its centre on the inward normal, ``c = p - r n``,
that contains no sample.  A sample ``q`` lies inside that ball exactly when
``r > r_q = |q - p|² / (2 (q - p)·(-n))`` (the ``d / (2 cos θ)`` formula), so the
answer is ``r(p) = min_q r_q``; Ma et al. reach it by repeatedly shrinking the
ball to pass through the sample nearest to its centre.

1. **Initial ball from a ray.**  A ray from ``p`` along ``-n`` (Embree, via
   :mod:`o3dcage.geometry.raycast`) first meets the surface at distance ``t``.  The ball
   through ``p`` and that hit point has radius ``t / 2`` (``θ = 0`` above), so
   ``r0 = t / 2`` bounds the medial radius from above: on tubes and spheres it
   is already the answer.  The hit also decides whether the ball is inside
   the shape: the centre lies on the open segment from ``p`` to the hit,
   which is inside the solid exactly when the ray leaves through the *back*
   of the hit triangle.  Rays that miss, or meet a triangle from the front
   (an inconsistent normal, a sliver between touching parts), give no ball:
   this is how centres outside the shape are dropped.

2. **Shrinking** (``method=tree``, default).  ``min_q r_q`` is found for all
   samples at once by a bound search in :class:`~o3dcage.medial.surface_tree.SurfaceTree`,
   a kd-tree whose nodes carry fitted slab / spherical-shell / cylindrical-shell
   bounds.  This is what defuses the known trap of kd-tree shrinking: with
   axis-aligned boxes, a centre nearly equidistant from many samples (a
   sphere's centre, a cylinder's axis) forces a visit of almost every leaf
   (0.5 ms per query at a 50k-sample sphere's centre with scipy's cKDTree),
   while a spherical shell bound discards the whole sphere at its root.  The
   search runs in two passes: first for one seed sample per leaf, then for
   the others starting from the seeds' contacts nearby (any sample ``q``
   gives the upper bound ``r_q``; a neighbour's contact gives a nearly tight
   one), which prunes most of the tree from the start.  Measured with 50k
   samples: 10 visited (query, node) pairs per sample on a sphere, about 130
   on a capsule, 140-170 on animal meshes; the cKDTree alternative below is
   9-40 times slower on the same samples (scripts/bench_medial.py).

   **Depth tolerance.**  A sample only blocks a ball when it lies deeper
   inside than ``ε = cfg.tolerance · r`` with ``r`` an estimate of the ball's
   radius (``r0`` for the seeds, the neighbours' bound for the others; balls
   that still end far below their estimate are searched again with ``ε``
   from their final radius).  Without it, faceted curved meshes
   give the exact but useless answer of the *polyhedral* medial axis: a
   sample next to a slightly convex edge is limited by a neighbour on the
   next facet lying only ~1e-4 inside its ball.  The balls tangent at ``p``
   that admit no sample deeper than ε are exactly the balls tangent at
   ``p - ε n`` that admit none, enlarged by ε, so the tree search stays exact
   (and its balls nested) from the offset point.

   ``method=kdtree`` is the straightforward alternative kept for comparison:
   Ma et al.'s iteration with scipy's ``cKDTree`` — query the sample nearest
   to the centre within ``r (1 - cfg.tolerance)``, shrink to the ball through it, repeat —
   vectorised over all samples with an active mask, from the same Embree start.

3. **Denoising.**  A ball is kept when (a) its separation angle — the angle
   at the centre between the two contacts ``p`` and ``q`` — is at least
   ``cfg.min_separation_deg`` (small angles come from tessellation and noise,
   e.g. a sample next to a convex edge of a faceted surface limited by the
   neighbouring facet, not from two distinct sides of the shape), and (b) its
   radius is at least ``cfg.min_radius`` and at least ``cfg.min_radius_spacing``
   times the mean sample spacing (smaller balls are below the sampling
   resolution).

The second contact of a ball that kept its ray bound is the sample nearest to
the ray's hit point.  Nothing is random; the output is deterministic.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from o3dcage.config import MedialConfig, MedialMethod
from o3dcage.errors import StageError
from o3dcage.geometry.normals import face_areas
from o3dcage.geometry.raycast import RayScene
from o3dcage.records import MedialAxis, Samples, Shape
from o3dcage.medial.surface_tree import SurfaceTree, shrink_radius_to


@dataclass(frozen=True, slots=True)
class ShrinkResult:
    """Raw shrinking-ball output for every sample, before denoising.

    radius: (k,) float64 (``nan`` where no ball); contact: (k,) int64 second
    contact sample (-1 where none); valid: (k,) bool — the inward ray left
    the solid through a back face and the ball converged; work: int — kd-tree
    queries (``kdtree``) or visited (query, node) pairs (``tree``).
    """

    radius: np.ndarray
    contact: np.ndarray
    valid: np.ndarray
    work: int


def surface_area(shape: Shape) -> float:
    """Total triangle area of ``shape`` (unit-sphere space)."""
    return float(face_areas(shape.vertices, shape.faces).sum())


def initial_balls(shape: Shape, samples: Samples, ray_offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Embree start: half the inward hit distance of every sample.

    Returns ((k,) float64 radius ``t / 2`` (``nan`` where invalid), (k,) bool
    valid (hit from inside), (k, 3) float64 hit points).
    """
    points = np.asarray(samples.points, dtype=np.float64)
    normals = np.asarray(samples.normals, dtype=np.float64)
    scene = RayScene(shape.vertices, shape.faces)
    hits = scene.first_hits(points - ray_offset * normals, -normals)
    valid = hits.hit & hits.backface
    dist = np.where(valid, hits.distance + ray_offset, np.nan)
    hit_points = points - np.nan_to_num(dist)[:, None] * normals
    return 0.5 * dist, valid, hit_points


@dataclass(frozen=True, eq=False, slots=True)
class _Balls:
    """The balls of the tree search, one per sample (arrays updated in place).

    points, inward: (k, 3) float64 samples and unit inward normals; eps: (k,) depth
    tolerance; origin: (k, 3) the tangent points offset by ``eps`` inward; radius: (k,)
    the current bound (from ``origin`` until the search ends, then plus ``eps``);
    contact: (k,) int64 the sample that limits it (-1: the ray bound).
    """

    points: np.ndarray
    inward: np.ndarray
    eps: np.ndarray
    origin: np.ndarray
    radius: np.ndarray
    contact: np.ndarray


@dataclass(frozen=True, eq=False, slots=True)
class _Leaves:
    """The leaves of a SurfaceTree: seed_pos (l,) the tree position of each leaf's
    seed (its first sample), leaf_of (n,) the leaf of each tree position."""

    seed_pos: np.ndarray
    leaf_of: np.ndarray

    @staticmethod
    def of(tree: SurfaceTree) -> "_Leaves":
        starts = tree.level_starts(tree.levels)
        return _Leaves(seed_pos=starts[:-1], leaf_of=np.repeat(np.arange(len(starts) - 1), np.diff(starts)))


def _shrink_tree(
    points: np.ndarray, normals: np.ndarray, r0: np.ndarray, valid: np.ndarray, cfg: MedialConfig
) -> tuple[np.ndarray, np.ndarray, int]:
    """Two-pass exact search from the offset points; returns (radius, contact (-1 = ray bound), pairs).

    A sample only counts as inside a ball when it is deeper than
    ``ε = cfg.tolerance · r`` (``r`` the estimated radius); the balls tangent at ``p`` that exclude every
    sample deeper than ε are exactly the balls tangent at ``p' = p - ε n`` that
    exclude every sample, plus ε — so the search runs exactly from ``p'``.
    Balls that end far below ``r0`` are searched again with ``ε`` from their
    own radius, so that ε stays within a factor 2 of ``cfg.tolerance · r``.
    """
    tree = SurfaceTree(points, normals, leaf_size=cfg.leaf_size, workers=cfg.workers)
    eps = np.where(valid, cfg.tolerance * np.nan_to_num(r0), 0.0)
    inward = -normals
    balls = _Balls(points, inward, eps, points + eps[:, None] * inward, r0 - eps,
                   np.full(len(points), -1, dtype=np.int64))
    leaves = _Leaves.of(tree)
    pairs = _shrink_seeds(tree, balls, leaves, valid, cfg)
    pairs += _shrink_from_seeds(tree, balls, leaves, r0, valid, cfg)
    np.add(balls.radius, balls.eps, out=balls.radius)
    pairs += _redo_small_balls(tree, balls, valid, cfg)
    return balls.radius, balls.contact, pairs


def _shrink_seeds(tree: SurfaceTree, balls: _Balls, leaves: _Leaves, valid: np.ndarray, cfg: MedialConfig) -> int:
    """The first pass: one seed sample per leaf, from its ray bound; returns the pairs visited."""
    seeds = tree.order[leaves.seed_pos]
    seeds = seeds[valid[seeds]]
    r, c, pairs = tree.shrink(balls.origin[seeds], balls.inward[seeds], balls.radius[seeds], None, 0.0, cfg.workers)
    balls.radius[seeds], balls.contact[seeds] = r, c
    return pairs


def _shrink_from_seeds(
    tree: SurfaceTree, balls: _Balls, leaves: _Leaves, r0: np.ndarray, valid: np.ndarray, cfg: MedialConfig
) -> int:
    """The second pass: the other samples start from the contacts of the seeds of
    nearby leaves, with ε from the neighbours' estimate of the final radius rather
    than from r0; returns the pairs visited."""
    points, inward, eps, origin = balls.points, balls.inward, balls.eps, balls.origin
    is_seed = np.zeros(len(points), dtype=bool)
    is_seed[leaves.seed_pos] = True
    rest_pos = np.flatnonzero(~is_seed)
    rest = tree.order[rest_pos]
    keep = valid[rest]
    rest, rest_pos = rest[keep], rest_pos[keep]
    n_leaves = len(leaves.seed_pos)
    group = 1 << min(cfg.seed_leaves_log2, tree.levels)
    seed_contact = np.full(n_leaves, -1, dtype=np.int64)
    seed_contact[leaves.leaf_of[leaves.seed_pos]] = balls.contact[tree.order[leaves.seed_pos]]
    base = (leaves.leaf_of[rest_pos] // group) * group
    cands = seed_contact[np.minimum(base[:, None] + np.arange(group)[None, :], n_leaves - 1)]  # (m, group)

    estimate, _ = _candidate_bound(points[rest], rest, cands, balls)
    eps[rest] = cfg.tolerance * np.minimum(r0[rest], estimate)
    origin[rest] = points[rest] + eps[rest, None] * inward[rest]
    r_start, c_start = _candidate_bound(origin[rest], rest, cands, balls)
    use_ray = r0[rest] - eps[rest] <= r_start
    r_start = np.where(use_ray, r0[rest] - eps[rest], r_start)
    c_start = np.where(use_ray, -1, c_start)
    r, c, work = tree.shrink(origin[rest], inward[rest], r_start, c_start, 0.0, cfg.workers, probe=False)
    balls.radius[rest], balls.contact[rest] = r, c
    return work


def _candidate_bound(
    origins: np.ndarray, rest: np.ndarray, cands: np.ndarray, balls: _Balls
) -> tuple[np.ndarray, np.ndarray]:
    """Smallest r_q from ``origins`` (m, 3) of the samples ``rest`` (m,) over their
    candidate contacts ``cands`` (m, group), and which one (-1 if none)."""
    best_r = np.full(len(rest), np.inf)
    best_c = np.full(len(rest), -1, dtype=np.int64)
    for j in range(cands.shape[1]):
        cand = cands[:, j]
        has = cand >= 0
        rq = np.full(len(rest), np.inf)
        rq[has] = shrink_radius_to(origins[has], balls.inward[rest[has]], balls.points[cand[has]])
        better = rq < best_r
        best_r[better], best_c[better] = rq[better], cand[better]
    return best_r, best_c


def _redo_small_balls(tree: SurfaceTree, balls: _Balls, valid: np.ndarray, cfg: MedialConfig) -> int:
    """Balls that shrank far below r0 got a depth tolerance too large for them: redo
    those with ε from their radius (a smaller ε can only shrink them further), at
    most three rounds; returns the pairs visited."""
    points, inward, eps, origin, radius, contact = (
        balls.points, balls.inward, balls.eps, balls.origin, balls.radius, balls.contact
    )
    pairs = 0
    for _ in range(3):
        redo = np.flatnonzero(valid & (eps > 2.0 * cfg.tolerance * radius))
        if len(redo) == 0:
            break
        eps[redo] = cfg.tolerance * radius[redo]
        origin[redo] = points[redo] + eps[redo, None] * inward[redo]
        start = radius[redo] - eps[redo]
        if np.any(contact[redo] >= 0):
            # the current contact is a valid (nearly tight) bound from the new origin
            has = contact[redo] >= 0
            rq = np.full(len(redo), np.inf)
            rq[has] = shrink_radius_to(origin[redo[has]], inward[redo[has]], points[contact[redo[has]]])
            start = np.minimum(start, rq)
        r, c, work = tree.shrink(origin[redo], inward[redo], start, contact[redo], 0.0, cfg.workers, probe=False)
        radius[redo], contact[redo] = r + eps[redo], c
        pairs += work
    return pairs


def _shrink_kdtree(
    points: np.ndarray, normals: np.ndarray, r0: np.ndarray, valid: np.ndarray, cfg: MedialConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Ma et al.'s iteration with scipy's cKDTree; returns (radius, contact, converged, queries)."""
    tree = cKDTree(points)
    radius = r0.copy()
    contact = np.full(len(points), -1, dtype=np.int64)
    converged = np.zeros(len(points), dtype=bool)
    active = valid.copy()
    queries = 0
    step = max(cfg.tolerance, 1e-3)
    for _ in range(cfg.max_iterations):
        idx = np.flatnonzero(active)
        if len(idx) == 0:
            break
        r = radius[idx]
        centres = points[idx] - r[:, None] * normals[idx]
        bound = r * (1.0 - cfg.tolerance)
        found = np.full(len(idx), -1, dtype=np.int64)
        # cKDTree takes one scalar bound per call: bucket the queries by log(bound)
        bucket = np.floor(np.log(bound) / np.log1p(step)).astype(np.int64)
        for b in np.unique(bucket):
            sel = np.flatnonzero(bucket == b)
            d, j = tree.query(centres[sel], k=1, distance_upper_bound=float(bound[sel].max()), workers=cfg.workers)
            ok = d < bound[sel]
            found[sel[ok]] = j[ok]
        queries += len(idx)
        done = idx[found < 0]
        active[done] = False
        converged[done] = True
        grow = idx[found >= 0]
        q = found[found >= 0]
        new_r = shrink_radius_to(points[grow], -normals[grow], points[q])
        radius[grow] = np.minimum(new_r, radius[grow])
        contact[grow] = q
    return radius, contact, converged, queries


def shrink_balls(
    shape: Shape, samples: Samples, cfg: MedialConfig, subset: np.ndarray | None = None
) -> ShrinkResult:
    """Embree start + shrinking for every sample (``cfg.method``), before denoising.

    subset: optional (s,) int sample indices to compute balls for (the others
    get none, but all samples still bound the balls) — for benchmarks.
    """
    points = np.asarray(samples.points, dtype=np.float64)
    normals = np.asarray(samples.normals, dtype=np.float64)
    r0, valid, hit_points = initial_balls(shape, samples, cfg.ray_offset)
    valid &= r0 > cfg.min_radius
    if subset is not None:
        chosen = np.zeros(len(points), dtype=bool)
        chosen[np.asarray(subset, dtype=np.int64)] = True
        valid &= chosen
    r0 = np.where(valid, r0, np.nan)
    if cfg.method == MedialMethod.tree:
        radius, contact, work = _shrink_tree(points, normals, r0, valid, cfg)
    elif cfg.method == MedialMethod.kdtree:
        radius, contact, converged, work = _shrink_kdtree(points, normals, r0, valid, cfg)
        valid &= converged
    else:  # pragma: no cover - enum is closed
        raise StageError("medial", f"unknown medial method {cfg.method!r}")
    # balls that kept the ray bound touch the hit point: take its nearest sample
    ray_bound = valid & (contact < 0)
    if np.any(ray_bound):
        _, j = cKDTree(points).query(hit_points[ray_bound], k=1)
        contact[ray_bound] = j
    radius = np.where(valid, radius, np.nan)
    contact = np.where(valid, contact, -1)
    return ShrinkResult(radius=radius, contact=contact, valid=valid, work=int(work))


def denoise(samples: Samples, raw: ShrinkResult, spacing: float, cfg: MedialConfig) -> MedialAxis:
    """Apply the separation-angle and radius conditions to raw balls."""
    points = np.asarray(samples.points)
    normals = np.asarray(samples.normals)
    own = np.flatnonzero(raw.valid)
    r = raw.radius[own]
    centers = points[own] - r[:, None] * normals[own]
    other = raw.contact[own]
    a = points[own] - centers
    b = points[other] - centers
    cos_sep = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
    keep = (cos_sep <= np.cos(np.deg2rad(cfg.min_separation_deg))) & (
        r >= max(cfg.min_radius, cfg.min_radius_spacing * spacing)
    )
    return MedialAxis(
        centers=centers[keep],
        radii=r[keep],
        contacts=np.column_stack([own[keep], other[keep]]).astype(np.int32),
    )


def compute_medial_axis(shape: Shape, samples: Samples, cfg: MedialConfig) -> MedialAxis:
    """Denoised shrinking-ball medial axis of ``shape`` from its ``samples``.

    Returns :class:`MedialAxis` with p centres (p, 3), radii (p,) and the two
    contact samples (p, 2) of each ball (the ball's own sample first).
    Raises :class:`StageError` when no ball survives.
    """
    k = len(samples.points)
    if k < 4:
        raise StageError("medial", f"need at least 4 samples, got {k}", samples=k)
    raw = shrink_balls(shape, samples, cfg)
    spacing = float(np.sqrt(surface_area(shape) / k))
    medial = denoise(samples, raw, spacing, cfg)
    if len(medial.radii) == 0:
        raise StageError(
            "medial",
            f"no medial ball survived denoising ({int(raw.valid.sum())} balls from {k} samples)",
            samples=k,
            balls=int(raw.valid.sum()),
        )
    return medial
