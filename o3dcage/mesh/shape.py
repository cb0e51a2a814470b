"""Validation, safe repair and normalisation of input meshes.

:func:`make_shape` turns raw arrays into a :class:`~o3dcage.records.Shape`:
closed, 2-manifold, outward-oriented, one volume, in unit-sphere space.  Every
defect it cannot (or may not) repair raises an
:class:`~o3dcage.errors.InvalidMeshError` that names what was measured, e.g.
``"mesh has 223 boundary edges in 5 loops: not closed"``.

Checks, in order: vertices and faces present; finite coordinates; face indices
in range; duplicate vertices (weld); degenerate faces (drop); duplicate faces
(drop); boundary edges; non-manifold edges; pinched vertices (split); face
orientation (make consistent); components (``union`` | ``largest`` | ``error``);
inside-out components (flip); near-zero volume.  ``repair=False`` turns every
repair into an error naming the defect.  A defect that leaves a usable triangle
set (open, non-manifold, non-orientable, flat) raises its subclass
:class:`~o3dcage.errors.NotClosedError`, which ``input.mode=auto`` answers by
taking the triangles as a soup (:mod:`o3dcage.mesh.soup`).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order

from o3dcage.config import ComponentsPolicy, InputConfig
from o3dcage.errors import InvalidMeshError, NotClosedError
from o3dcage.mesh.io import read_mesh
from o3dcage.geometry.manifold_ops import from_manifold, status_name, to_manifold
from o3dcage.geometry.normals import face_areas
from o3dcage.geometry.welding import snap_vertex_map
from o3dcage.records import Normalization, Shape, mesh_volume
from o3dcage.mesh.topology import boundary_loops, face_components, undirected_edges, vertex_fans


def load_shape(path: str | os.PathLike[str], cfg: InputConfig | None = None) -> Shape:
    """Read, validate, repair (per ``cfg``) and normalise a mesh file."""
    cfg = cfg or InputConfig()
    vertices, faces = read_mesh(path)
    return make_shape(vertices, faces, cfg, name=Path(path).stem)


def checked_arrays(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The checks every input passes, closed or soup: vertices and triangles present, face
    indices in range, finite coordinates of used vertices, non-zero extent.

    vertices: (n, 3) float; faces: (m, 3) int. Returns (vertices (k, 3) float64,
    faces (m, 3) int64) with the unreferenced vertices dropped.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)

    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        raise InvalidMeshError(f"mesh has no vertices (array shape {v.shape})", vertices=int(v.size // 3))
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise InvalidMeshError(
            f"mesh has {len(v)} vertices but no triangle faces: a point cloud, not a surface",
            vertices=len(v),
        )
    f = f.astype(np.int64)
    if f.min() < 0 or f.max() >= len(v):
        bad = int(np.count_nonzero((f < 0) | (f >= len(v))))
        raise InvalidMeshError(f"mesh has {bad} face indices outside 0..{len(v) - 1}", bad_indices=bad)

    bad_vertices = ~np.all(np.isfinite(v), axis=1)
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    n_bad = int(np.count_nonzero(bad_vertices & used))
    if n_bad:
        raise InvalidMeshError(
            f"mesh has {n_bad} vertex{'es' if n_bad > 1 else ''} with NaN/Inf coordinates", nonfinite_vertices=n_bad
        )
    # drop unreferenced vertices (including non-finite unreferenced ones)
    keep = np.flatnonzero(used)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    v, f = v[keep], remap[f]

    diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    if diagonal <= 0.0:
        raise InvalidMeshError("mesh has zero extent: all vertices coincide", vertices=len(v))

    return v, f


def make_shape(
    vertices: np.ndarray, faces: np.ndarray, cfg: InputConfig | None = None, name: str = "shape"
) -> Shape:
    """Validate and normalise raw arrays.

    vertices: (n, 3) float; faces: (m, 3) int, in the input's coordinates.
    Returns a Shape in unit-sphere space with the repairs it applied.
    """
    cfg = cfg or InputConfig()
    v, f = checked_arrays(vertices, faces)
    diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    repairs: list[str] = []

    v, f = _weld_duplicates(v, f, cfg.weld_tolerance * diagonal, cfg.repair, repairs)
    f = _drop_degenerate(v, f, cfg.degenerate_area * diagonal**2, cfg.repair, repairs)
    f = _drop_duplicate_faces(f, cfg.repair, repairs)
    _check_edges(f)
    v, f = _split_pinched(v, f, cfg.repair, repairs)
    f = _orient(f, cfg.repair, repairs)
    v, f = _components(v, f, cfg, repairs)

    used_after = np.unique(f)
    if len(used_after) < len(v):
        remap = np.full(len(v), -1, dtype=np.int64)
        remap[used_after] = np.arange(len(used_after))
        v, f = v[used_after], remap[f]

    volume = mesh_volume(v, f)
    cube = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) ** 3
    if abs(volume) <= cfg.min_volume_fraction * cube:
        raise NotClosedError(
            f"mesh volume {volume:.3g} is {abs(volume) / cube:.2g} of its bounding-box diagonal cubed: "
            "near zero (flat)",
            volume=volume,
            diagonal_cubed=cube,
        )

    center = 0.5 * (v.max(axis=0) + v.min(axis=0))
    scale = float(np.linalg.norm(v - center, axis=1).max())
    normalization = Normalization(center=center, scale=scale)
    return Shape(
        vertices=normalization.to_unit(v),
        faces=f.astype(np.int32),
        normalization=normalization,
        name=name,
        repairs=tuple(repairs),
    )


def _weld_duplicates(
    v: np.ndarray, f: np.ndarray, tol: float, repair: bool, repairs: list[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices closer than ``tol`` (:func:`~o3dcage.geometry.welding.snap_vertex_map`)."""
    first, inverse = snap_vertex_map(v, tol)
    merged = len(v) - len(first)
    if merged == 0:
        return v, f
    if not repair:
        raise InvalidMeshError(
            f"mesh has {merged} duplicate vertices (repair disabled: input.repair=false)",
            duplicate_vertices=merged,
        )
    repairs.append(f"welded {merged} duplicate vertices")
    return v[first], inverse[f]


def _drop_degenerate(v: np.ndarray, f: np.ndarray, min_area: float, repair: bool, repairs: list[str]) -> np.ndarray:
    """Drop faces with a repeated index or (near-)zero area.

    Zero-area faces with three distinct vertices stay when the mesh is closed
    with them and open without them (a sliver that a boolean library leaves
    between two faces: dropping it would cut a hole); they are harmless
    downstream (no samples, zero normal) and are reported in ``repairs``.
    """
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    area = face_areas(v, f)
    flat = ~repeated & (area <= min_area)
    if flat.any() and _is_closed(f[~repeated]) and not _is_closed(f[~(repeated | flat)]):
        kept = int(np.count_nonzero(flat))
        repairs.append(f"kept {kept} zero-area face{'s' if kept > 1 else ''}: dropping them would open the mesh")
        flat[:] = False
    degenerate = repeated | flat
    count = int(np.count_nonzero(degenerate))
    if count == 0:
        return f
    if not repair:
        raise InvalidMeshError(
            f"mesh has {count} degenerate faces (repair disabled: input.repair=false)", degenerate_faces=count
        )
    if count == len(f):
        raise InvalidMeshError(f"all {count} faces are degenerate (zero area)", degenerate_faces=count)
    repairs.append(f"dropped {count} degenerate faces")
    return f[~degenerate]


def _is_closed(f: np.ndarray) -> bool:
    """Every undirected edge of ``f`` ((m, 3) int) is shared by exactly two faces."""
    if len(f) == 0:
        return False
    _, counts, _ = undirected_edges(f)
    return bool(np.all(counts == 2))


def _drop_duplicate_faces(f: np.ndarray, repair: bool, repairs: list[str]) -> np.ndarray:
    """Drop faces that repeat another face, and back-to-back face pairs.

    A face listed twice with the same winding is a plain duplicate (keep one).
    A face listed with both windings is a zero-volume fin glued into the
    surface: both copies go, which leaves the surrounding surface closed (the
    edge checks that follow verify it).
    """
    # canonical rotation that keeps orientation: start at the smallest index
    rot = np.argmin(f, axis=1)
    idx = (rot[:, None] + np.arange(3)[None, :]) % 3
    canon = np.take_along_axis(f, idx, axis=1)
    _, first = np.unique(canon, axis=0, return_index=True)
    first = np.sort(first)
    duplicates = len(f) - len(first)
    f, canon = f[first], canon[first]
    # the reverse of canonical (a, b, c) is canonical (a, c, b)
    reverse = canon[:, [0, 2, 1]]
    both = np.vstack([canon, reverse])
    _, inverse, counts = np.unique(both, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    back_to_back = counts[inverse[: len(f)]] > 1
    fins = int(np.count_nonzero(back_to_back))
    if duplicates == 0 and fins == 0:
        return f
    if not repair:
        raise InvalidMeshError(
            f"mesh has {duplicates} duplicate faces and {fins // 2} back-to-back face pairs "
            "(repair disabled: input.repair=false)",
            duplicate_faces=duplicates,
            back_to_back_pairs=fins // 2,
        )
    if duplicates:
        repairs.append(f"dropped {duplicates} duplicate faces")
    if fins:
        repairs.append(f"dropped {fins // 2} back-to-back face pairs (zero-volume fins)")
        f = f[~back_to_back]
    if len(f) == 0:
        raise NotClosedError(
            f"all {fins} faces are back-to-back pairs: the mesh encloses no volume", back_to_back_pairs=fins // 2
        )
    return f


def _check_edges(f: np.ndarray) -> None:
    edges, counts, _ = undirected_edges(f)
    boundary = int(np.count_nonzero(counts == 1))
    nonmanifold = int(np.count_nonzero(counts > 2))
    if boundary:
        loops = boundary_loops(edges, counts)
        raise NotClosedError(
            f"mesh has {boundary} boundary edges in {loops} loops: not closed",
            boundary_edges=boundary,
            boundary_loops=loops,
        )
    if nonmanifold:
        raise NotClosedError(
            f"mesh has {nonmanifold} non-manifold edges (shared by more than 2 faces)",
            nonmanifold_edges=nonmanifold,
        )


def _split_pinched(
    v: np.ndarray, f: np.ndarray, repair: bool, repairs: list[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Give every extra face fan of a pinched vertex its own copy of the vertex."""
    fans = vertex_fans(f, len(v))
    pinched = np.flatnonzero(fans > 1)
    if len(pinched) == 0:
        return v, f
    if not repair:
        raise InvalidMeshError(
            f"mesh has {len(pinched)} pinched (non-manifold) vertices (repair disabled: input.repair=false)",
            pinched_vertices=int(len(pinched)),
        )
    # Walk fans: faces around a pinched vertex grouped by edge adjacency through it.
    f = f.copy()
    v_list = [v]
    next_index = len(v)
    for p in pinched.tolist():
        rows = np.flatnonzero(np.any(f == p, axis=1))
        # adjacency among these faces: share an edge (p, q)
        others = [set(int(x) for x in f[r] if x != p) for r in rows]
        parent = list(range(len(rows)))

        def find(a: int) -> int:
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        for i in range(len(rows)):
            for j in range(i + 1, len(rows)):
                if others[i] & others[j]:
                    parent[find(i)] = find(j)
        groups: dict[int, list[int]] = {}
        for i in range(len(rows)):
            groups.setdefault(find(i), []).append(rows[i])
        for group in list(groups.values())[1:]:
            for r in group:
                f[r][f[r] == p] = next_index
            v_list.append(v[p][None, :])
            next_index += 1
    repairs.append(f"split {len(pinched)} pinched vertices")
    return np.vstack(v_list), f


def _orient(f: np.ndarray, repair: bool, repairs: list[str]) -> np.ndarray:
    """Make face winding consistent within each component (BFS over edge adjacency)."""
    edges, counts, inverse = undirected_edges(f)
    m = len(f)
    directed = np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2)
    forward = directed[:, 0] < directed[:, 1]  # direction of each face edge relative to the sorted edge
    # for each edge (count == 2) the two face-edge slots
    order = np.argsort(inverse, kind="stable")
    inv_sorted = inverse[order]
    starts = np.searchsorted(inv_sorted, np.arange(len(edges)))
    slot_a = order[starts]
    slot_b = order[starts + 1]
    fa, fb = slot_a // 3, slot_b // 3
    # consistent when the two faces traverse the edge in opposite directions
    consistent = forward[slot_a] != forward[slot_b]
    if np.all(consistent):
        return f
    if not repair:
        raise InvalidMeshError(
            f"mesh has {int(np.count_nonzero(~consistent))} edges with inconsistent face winding "
            "(repair disabled: input.repair=false)",
            inconsistent_edges=int(np.count_nonzero(~consistent)),
        )
    # parity graph: crossing an inconsistent edge flips the relative orientation
    relation = np.where(consistent, 1, 2).astype(np.int8)
    adj = coo_matrix((relation, (fa, fb)), shape=(m, m)).tocsr()
    adj = (adj + adj.T).tocsr()
    key_pairs = np.concatenate([fa * m + fb, fb * m + fa])
    key_rel = np.concatenate([relation, relation])
    sort = np.argsort(key_pairs)
    key_pairs, key_rel = key_pairs[sort], key_rel[sort]
    flip_needed = np.zeros(m, dtype=bool)
    visited = np.zeros(m, dtype=bool)
    for seed in range(m):
        if visited[seed]:
            continue
        nodes, preds = breadth_first_order(adj, seed, directed=False, return_predecessors=True)
        visited[nodes] = True
        children = nodes[1:]
        parents = preds[children]
        rel = key_rel[np.searchsorted(key_pairs, parents * m + children)]
        crossing = (rel == 2).tolist()
        flips = flip_needed  # sequential along BFS order: a parent precedes its children
        for child, parent, cross in zip(children.tolist(), parents.tolist(), crossing):
            flips[child] = flips[parent] ^ cross
    f = f.copy()
    f[flip_needed] = f[flip_needed][:, ::-1]
    if not _winding_consistent(f):
        raise NotClosedError("mesh is not orientable (a Moebius-like surface)", orientable=False)
    repairs.append(f"reoriented {int(np.count_nonzero(flip_needed))} faces for consistent winding")
    return f


def _winding_consistent(f: np.ndarray) -> bool:
    directed = np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2)
    return len(np.unique(directed, axis=0)) == len(directed)


def _components(
    v: np.ndarray, f: np.ndarray, cfg: InputConfig, repairs: list[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Flip inside-out components and apply the components policy."""
    labels = face_components(f)
    n = int(labels.max()) + 1
    f = f.copy()
    volumes = np.zeros(n)
    flipped = 0
    for c in range(n):
        rows = labels == c
        vol = mesh_volume(v, f[rows])
        if vol < 0:
            f[rows] = f[rows][:, ::-1]
            vol = -vol
            flipped += 1
        volumes[c] = vol
    if flipped:
        if not cfg.repair:
            raise InvalidMeshError(
                f"mesh has {flipped} inside-out components (negative volume; repair disabled)",
                inverted_components=flipped,
            )
        repairs.append(f"flipped {flipped} inside-out component{'s' if flipped > 1 else ''} (negative volume)")
    if n == 1:
        return v, f
    policy = ComponentsPolicy(cfg.components)
    if policy == ComponentsPolicy.error:
        raise InvalidMeshError(
            f"mesh has {n} components (input.components=error)", components=n
        )
    if policy == ComponentsPolicy.largest:
        keep = int(np.argmax(volumes))
        repairs.append(f"kept the largest of {n} components (volume {volumes[keep]:.4g})")
        rows = labels == keep
        used = np.unique(f[rows])
        remap = np.full(len(v), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        return v[used], remap[f[rows]]
    import manifold3d as m3d

    parts = []
    for c in range(n):
        rows = labels == c
        used = np.unique(f[rows])
        remap = np.full(len(v), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        part = to_manifold(v[used], remap[f[rows]])
        if status_name(part) != "NoError":
            raise NotClosedError(
                f"component {c} of {n} is not a closed 2-manifold ({status_name(part)}); cannot union",
                components=n,
            )
        parts.append(part)
    union = m3d.Manifold.batch_boolean(parts, m3d.OpType.Add)
    uv, uf = from_manifold(union)
    if len(uf) == 0:
        raise NotClosedError(f"union of {n} components is empty", components=n)
    repairs.append(f"united {n} components into one volume with manifold3d ({len(uf)} faces)")
    return uv, uf.astype(np.int64)
