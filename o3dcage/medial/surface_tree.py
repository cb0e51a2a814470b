"""A kd-tree of surface samples with shape-aware node bounds, for shrinking balls.

Why not a plain kd-tree: proving that a large ball holds no sample is what a
shrinking-ball query spends its time on, and axis-aligned boxes around curved
surface patches are poor bounds when the query centre is far from the surface
and nearly equidistant from many samples (a sphere's centre, a cylinder's
axis).  Measured on this machine with scipy's ``cKDTree`` and 50k samples:
about 0.5 ms per query at the centre of a sphere whatever the tolerance
(1e-3 .. 5e-2), and 0.13–0.2 ms per medial query on an animal mesh, versus a
few µs for queries near the surface.

This tree is a kd-tree in structure (median splits along the widest axis,
stored implicitly as a complete binary tree: node ``k`` of level ``l`` holds
the samples ``[k n / 2^l, (k + 1) n / 2^l)`` of the tree order), but each node
also stores a tight *surface* bound of its samples, chosen per node as the
thinnest of three fitted shells:

* **slab** — a disc-capped slab around the mean normal (flat patches);
* **spherical shell sector** — ``R_min <= |x - o| <= R_max`` inside a cone
  around a mean direction (blobs, caps: a sphere's root node is one shell);
* **cylindrical shell sector** — ``R_min <= dist(x, axis) <= R_max``, an
  axial range and an angular sector (limbs, tubes; axis from the normals).

Each bound is the exact distance from the query point to a region that
contains all the node's samples, hence a valid lower bound.  Queries are
answered level by level for a batch of queries at once (a frontier of
(query, node) pairs, pruned with numpy masks), so there is no per-query
Python loop.

The query it answers is the shrinking-ball one (Ma, Bae & Choi 2012) in a
single pass: for a surface point ``p`` with inward normal ``m``, the ball of
radius ``ρ`` tangent at ``p`` is ``B(p + ρ m, ρ)``; a sample ``q`` is inside it
iff ``ρ > r_q = |q - p|² / (2 (q - p)·m)``.  The medial radius at ``p`` is
``min_q r_q`` (over samples with ``(q - p)·m > 0``), found as a best-first
bound search: the current best ``ρ`` defines the ball, nodes whose bound
misses ``B(p + ρ(1-τ) m, ρ(1-τ))`` are pruned, and every visited node offers its
middle sample as a candidate so that ``ρ`` tightens before the leaves.
With ``τ = 0`` the result is exact (checked against brute force in the
tests); with ``τ > 0`` it is within a factor ``1 / (1 - τ)`` of exact.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from o3dcage.geometry.vec3 import cross

SLAB, SPHERE, TUBE = 0, 1, 2
#: fitted radii above this (unit-sphere space) are treated as flat
_MAX_FIT_RADIUS = 4.0


def _seg_sum(x: np.ndarray, starts: np.ndarray) -> np.ndarray:
    return np.add.reduceat(x, starts, axis=0)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(v, axis=1)
    return v / np.maximum(length, 1e-300)[:, None], length


def _threads(workers: int) -> int:
    """Thread count for ``workers`` (-1 or 0 = all cores)."""
    return max(1, os.cpu_count() or 1) if workers <= 0 else workers


def _cone_reach(length: np.ndarray, along: np.ndarray, cos_lim: float, sin_lim: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """How far points reach into a cone of half-angle ``lim`` about an axis, and how far outside it.

    length: (k,) distance of each point from the apex; along: (k,) its component on the axis.
    Returns (reach (k,): the length of its projection on the cone (the point itself inside it),
    side (k,): the sine of its angle beyond the cone, 0 inside)."""
    cos_t = np.where(length > 0, along / np.maximum(length, 1e-30), 1.0)
    sin_t = np.sqrt(np.maximum(1.0 - cos_t * cos_t, 0.0))
    inside = cos_t >= cos_lim
    reach = np.where(inside, length, length * (cos_t * cos_lim + sin_t * sin_lim))
    side = np.where(inside, 0.0, np.maximum(sin_t * cos_lim - cos_t * sin_lim, 0.0))
    return reach, side


def shrink_radius_to(p: np.ndarray, inward: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Radius of the ball tangent at ``p`` (centre on ``p + r inward``) through ``q``.

    p, inward, q: (m, 3) float64.  Returns (m,) float64, ``inf`` where ``q`` is
    not strictly on the inward side of the tangent plane.
    """
    d = q - p
    depth = _dot(d, inward)
    dd = _dot(d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(depth > 0.0, dd / (2.0 * depth), np.inf)


class SurfaceTree:
    """Bounded kd-tree over surface samples; see the module docstring.

    points: (n, 3) float64; normals: (n, 3) float64 unit outward normals;
    leaf_size: target samples per leaf; slab_levels: the deepest levels that
    use slab bounds only; workers: threads fitting the levels (-1 = all cores).
    """

    def __init__(
        self,
        points: np.ndarray,
        normals: np.ndarray,
        leaf_size: int = 8,
        slab_levels: int = 2,
        workers: int = 1,
    ) -> None:
        pts = np.asarray(points, dtype=np.float64)
        nrm = np.asarray(normals, dtype=np.float64)
        n = len(pts)
        if n == 0:
            raise ValueError("SurfaceTree needs at least one point")
        self.n = n
        self.slab_levels = slab_levels
        self.levels = max(0, int(np.ceil(np.log2(max(n / max(leaf_size, 1), 1.0)))))
        order = np.arange(n)
        for level in range(self.levels):
            starts = self.level_starts(level)
            seg = np.repeat(np.arange(1 << level), np.diff(starts))
            sub = pts[order]
            extent = np.maximum.reduceat(sub, starts[:-1], axis=0) - np.minimum.reduceat(sub, starts[:-1], axis=0)
            axis = np.argmax(extent, axis=1)
            key = sub[np.arange(n), axis[seg]]
            # one float key per sample: node index + position along the node's axis in [0, 1)
            lo = np.minimum.reduceat(key, starts[:-1])
            span = np.maximum.reduceat(key, starts[:-1]) - lo
            frac = (key - lo[seg]) / np.maximum(span[seg], 1e-300) * 0.999
            order = order[np.argsort(seg + frac, kind="stable")]
        #: tree position -> original sample index
        self.order = order
        self.points = pts[order]
        self._normals = nrm[order]
        self._rows: list[np.ndarray] = []
        self._model: list[np.ndarray] = []
        #: (levels + 1, 3) how many nodes of each level use slab / sphere / tube bounds
        self.model_counts = np.zeros((self.levels + 1, 3), dtype=np.int64)

        def fit(level: int) -> tuple[np.ndarray, np.ndarray]:
            # the deepest levels hold a few dozen samples at most: a slab is tight enough
            return self._fit_level(level, shells=level < self.levels - self.slab_levels)

        levels = list(range(self.levels + 1))
        if workers != 1:
            with ThreadPoolExecutor(max_workers=_threads(workers)) as pool:
                fitted = list(pool.map(fit, levels))
        else:
            fitted = [fit(level) for level in levels]
        for level, (rows, model) in zip(levels, fitted):
            # column layout: one contiguous float32 array per parameter, gathered per kind
            self._rows.append(np.ascontiguousarray(rows.T, dtype=np.float32))
            self._model.append(model.astype(np.int8))
            self.model_counts[level] = np.bincount(model, minlength=3)
        del self._normals

    def level_starts(self, level: int) -> np.ndarray:
        """(2^level + 1,) int64 first tree position of every node of ``level`` (and n)."""
        return (np.arange((1 << level) + 1, dtype=np.int64) * self.n) >> level

    # ------------------------------------------------------------------ build
    def _fit_level(self, level: int, shells: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Fit the three shells (only the slab unless ``shells``) to every node of ``level``; keep the thinnest.

        Returns ((k, 15) float64 packed parameters, (k,) int model id).
        Row layouts — slab: centre(3) normal(3) half-width radius;
        sphere: centre(3) axis(3) r_min r_max cos_a sin_a;
        tube: point(3) axis(3) r_min r_max z_min z_max cos_b sin_b sector-axis(3).
        """
        starts = self.level_starts(level)
        k = 1 << level
        count = np.diff(starts).astype(np.float64)
        s0 = starts[:-1]
        seg = np.repeat(np.arange(k), np.diff(starts))
        mean = _seg_sum(self.points, s0) / count[:, None]
        nodes = _LevelNodes(self.points, self._normals, s0, seg, count, mean, self.points - mean[seg])
        slab_rows, slab_thick = _fit_slabs(nodes)
        if not shells:
            return slab_rows, np.zeros(k, dtype=np.int64)
        sphere_rows, sphere_thick = _fit_spherical_shells(nodes)
        tube_rows, tube_thick = _fit_cylindrical_shells(nodes)
        rows = np.stack([slab_rows, sphere_rows, tube_rows])
        thick = np.stack([slab_thick, sphere_thick, tube_thick])
        thick[~np.isfinite(thick)] = np.inf
        model = np.argmin(thick, axis=0)
        return rows[model, np.arange(k)], model

    # ------------------------------------------------------------------ query
    def _bound2(self, level: int, fn: np.ndarray, cx: np.ndarray, cy: np.ndarray, cz: np.ndarray) -> np.ndarray:
        """Squared lower bound of the distance from each query point to its node's samples.

        fn: (f,) node ids of ``level``; cx, cy, cz: (f,) float32 query coordinates.
        """
        cols = self._rows[level]
        model = self._model[level][fn]
        out = np.empty(len(fn), dtype=np.float32)
        for kind in (SLAB, SPHERE, TUBE):
            sel = np.flatnonzero(model == kind)
            if len(sel) == 0:
                continue
            nid = fn[sel]
            g = lambda j: cols[j][nid]  # noqa: E731 - one 1-D gather per parameter
            dx, dy, dz = cx[sel] - g(0), cy[sel] - g(1), cz[sel] - g(2)
            ux, uy, uz = g(3), g(4), g(5)
            a = dx * ux + dy * uy + dz * uz
            if kind == SLAB:
                px, py, pz = dx - a * ux, dy - a * uy, dz - a * uz
                radial = np.maximum(np.sqrt(px * px + py * py + pz * pz) - g(7), 0.0)
                axial = np.maximum(np.abs(a) - g(6), 0.0)
                out[sel] = axial * axial + radial * radial
            elif kind == SPHERE:
                delta = np.sqrt(dx * dx + dy * dy + dz * dz)
                reach, side = _cone_reach(delta, a, g(8), g(9))
                rho = np.clip(reach, g(6), g(7))
                out[sel] = (rho - reach) ** 2 + (delta * side) ** 2
            else:
                px, py, pz = dx - a * ux, dy - a * uy, dz - a * uz
                rc = np.sqrt(px * px + py * py + pz * pz)
                cu = px * g(12) + py * g(13) + pz * g(14)
                reach, side = _cone_reach(rc, cu, g(10), g(11))
                rho = np.clip(reach, g(6), g(7))
                ez = np.maximum(np.maximum(g(8) - a, a - g(9)), 0.0)
                out[sel] = (rho - reach) ** 2 + (rc * side) ** 2 + ez * ez
        return out

    def shrink(
        self,
        p: np.ndarray,
        inward: np.ndarray,
        radius: np.ndarray,
        contact: np.ndarray | None = None,
        tolerance: float = 0.0,
        workers: int = 1,
        chunk: int = 4096,
        probe: bool = True,
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Shrinking-ball radius of every query, capped by its starting radius.

        p, inward: (m, 3) float64 tangent points and unit inward normals;
        radius: (m,) float64 upper bounds to start from (e.g. half the inward
        ray's hit distance); contact: (m,) int64 original sample index that
        realises ``radius`` (-1 if none); tolerance: relative τ (see module doc);
        workers: threads over query chunks; probe: offer every visited node's
        middle sample as a candidate (tightens a loose start; a tight start
        does better without).
        Returns ((m,) radius, (m,) int64 original index of the limiting
        sample or the given contact, pairs visited).
        """
        p = np.ascontiguousarray(p, dtype=np.float64)
        inward = np.ascontiguousarray(inward, dtype=np.float64)
        m = len(p)
        best = np.array(radius, dtype=np.float64, copy=True)
        where = np.full(m, -1, dtype=np.int64)
        bounds = [(s, min(m, s + chunk)) for s in range(0, m, chunk)]

        def run(span: tuple[int, int]) -> int:
            s, e = span
            return self._shrink_chunk(p[s:e], inward[s:e], best[s:e], where[s:e], tolerance, probe)

        if workers != 1 and len(bounds) > 1:
            n_threads = min(_threads(workers), len(bounds))
            with ThreadPoolExecutor(max_workers=n_threads) as pool:
                pairs = sum(pool.map(run, bounds))
        else:
            pairs = sum(run(span) for span in bounds)
        found = where >= 0
        out = np.full(m, -1, dtype=np.int64) if contact is None else np.array(contact, dtype=np.int64, copy=True)
        out[found] = self.order[where[found]]
        return best, out, pairs

    def _shrink_chunk(
        self, p: np.ndarray, inward: np.ndarray, best: np.ndarray, where: np.ndarray, tolerance: float, probe: bool
    ) -> int:
        """Traverse the tree for one chunk of queries, updating ``best``/``where`` in place."""
        mc = len(p)
        p32 = p.astype(np.float32)
        in32 = inward.astype(np.float32)
        fq = np.arange(mc, dtype=np.int32)
        fn = np.zeros(mc, dtype=np.int32)
        two = np.array([0, 1], dtype=np.int32)
        pairs = 0
        for level in range(self.levels + 1):
            if level > 0:
                fq = np.repeat(fq, 2)
                fn = (fn[:, None] * 2 + two).ravel()
            shrunk = (best * (1.0 - tolerance)).astype(np.float32)
            centre = p32 + shrunk[:, None] * in32
            # conservative against float32 round-off: keep what is within 1e-6 (+1e-6 relative)
            reach = shrunk * np.float32(1.0 + 1e-6) + np.float32(1e-6)
            bound2 = self._bound2(level, fn, centre[fq, 0], centre[fq, 1], centre[fq, 2])
            pairs += len(fq)
            keep = bound2 < (reach * reach)[fq]
            fq, fn = fq[keep], fn[keep]
            if len(fq) == 0:
                break
            starts = self.level_starts(level)
            if level < self.levels:
                if not probe:
                    continue
                cand = (starts[fn] + starts[fn + 1]) // 2
                qi = fq
            else:
                count = starts[fn + 1] - starts[fn]
                qi = np.repeat(fq, count)
                offset = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
                cand = np.repeat(starts[fn], count) + offset
            r = shrink_radius_to(p[qi], inward[qi], self.points[cand])
            _take_min(best, where, qi, r, cand)
        return pairs

@dataclass(frozen=True, eq=False, slots=True)
class _LevelNodes:
    """The samples of one tree level, by node.

    points, normals: (n, 3) float64 in tree order; s0: (k,) first tree position of
    each node; seg: (n,) node of each sample; count: (k,) float64 samples per node;
    mean: (k, 3) node centroids; x: (n, 3) samples relative to their node's centroid.
    """

    points: np.ndarray
    normals: np.ndarray
    s0: np.ndarray
    seg: np.ndarray
    count: np.ndarray
    mean: np.ndarray
    x: np.ndarray


def _fit_slabs(nodes: _LevelNodes) -> tuple[np.ndarray, np.ndarray]:
    """Slab around the mean normal, capped by the radius around that axis.

    Returns ((k, 15) rows, (k,) thickness)."""
    x, s0, seg, mean = nodes.x, nodes.s0, nodes.seg, nodes.mean
    rows = np.zeros((len(s0), 15))
    nv, _ = _unit(_seg_sum(nodes.normals, s0))
    a = _dot(x, nv[seg])
    lo, hi = np.minimum.reduceat(a, s0), np.maximum.reduceat(a, s0)
    perp = np.sqrt(np.maximum(_dot(x, x) - a * a, 0.0))
    rows[:, 0:3] = mean + (0.5 * (lo + hi))[:, None] * nv
    rows[:, 3:6] = nv
    rows[:, 6] = 0.5 * (hi - lo)
    rows[:, 7] = np.maximum.reduceat(perp, s0)
    return rows, hi - lo


def _fit_spherical_shells(nodes: _LevelNodes) -> tuple[np.ndarray, np.ndarray]:
    """Spherical shell sector (algebraic least-squares sphere on centred coordinates).

    Returns ((k, 15) rows, (k,) thickness, inf where the fit failed or is too flat)."""
    x, s0, seg, mean, count = nodes.x, nodes.s0, nodes.seg, nodes.mean, nodes.count
    k = len(s0)
    rows = np.zeros((k, 15))
    rhs = _dot(x, x)
    iu = np.triu_indices(3)
    xx = _seg_sum(x[:, iu[0]] * x[:, iu[1]], s0)  # (k, 6) second moments
    ata = np.empty((k, 4, 4))
    ata[:, iu[0], iu[1]] = 4.0 * xx
    ata[:, iu[1], iu[0]] = 4.0 * xx
    ata[:, :3, 3] = ata[:, 3, :3] = 0.0  # centred coordinates: sum of x is zero
    ata[:, 3, 3] = count
    ata += 1e-12 * np.eye(4)
    atb = np.column_stack([2.0 * _seg_sum(x * rhs[:, None], s0), _seg_sum(rhs, s0)])
    with np.errstate(all="ignore"):
        sol = np.linalg.solve(ata, atb[:, :, None])[:, :, 0]
    centre = sol[:, :3]
    radius = np.sqrt(np.maximum(sol[:, 3] + _dot(centre, centre), 0.0))
    v = x - centre[seg]
    u_pts, dist = _unit(v)
    axis, _ = _unit(_seg_sum(u_pts, s0))
    cos_a = np.clip(np.minimum.reduceat(_dot(u_pts, axis[seg]), s0), -1.0, 1.0)
    rows[:, 0:3] = mean + centre
    rows[:, 3:6] = axis
    rows[:, 6] = np.minimum.reduceat(dist, s0)
    rows[:, 7] = np.maximum.reduceat(dist, s0)
    rows[:, 8] = cos_a
    rows[:, 9] = np.sqrt(1.0 - cos_a**2)
    ok = np.all(np.isfinite(rows), axis=1) & (radius < _MAX_FIT_RADIUS)
    return rows, np.where(ok, rows[:, 7] - rows[:, 6], np.inf)


def _fit_cylindrical_shells(nodes: _LevelNodes) -> tuple[np.ndarray, np.ndarray]:
    """Cylindrical shell sector: axis = least-varying normal direction, circle fit in its plane.

    Returns ((k, 15) rows, (k,) thickness, inf where the fit failed or is too flat)."""
    pts, nrm, x, s0, seg, mean, count = nodes.points, nodes.normals, nodes.x, nodes.s0, nodes.seg, nodes.mean, nodes.count
    k = len(s0)
    rows = np.zeros((k, 15))
    iu = np.triu_indices(3)
    nn = _seg_sum(nrm[:, iu[0]] * nrm[:, iu[1]], s0)
    scatter = np.empty((k, 3, 3))
    scatter[:, iu[0], iu[1]] = nn
    scatter[:, iu[1], iu[0]] = nn
    _, vecs = np.linalg.eigh(scatter)
    ax = vecs[:, :, 0]
    helper = np.where(np.abs(ax[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1, _ = _unit(cross(ax, helper))
    e2 = cross(ax, e1)
    x1, x2 = _dot(x, e1[seg]), _dot(x, e2[seg])
    n1, n2 = _dot(nrm, e1[seg]), _dot(nrm, e2[seg])
    nl = np.maximum(np.hypot(n1, n2), 1e-12)
    n1, n2 = n1 / nl, n2 / nl
    s1, s2 = _seg_sum(n1, s0), _seg_sum(n2, s0)
    m3 = np.zeros((k, 3, 3))
    m3[:, 0, 0] = m3[:, 1, 1] = m3[:, 2, 2] = count
    m3[:, 0, 2] = m3[:, 2, 0] = s1
    m3[:, 1, 2] = m3[:, 2, 1] = s2
    m3 += 1e-12 * np.eye(3)
    b3 = np.column_stack([_seg_sum(x1, s0), _seg_sum(x2, s0), _seg_sum(n1 * x1 + n2 * x2, s0)])
    with np.errstate(all="ignore"):
        circ = np.linalg.solve(m3, b3[:, :, None])[:, :, 0]
    origin = mean + circ[:, 0:1] * e1 + circ[:, 1:2] * e2
    w = pts - origin[seg]
    z = _dot(w, ax[seg])
    wp = w - z[:, None] * ax[seg]
    rad = np.linalg.norm(wp, axis=1)
    up = wp / np.maximum(rad, 1e-300)[:, None]
    sector, sector_len = _unit(_seg_sum(up, s0))
    cos_b = np.clip(np.minimum.reduceat(_dot(up, sector[seg]), s0), -1.0, 1.0)
    cos_b = np.where(sector_len > 1e-9, cos_b, -1.0)
    rows[:, 0:3] = origin
    rows[:, 3:6] = ax
    rows[:, 6] = np.minimum.reduceat(rad, s0)
    rows[:, 7] = np.maximum.reduceat(rad, s0)
    rows[:, 8] = np.minimum.reduceat(z, s0)
    rows[:, 9] = np.maximum.reduceat(z, s0)
    rows[:, 10] = cos_b
    rows[:, 11] = np.sqrt(1.0 - cos_b**2)
    rows[:, 12:15] = sector
    ok = np.all(np.isfinite(rows), axis=1) & (np.abs(circ[:, 2]) < _MAX_FIT_RADIUS)
    return rows, np.where(ok, rows[:, 7] - rows[:, 6], np.inf)


def _take_min(best: np.ndarray, where: np.ndarray, q: np.ndarray, r: np.ndarray, cand: np.ndarray) -> None:
    """``best[i] = min(best[i], r[q == i])`` with the arg in ``where``; ``q`` sorted."""
    if len(q) == 0:
        return
    starts = np.flatnonzero(np.r_[True, q[1:] != q[:-1]])
    mins = np.minimum.reduceat(r, starts)
    uq = q[starts]
    if not np.any(mins < best[uq]):
        return
    runlen = np.diff(np.r_[starts, len(q)])
    run_id = np.repeat(np.arange(len(starts)), runlen)
    pos = np.flatnonzero(r == mins[run_id])
    first = pos[np.r_[True, run_id[pos][1:] != run_id[pos][:-1]]]
    run = run_id[first]
    better = mins[run] < best[uq[run]]
    best[uq[run[better]]] = mins[run[better]]
    where[uq[run[better]]] = cand[first[better]]
