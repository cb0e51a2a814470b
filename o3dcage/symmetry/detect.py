"""Global reflection symmetry: detection and symmetric sections (reference paper Sec. 3.4).

**Detection** (:func:`detect_plane`).  Candidate planes through the surface
centroid, normal to each principal axis of the surface samples and to each
coordinate axis, are refined by an ICP-like loop: reflect the samples, take
their closest points on the mesh, refit the plane that maps the samples onto
those points — first point-to-point (normal = principal direction of the
differences, offset = mean of the midpoints), then point-to-plane
Gauss–Newton; the worst 20 % of pairs are trimmed at every step.  The score of a plane is the
mean distance of the reflected samples to the surface; the best candidate is
accepted when that score is below ``tolerance``, else there is no plane.

**Symmetrisation** (:func:`symmetrize`).  ``R`` is the reflection in the plane.

- *Type II (paired sections)*: two sections on opposite sides pair when the
  mirror of one origin lies closer to the other origin than the smaller quad
  half-diagonal and than either origin's own distance to its mirror image;
  pairs are taken greedily, closest first (ties: smaller indices).  For a pair (F1, F2), F1 the smaller index, every corner A of F1
  is mirrored to A' and matched to the nearest corner B of F2 (ties: smaller
  corner index); the corner becomes P = (A' + B) / 2, F2 takes P and F1 takes
  R(P).  The F2 plane is the average of its own and the mirrored F1 plane
  and P is projected onto it, so both quads stay planar and exact mirror
  images.
- *Type I (self-symmetric sections)*: an unpaired section whose quad is
  crossed by the plane.  Every corner A is mirrored to A', matched to the
  nearest corner B (ties: smaller index), and A becomes the midpoint of A and
  R(B) — the paper's "midpoint P of AB and its mirror P'", read with B on the
  other side of the plane as its figure shows; then A's new position and B's
  are exact mirror images.  The section plane is made to contain the
  symmetry normal (or, if it is nearly parallel to the symmetry plane, set to
  it) and the corners are projected onto it.

If the nearest-corner matching is not a symmetry of the quad's corner cycle
(two corners matched to the same one, or a matching that would twist the
quad), the cycle-preserving matching with the smallest total squared
distance is used instead (first in a fixed order on ties), so the result is
always a valid quad and deterministic.  Sections that are neither paired nor
crossed keep their geometry.  Given the skeleton, a pair (a Type I section)
whose averaging (projection) would move a section off its branch, or past
another section of it, stays as cut:
the coarse cage's tubes follow the branches, so such a move would leave a
branch without a tube.
"""
from __future__ import annotations

import numpy as np

from o3dcage.config import SymmetryConfig, SymmetryMode
from o3dcage.errors import ConfigError, StageError
from o3dcage.geometry.normals import face_areas
from o3dcage.records import Section, Shape, Skeleton
from o3dcage.skeleton.paths import branch_paths, locate, node_branch_index

#: corner maps k -> perm[k] that preserve a 4-cycle: four rotations, four reflections
_ROTATIONS = tuple(tuple((k + t) % 4 for k in range(4)) for t in range(4))
_REFLECTIONS = tuple(tuple((t - k) % 4 for k in range(4)) for t in range(4))
_DIHEDRAL = _ROTATIONS + _REFLECTIONS


def detect_plane(shape: Shape, cfg: SymmetryConfig, seed: int) -> np.ndarray | None:
    """The global reflection plane of ``shape`` (unit space), or None.

    Returns (4,) float64 ``[nx, ny, nz, d]`` with unit ``n`` and ``n . x = d``
    on the plane, its largest normal component positive.  ``mode=off`` gives
    None, ``mode=plane`` the configured plane (normalised), ``mode=auto`` the
    detected plane when its mean reflection error is below ``cfg.tolerance``.
    Deterministic for a given ``seed``.
    """
    mode = SymmetryMode(cfg.mode)
    if mode == SymmetryMode.off:
        return None
    if mode == SymmetryMode.plane:
        return _configured_plane(cfg.plane)
    if cfg.samples < 16:
        raise ConfigError(f"symmetry.samples must be >= 16, got {cfg.samples}")
    plane, error = best_plane(shape, cfg.samples, cfg.iterations, seed, cfg.tolerance)
    if plane is None or not error <= cfg.tolerance:
        return None
    return plane


def best_plane(
    shape: Shape, samples: int, iterations: int, seed: int, tolerance: float = np.inf
) -> tuple[np.ndarray | None, float]:
    """Best refined candidate plane and its mean reflection error (unit space).

    Candidates are screened on 300 samples; the best is polished on 1500 and
    scored on all ``samples`` — unless its screening error already exceeds
    ``4 × tolerance``, when it is returned unpolished.
    """
    rng = np.random.default_rng(seed)
    points = _surface_samples(np.asarray(shape.vertices), np.asarray(shape.faces), samples, rng)
    closest = _ClosestPoints(shape)
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    candidates: list[np.ndarray] = []
    for n in list(vt) + list(np.eye(3)):
        if all(abs(float(n @ c)) < np.cos(np.deg2rad(5.0)) for c in candidates):
            candidates.append(n / np.linalg.norm(n))
    # screen every candidate on a subset, then polish the best one
    sub = points[:: max(1, len(points) // 300)]
    best, best_err = None, np.inf
    for n in candidates:
        plane = _refine(sub, closest, np.append(n, n @ centroid), min(int(iterations), 4), point_steps=2)
        err = float(np.mean(closest.distance(reflect(sub, plane))))
        if err < best_err - 1e-15:
            best, best_err = plane, err
    if best is None:
        return None, np.inf
    if best_err > 4.0 * tolerance:
        return _canonical(best), best_err  # far from symmetric: not worth polishing
    polish = points[:: max(1, len(points) // 1500)]
    best = _refine(polish, closest, best, int(iterations), point_steps=0)
    best_err = float(np.mean(closest.distance(reflect(points, best))))
    return _canonical(best), best_err


def reflect(x: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """(..., 3) mirror images of points ``x`` in ``plane`` [n, d]."""
    n, d = np.asarray(plane[:3], dtype=np.float64), float(plane[3])
    x = np.asarray(x, dtype=np.float64)
    return x - 2.0 * ((x @ n) - d)[..., None] * n


def reflect_vector(v: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """(..., 3) mirror images of directions ``v`` (the linear part of the reflection)."""
    n = np.asarray(plane[:3], dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    return v - 2.0 * (v @ n)[..., None] * n


def symmetrize(
    sections: tuple[Section, ...], plane: np.ndarray | None, skeleton: Skeleton | None = None
) -> tuple[Section, ...]:
    """Type I / Type II symmetric sections about ``plane`` (see module docstring).

    sections: as from ``cut_sections``; plane: (4,) [n, d] or None (returns
    the sections unchanged); skeleton: the skeleton the sections were cut on —
    with it, a Type II pair (Type I section) is left as it is when the
    averaging (the projection of its origin onto the plane) would move a
    section off its branch or past another section of that branch (on a
    skeleton that is not itself symmetric, the mirror of a section can lie
    near a section of another branch).  Output has the same order, nodes and
    kinds.
    """
    if plane is None or len(sections) == 0:
        return tuple(sections)
    plane = _configured_plane(plane)
    pairs, self_sym = _classify(sections, plane)
    out = list(sections)
    places = None if skeleton is None else _BranchPlaces(skeleton, sections)
    for i, j in pairs:
        new_i, new_j = _type_two(sections[i], sections[j], plane)
        if places is not None and not places.accept({i: new_i, j: new_j}):
            continue
        out[i], out[j] = new_i, new_j
    for i in self_sym:
        new_i = _type_one(sections[i], plane)
        if places is not None and not places.accept({i: new_i}):
            # the symmetric quad, but the origin where it was (on the new section plane)
            o = np.asarray(sections[i].origin, dtype=np.float64)
            o = o - float((o - new_i.origin) @ new_i.normal) * np.asarray(new_i.normal)
            new_i = Section(node=new_i.node, kind=new_i.kind, origin=o, normal=new_i.normal, quad=new_i.quad)
            if not places.accept({i: new_i}):
                continue
        out[i] = new_i
    return tuple(out)


class _BranchPlaces:
    """Where each section lies on the skeleton: (branch, arc position), kept
    up to date as pairs are accepted."""

    def __init__(self, skeleton: Skeleton, sections: tuple[Section, ...]) -> None:
        self.paths = branch_paths(skeleton)
        self.by_node = node_branch_index(self.paths, len(skeleton.nodes))
        self.place = [self._locate(sec) for sec in sections]

    def _locate(self, sec: Section) -> tuple[int, float]:
        b, s, _ = locate(self.paths, self.by_node, int(sec.node), np.asarray(sec.origin))
        return b, s

    def accept(self, moved: dict[int, Section]) -> bool:
        """Record and allow the moves when every moved section stays on its
        branch with the same sections before and after it; else change nothing."""
        new = {k: self._locate(sec) for k, sec in moved.items()}
        for k, (b, s) in new.items():
            b0, s0 = self.place[k]
            if b != b0:
                return False
            for m, (bm, sm) in enumerate(self.place):
                if m == k or bm != b:
                    continue
                bn, sn = new.get(m, (bm, sm))
                if bn != b or (sm < s0) != (sn < s) or (sm > s0) != (sn > s):
                    return False
        for k, place in new.items():
            self.place[k] = place
        return True


def _classify(sections: tuple[Section, ...], plane: np.ndarray) -> tuple[list[tuple[int, int]], list[int]]:
    """Type II pairs (i < j) and Type I sections."""
    n, d = plane[:3], plane[3]
    origins = np.array([s.origin for s in sections])
    quads = np.array([s.quad for s in sections])
    side = origins @ n - d
    half = 0.5 * np.linalg.norm(quads[:, 2] - quads[:, 0], axis=1)
    mirrored = reflect(origins, plane)
    dist = np.linalg.norm(mirrored[:, None, :] - origins[None, :, :], axis=2)  # (i, j): |R(o_i) - o_j|
    cand = []
    k = len(sections)
    for i in range(k):
        for j in range(i + 1, k):
            if side[i] * side[j] >= 0:
                continue
            limit = min(half[i], half[j], 2.0 * abs(side[i]), 2.0 * abs(side[j]))
            if dist[i, j] <= limit:
                cand.append((float(dist[i, j]), i, j))
    cand.sort()
    paired: set[int] = set()
    pairs: list[tuple[int, int]] = []
    for _, i, j in cand:
        if i not in paired and j not in paired:
            pairs.append((i, j))
            paired.update((i, j))
    corner_side = quads @ n - d  # (k, 4)
    crossed = (corner_side.min(axis=1) < 0) & (corner_side.max(axis=1) > 0)
    self_sym = [i for i in range(k) if i not in paired and crossed[i]]
    return sorted(pairs), self_sym


def _match(points: np.ndarray, targets: np.ndarray, allowed: tuple[tuple[int, ...], ...]) -> tuple[int, ...]:
    """Corner map k -> m[k]: nearest target (smallest index on ties) if allowed, else the best allowed map."""
    dist = np.linalg.norm(points[:, None, :] - targets[None, :, :], axis=2)  # (4, 4)
    nearest = tuple(int(np.argmin(dist[k])) for k in range(4))
    if nearest in allowed:
        return nearest
    costs = [float(sum(dist[k, p[k]] ** 2 for k in range(4))) for p in allowed]
    best = min(costs)
    return allowed[next(i for i, c in enumerate(costs) if c <= best + 1e-15)]


def _type_two(f1: Section, f2: Section, plane: np.ndarray) -> tuple[Section, Section]:
    """Paired sections made exact mirror images (F1 = the one with the smaller index)."""
    a_mirror = reflect(f1.quad, plane)
    perm = _match(a_mirror, np.asarray(f2.quad), _DIHEDRAL)
    n1m = reflect_vector(f1.normal, plane)
    sign = 1.0 if float(n1m @ f2.normal) >= 0 else -1.0
    n2 = np.asarray(f2.normal) + sign * n1m
    if np.linalg.norm(n2) < 1e-12:
        n2 = np.asarray(f2.normal, dtype=np.float64)
    n2 = n2 / np.linalg.norm(n2)
    o2 = 0.5 * (np.asarray(f2.origin) + reflect(f1.origin, plane))
    q2 = np.empty((4, 3))
    for k in range(4):
        p = 0.5 * (a_mirror[k] + f2.quad[perm[k]])
        q2[perm[k]] = p - ((p - o2) @ n2) * n2
    q1 = reflect(q2[list(perm)], plane)
    n1 = reflect_vector(n2, plane) * sign
    o1 = reflect(o2, plane)
    return (
        Section(node=f1.node, kind=f1.kind, origin=o1, normal=n1, quad=q1),
        Section(node=f2.node, kind=f2.kind, origin=o2, normal=n2, quad=q2),
    )


def _type_one(sec: Section, plane: np.ndarray) -> Section:
    """A section crossed by the plane made self-symmetric."""
    ns, d = plane[:3], plane[3]
    q = np.asarray(sec.quad)
    normal = np.asarray(sec.normal, dtype=np.float64)
    origin = np.asarray(sec.origin) - (float(np.asarray(sec.origin) @ ns) - d) * ns
    along = float(normal @ ns)
    if abs(along) > np.cos(np.deg2rad(45.0)):
        # the section plane is nearly the symmetry plane: it becomes that plane
        new_n = ns * (1.0 if along > 0 else -1.0)
        new_q = q - ((q @ ns) - d)[:, None] * ns
        return Section(node=sec.node, kind=sec.kind, origin=origin, normal=new_n, quad=new_q)
    new_n = normal - along * ns
    new_n /= np.linalg.norm(new_n)
    mirrored = reflect(q, plane)
    perm = _match(mirrored, q, _REFLECTIONS)
    new_q = 0.5 * (q + reflect(q[list(perm)], plane))
    new_q = new_q - ((new_q - origin) @ new_n)[:, None] * new_n
    # project pairs consistently: corner perm[k] must be the exact mirror of corner k
    for k in range(4):
        m = perm[k]
        if m == k:
            new_q[k] = new_q[k] - (float(new_q[k] @ ns) - d) * ns
        elif k < m:
            new_q[m] = reflect(new_q[k], plane)
    return Section(node=sec.node, kind=sec.kind, origin=origin, normal=new_n, quad=new_q)


def _configured_plane(plane) -> np.ndarray:
    """(4,) normalised plane from a config value / array; ConfigError when invalid."""
    if plane is None:
        raise ConfigError("symmetry.mode=plane needs symmetry.plane=[nx, ny, nz, d]")
    p = np.asarray(list(plane), dtype=np.float64).reshape(-1)
    if p.shape != (4,) or not np.all(np.isfinite(p)):
        raise ConfigError(f"symmetry.plane must be four finite numbers [nx, ny, nz, d], got {list(plane)}")
    norm = float(np.linalg.norm(p[:3]))
    if norm < 1e-12:
        raise ConfigError("symmetry.plane has a zero normal")
    return p / norm


def _canonical(plane: np.ndarray) -> np.ndarray:
    p = np.asarray(plane, dtype=np.float64) / np.linalg.norm(plane[:3])
    return p if p[int(np.argmax(np.abs(p[:3])))] > 0 else -p


def _refine(
    points: np.ndarray, closest: "_ClosestPoints", plane: np.ndarray, iterations: int, point_steps: int
) -> np.ndarray:
    """Refine a reflection plane: ``point_steps`` point-to-point steps, then point-to-plane Gauss–Newton.

    Point-to-point (module docstring) pulls a rough candidate into the basin;
    Gauss–Newton then minimises sum_i (m_i . (R(p_i) - q_i))^2 over the plane,
    q_i the closest mesh point of R(p_i) and m_i the normal there, which
    converges fast also where the mirror error is tangential to the surface.
    The 20 % worst pairs are trimmed at every step.
    """
    plane = np.asarray(plane, dtype=np.float64)
    for it in range(max(int(iterations), 0)):
        r = reflect(points, plane)
        q, m = closest.points_normals(r)
        resid = np.linalg.norm(r - q, axis=1)
        # a closest point on a zero-area triangle (kept where it closes the mesh) has no normal
        finite = np.all(np.isfinite(m), axis=1) & np.isfinite(resid)
        if np.count_nonzero(finite) < 8:
            return plane
        keep = finite & (resid <= np.quantile(resid[finite], 0.8))
        n, d = plane[:3], plane[3]
        if it < point_steps:
            _, _, vt = np.linalg.svd((points - q)[keep], full_matrices=False)
            n_new = vt[0] if vt[0] @ n >= 0 else -vt[0]
            mid = 0.5 * (points[keep] + q[keep])
            new = np.append(n_new, float(np.mean(mid @ n_new)))
        else:
            p, mk, rk, qk = points[keep], m[keep], r[keep], q[keep]
            res = np.einsum("kd,kd->k", mk, rk - qk)
            sdist = p @ n - d
            u, w = _tangent_basis(n)
            grad_n = -2.0 * (mk @ n)[:, None] * p - 2.0 * sdist[:, None] * mk  # d res / d n
            jac = np.stack([grad_n @ u, grad_n @ w, 2.0 * (mk @ n)], axis=1)
            step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
            n_new = n + step[0] * u + step[1] * w
            norm = np.linalg.norm(n_new)
            new = np.append(n_new / norm, (d + step[2]) / norm)
        if np.linalg.norm(new - plane) < 1e-10:
            return new
        plane = new
    return plane


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


class _ClosestPoints:
    """Closest points / distances on the mesh (Open3D RaycastingScene, float32 inside)."""

    def __init__(self, shape: Shape) -> None:
        import open3d as o3d

        self._o3d = o3d
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(
            o3d.core.Tensor(np.array(shape.vertices, dtype=np.float32, copy=True)),
            o3d.core.Tensor(np.array(shape.faces, dtype=np.uint32, copy=True)),
        )

    def _query(self, x: np.ndarray):
        return self._o3d.core.Tensor(np.ascontiguousarray(x, dtype=np.float32))

    def points_normals(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((k, 3) closest points, (k, 3) unit normals of the triangles they lie on)."""
        out = self._scene.compute_closest_points(self._query(x))
        return out["points"].numpy().astype(np.float64), out["primitive_normals"].numpy().astype(np.float64)

    def distance(self, x: np.ndarray) -> np.ndarray:
        return self._scene.compute_distance(self._query(x)).numpy().astype(np.float64)


def _surface_samples(v: np.ndarray, f: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3) area-weighted uniform surface points."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = face_areas(v, f)
    total = float(area.sum())
    if not total > 0:
        raise StageError("symmetry", f"surface area is {total}: nothing to sample")
    cdf = np.cumsum(area)
    tri = np.minimum(np.searchsorted(cdf, rng.random(count) * cdf[-1], side="right"), len(f) - 1)
    u, w = rng.random(count), rng.random(count)
    flip = u + w > 1.0
    u[flip], w[flip] = 1.0 - u[flip], 1.0 - w[flip]
    return a[tri] + u[:, None] * (b[tri] - a[tri]) + w[:, None] * (c[tri] - a[tri])
