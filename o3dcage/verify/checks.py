"""Verification of a cage against the mesh it should enclose.

Facts measured (see :class:`~o3dcage.records.Verification`):

- ``watertight``: the cage converts to a manifold3d Manifold with status
  ``NoError`` (closed, oriented 2-manifold) and has positive volume;
- ``enclosing``: the boolean ``mesh - cage`` has (almost) no volume
  (``outside_volume`` ≤ ``volume_tolerance`` × mesh volume) and no mesh vertex
  lies outside the cage by more than ``distance_tolerance`` × diagonal;
- ``max_outside_distance``: largest distance of a mesh vertex outside the cage
  (Open3D RaycastingScene distance; inside/outside by a majority of 5 rays, since
  a single ray's parity can flip);
- ``min_gap``: smallest vertex-to-surface distance between the two surfaces
  (mesh vertices to cage, cage vertices to mesh; edge–edge pairs not counted),
  0 when the cage does not enclose;
- ``self_intersecting``: two non-adjacent cage triangles cross by more than a
  tiny tolerance (:mod:`o3dcage.geometry.intersect`: touching is not crossing);
- ``volume_ratio`` c/v and ``faces`` f.
"""
from __future__ import annotations

import numpy as np

from o3dcage.config import VerifyConfig
from o3dcage.geometry.distance_scene import distance_scene
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.geometry.manifold_ops import status_name, to_manifold
from o3dcage.records import Verification, mesh_volume
from o3dcage.mesh.topology import undirected_edges


def verify_arrays(
    mesh_vertices: np.ndarray,
    mesh_faces: np.ndarray,
    cage_vertices: np.ndarray,
    cage_faces: np.ndarray,
    cfg: VerifyConfig | None = None,
    *,
    mesh_manifold=None,
    mesh_scene=None,
) -> Verification:
    """Verify a cage against a mesh, both as arrays in the same coordinates.

    mesh_vertices: (n, 3) float64; mesh_faces: (m, 3) int; cage_vertices:
    (c, 3) float64; cage_faces: (f, 3) int.  The mesh must be closed and
    outward oriented (a validated Shape is).  ``mesh_manifold`` (the mesh as a
    manifold3d Manifold) and ``mesh_scene`` (its Open3D RaycastingScene) may
    be given by a caller that verifies many cages against one mesh.
    """
    cfg = cfg or VerifyConfig()
    mv = np.asarray(mesh_vertices, dtype=np.float64)
    mf = np.asarray(mesh_faces, dtype=np.int64)
    cv = np.asarray(cage_vertices, dtype=np.float64)
    cf = np.asarray(cage_faces, dtype=np.int64)
    diagonal = float(np.linalg.norm(mv.max(axis=0) - mv.min(axis=0)))
    details: dict[str, object] = {}

    mesh_vol = mesh_volume(mv, mf)
    cage_vol = mesh_volume(cv, cf) if len(cf) else 0.0
    faces = int(len(cf))

    edges, counts, _ = undirected_edges(cf) if len(cf) else (np.zeros((0, 2)), np.zeros(0), None)
    details["boundary_edges"] = int(np.count_nonzero(counts == 1))
    details["nonmanifold_edges"] = int(np.count_nonzero(counts > 2))
    cage_m = to_manifold(cv, cf) if len(cf) else None
    status = status_name(cage_m) if cage_m is not None else "Empty"
    details["manifold_status"] = status
    watertight = bool(
        cage_m is not None and status == "NoError" and not cage_m.is_empty() and cage_m.volume() > 0
    )

    mesh_m = to_manifold(mv, mf) if mesh_manifold is None else mesh_manifold
    if status_name(mesh_m) != "NoError":
        raise ValueError(f"the mesh is not a closed 2-manifold ({status_name(mesh_m)})")

    outside_distance, mesh_to_cage = _outside_distance(mv, cv, cf)
    if watertight:
        outside_volume = float((mesh_m - cage_m).volume())
        gap = min(mesh_to_cage, _min_distance(cv, mv, mf, mesh_scene))
    else:
        outside_volume = float("nan")
        gap = 0.0
    enclosing = bool(
        watertight
        and outside_volume <= cfg.volume_tolerance * abs(mesh_vol)
        and outside_distance <= cfg.distance_tolerance * diagonal
    )
    if not enclosing:
        gap = 0.0

    self_intersecting = False
    if cfg.self_intersection and len(cf):
        pairs = _nonadjacent_crossings(cv, cf)
        details["self_intersecting_pairs"] = int(len(pairs))
        self_intersecting = bool(len(pairs) > 0)

    ratio = cage_vol / mesh_vol if mesh_vol > 0 else float("inf")
    return Verification(
        watertight=watertight,
        enclosing=enclosing,
        self_intersecting=self_intersecting,
        cage_volume=float(cage_vol),
        mesh_volume=float(mesh_vol),
        volume_ratio=float(ratio),
        faces=faces,
        outside_volume=outside_volume,
        max_outside_distance=float(outside_distance),
        min_gap=gap,
        vertices=int(len(cv)),
        details=details,
    )


def outside_points(
    mesh_vertices: np.ndarray, mesh_faces: np.ndarray, cage_vertices: np.ndarray, cage_faces: np.ndarray,
    mesh_manifold=None,
) -> np.ndarray:
    """(k, 3) float64 points where the mesh is outside a closed cage: the
    vertices of the manifold3d difference ``mesh - cage`` and the mesh vertices
    outside the cage (majority of 5 rays, as the verification counts them);
    empty when it encloses or the cage is not a valid manifold.  Where a repair
    should look."""
    import open3d as o3d

    from o3dcage.geometry.manifold_ops import from_manifold

    cage_m = to_manifold(cage_vertices, cage_faces)
    if status_name(cage_m) != "NoError":
        return np.zeros((0, 3))
    rest = (to_manifold(mesh_vertices, mesh_faces) if mesh_manifold is None else mesh_manifold) - cage_m
    found = [np.zeros((0, 3)) if rest.is_empty() else from_manifold(rest)[0]]
    mv = np.asarray(mesh_vertices, dtype=np.float64)
    query = o3d.core.Tensor(np.array(mv, dtype=np.float32))
    found.append(mv[~_inside(distance_scene(cage_vertices, cage_faces), query)])
    return np.concatenate(found)


def _outside_distance(
    points: np.ndarray, cage_vertices: np.ndarray, cage_faces: np.ndarray
) -> tuple[float, float]:
    """(largest distance of ``points`` (n, 3) outside the closed cage or 0,
    smallest distance of any point to the cage surface)."""
    if len(cage_faces) == 0:
        return float("inf"), 0.0
    import open3d as o3d

    scene = distance_scene(cage_vertices, cage_faces)
    query = o3d.core.Tensor(np.array(points, dtype=np.float32, copy=True))
    distance = scene.compute_distance(query).numpy().astype(np.float64)
    outside = ~_inside(scene, query)
    worst = float(distance[outside].max()) if np.any(outside) else 0.0
    return worst, float(distance.min())


def _inside(scene, query) -> np.ndarray:
    """(k,) bool: the query points (an Open3D float32 tensor (k, 3)) inside the closed
    surface of ``scene`` — a majority of 5 ray parities, the verification's count."""
    return scene.compute_occupancy(query, nsamples=5).numpy() > 0.5


def _min_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, scene=None) -> float:
    """Smallest distance of ``points`` (n, 3) to the triangle surface (vertices, faces; ``scene``: its
    RaycastingScene when the caller has one)."""
    import open3d as o3d

    scene = distance_scene(vertices, faces) if scene is None else scene
    query = o3d.core.Tensor(np.array(points, dtype=np.float32, copy=True))
    return float(scene.compute_distance(query).numpy().min())


def _nonadjacent_crossings(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(p, 2) pairs of cage faces that cross (touching and shared edges excluded).

    The crossing test has absolute thresholds made for shapes of about unit size, so the cage is
    first scaled by the power of two nearest to its diagonal (exact in floating point): a cage a
    billionth or a billion units across is judged as the same cage of unit size."""
    scale = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    if not scale > 0:
        return np.zeros((0, 2), dtype=np.int64)
    power = 2.0 ** -np.round(np.log2(scale))
    unit = np.asarray(vertices, dtype=np.float64) * power
    return self_intersecting_pairs(unit, faces, eps=1e-9 * scale * power)


def with_input_enclosure(
    verification: Verification, input_vertices: np.ndarray, input_faces: np.ndarray,
    cage_vertices: np.ndarray, cage_faces: np.ndarray,
) -> Verification:
    """``verification`` with ``enclosing_input`` measured on the input triangles themselves.

    input_vertices (n, 3) float64 and input_faces (m, 3) int: any triangle set (a soup);
    cage_vertices (c, 3) float64, cage_faces (f, 3) int: the cage, same coordinates.  The
    input is enclosed when the cage is watertight, every input vertex is inside it and no
    input triangle crosses a cage triangle (:func:`~o3dcage.geometry.enclosure.enclosure`);
    the counts go to ``details["input"]``.
    """
    from dataclasses import replace

    from o3dcage.geometry.enclosure import enclosure

    held = enclosure(cage_vertices, cage_faces, input_vertices, input_faces) if verification.watertight else None
    details = dict(verification.details)
    details["input"] = held.to_dict() if held is not None else {"outside_vertices": None, "crossing_pairs": None}
    return replace(verification, enclosing_input=bool(held is not None and held.encloses), details=details)
