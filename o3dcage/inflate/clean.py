"""Clean-up of a coarse cage before inflation.

A welded coarse cage (a union of convex hulls) carries the slivers of the
intersection curves: triangles a thousandth of the diagonal high whose
normals are noise.  The anchor plane of such a face (Eq. 4) points anywhere,
and the vertex solve then folds it over its neighbours.  :func:`clean_cage`
runs manifold3d's ``simplify`` — edge collapses that keep the surface within
``tolerance`` of the input and keep it a closed 2-manifold — and relabels
every remaining triangle with the part of the input face nearest to its
centroid.
"""
from __future__ import annotations

import numpy as np

from o3dcage.geometry.manifold_ops import from_manifold, status_name, to_manifold
from o3dcage.records import Cage
from o3dcage.geometry.vec3 import cross


def triangle_heights(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(f,) smallest altitude of every triangle (twice the area over the longest edge)."""
    t = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    e = np.roll(t, -1, axis=1) - t
    longest = np.linalg.norm(e, axis=2).max(axis=1)
    double_area = np.linalg.norm(cross(e[:, 0], e[:, 1]), axis=1)
    return double_area / np.maximum(longest, 1e-300)


def clean_cage(cage: Cage, tolerance: float) -> Cage:
    """The cage simplified within ``tolerance`` (unit space); the input when
    ``tolerance`` <= 0 or when simplification does not give a valid manifold."""
    if tolerance <= 0:
        return cage
    m = to_manifold(cage.vertices, cage.faces)
    if status_name(m) != "NoError":
        return cage
    simple = m.simplify(float(tolerance))
    if status_name(simple) != "NoError" or simple.is_empty() or simple.num_tri() < 4:
        return cage
    v, f = from_manifold(simple)
    if len(f) >= len(cage.faces):
        return cage
    from scipy.spatial import cKDTree

    centroids_in = np.asarray(cage.vertices)[np.asarray(cage.faces)].mean(axis=1)
    _, nearest = cKDTree(centroids_in).query(v[f].mean(axis=1))
    return Cage(vertices=v, faces=f, face_part=np.asarray(cage.face_part)[nearest])


def _is_closed_manifold(faces: np.ndarray, n_vertices: int) -> bool:
    """Every edge in exactly two faces with opposite orientations, one fan per vertex."""
    from o3dcage.mesh.topology import orientation_consistent, undirected_edges, vertex_fans

    if len(faces) < 4:
        return False
    _, counts, _ = undirected_edges(faces)
    if not np.all(counts == 2) or not orientation_consistent(faces):
        return False
    fans = vertex_fans(faces, n_vertices)
    used = fans > 0
    return bool(np.all(fans[used] == 1))


def weld_close_vertices(
    vertices: np.ndarray, faces: np.ndarray, face_part: np.ndarray, tolerance: float
) -> Cage | None:
    """Merge vertices closer than ``tolerance`` (transitively) into their mean,
    drop the faces that collapse and pairs of opposite duplicate faces.

    vertices: (c, 3); faces: (f, 3); face_part: (f,).  Returns the welded cage,
    or None when the result is not a closed 2-manifold (the merge would pinch
    the surface).
    """
    from o3dcage.geometry.welding import vertex_clusters

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    cl = vertex_clusters(v, tolerance)
    k = int(cl.max()) + 1
    if k == len(v):
        return Cage(vertices=v, faces=f, face_part=np.asarray(face_part))
    merged = np.zeros((k, 3))
    np.add.at(merged, cl, v)
    merged /= np.bincount(cl, minlength=k)[:, None]
    g = cl[f]
    keep = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 2] != g[:, 0])
    g, fp = g[keep], np.asarray(face_part)[keep]
    # opposite duplicates (a fin left by the merge) cancel
    key = np.sort(g, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    single = counts[inverse.ravel()] == 1
    g, fp = g[single], fp[single]
    used = np.unique(g)
    remap = np.full(k, -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    g = remap[g]
    if not _is_closed_manifold(g, len(used)):
        return None
    return Cage(vertices=merged[used], faces=g, face_part=fp)


class _EdgeFaces:
    """Directed edge (a, b) -> face, over one integer-keyed dict (n: vertex count)."""

    __slots__ = ("n", "table")

    def __init__(self, n: int, table: dict[int, int]) -> None:
        self.n, self.table = n, table

    def get(self, edge: tuple[int, int]) -> int | None:
        return self.table.get(edge[0] * self.n + edge[1])

    def __contains__(self, edge: tuple[int, int]) -> bool:
        return edge[0] * self.n + edge[1] in self.table

    def pop(self, edge: tuple[int, int], default: int | None = None) -> int | None:
        return self.table.pop(edge[0] * self.n + edge[1], default)

    def __setitem__(self, edge: tuple[int, int], face: int) -> None:
        self.table[edge[0] * self.n + edge[1]] = face


def flip_caps(
    vertices: np.ndarray, faces: np.ndarray, face_part: np.ndarray, height: float, max_passes: int = 4
) -> tuple[np.ndarray, np.ndarray]:
    """Flip the longest edge of every *cap* — a triangle lower than ``height``
    whose apex lies near its longest edge — when the flip is valid (the new
    edge is not in the mesh yet and both new triangles keep the orientation of
    the pair).  The surface moves by at most the cap's height.

    vertices: (c, 3); faces: (f, 3); face_part: (f,).  Returns (faces (f, 3)
    int64, face_part (f,)); vertices are unchanged.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).copy()
    fp = np.asarray(face_part).copy()
    n = max(len(v), int(f.max(initial=-1)) + 1)
    for _ in range(max_passes):
        caps = np.flatnonzero(triangle_heights(v, f) < height)
        if len(caps) == 0:
            break
        # directed edge (a, b), keyed a * n + b -> its face (later faces win, as a loop would)
        keys = (f * n + np.roll(f, -1, axis=1)).ravel()
        edge_face = _EdgeFaces(n, dict(zip(keys.tolist(), np.repeat(np.arange(len(f)), 3).tolist())))
        changed = False
        done: set[int] = set()
        for i in caps.tolist():
            if i in done:
                continue
            tri = f[i]
            lengths = np.linalg.norm(v[np.roll(tri, -1)] - v[tri], axis=1)
            k = int(np.argmax(lengths))
            a, b, c = int(tri[k]), int(tri[(k + 1) % 3]), int(tri[(k + 2) % 3])
            j = edge_face.get((b, a))
            if j is None or j in done:
                continue
            d = [int(w) for w in f[j] if w != a and w != b][0]
            if (c, d) in edge_face or (d, c) in edge_face or c == d:
                continue
            n_old = cross(v[b] - v[a], v[c] - v[a]) + cross(v[a] - v[b], v[d] - v[b])
            t1, t2 = (a, d, c), (b, c, d)
            n1 = cross(v[t1[1]] - v[t1[0]], v[t1[2]] - v[t1[0]])
            n2 = cross(v[t2[1]] - v[t2[0]], v[t2[2]] - v[t2[0]])
            if n1 @ n_old <= 0 or n2 @ n_old <= 0:
                continue
            f[i], f[j] = t1, t2
            for e in ((a, b), (b, c), (c, a), (b, a), (a, d), (d, b)):
                edge_face.pop(e, None)
            for idx, t in ((i, t1), (j, t2)):
                for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
                    edge_face[e] = idx
            done.update((i, j))
            changed = True
        if not changed:
            break
    return f, fp


def tidy_cage(cage: Cage, tolerance: float) -> Cage:
    """Remove degenerate triangles: weld vertices closer than ``tolerance``,
    then flip caps lower than ``tolerance``; each step only when it keeps a
    closed 2-manifold."""
    v, f, fp = np.asarray(cage.vertices), np.asarray(cage.faces, dtype=np.int64), np.asarray(cage.face_part)
    welded = weld_close_vertices(v, f, fp, tolerance)
    if welded is not None:
        v, f, fp = welded.vertices, welded.faces, welded.face_part
    f2, fp2 = flip_caps(v, f, fp, tolerance)
    if np.array_equal(f2, f) and np.array_equal(fp2, fp):  # nothing flipped: nothing to check
        return Cage(vertices=v, faces=f, face_part=fp)
    if _is_closed_manifold(f2, len(v)):
        f, fp = f2, fp2
    return Cage(vertices=v, faces=f, face_part=fp)
