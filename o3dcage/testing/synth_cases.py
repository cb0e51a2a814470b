"""Test/benchmark inputs for the sections, symmetry and coarse stages.

Ground-truth skeletons of data_synth shapes (node radii = distance to the
surface) and small manifold3d shapes with hand-built skeletons, all in unit
space.  Used by the tests of those stages and by scripts/bench_coarse.py and
scripts/bench_symmetry.py.
"""
from __future__ import annotations

import manifold3d as m3d
import numpy as np

from o3dcage.geometry.manifold_ops import from_manifold
from o3dcage.records import Joints, Normalization, Shape, Skeleton
from o3dcage.testing.analytic_shapes import capsule_solid


def surface_distance(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(k,) distance of points (k, 3) to the mesh (Open3D)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.ascontiguousarray(vertices, dtype=np.float32)),
        o3d.core.Tensor(np.ascontiguousarray(faces, dtype=np.uint32)),
    )
    q = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3))
    return scene.compute_distance(q).numpy().astype(np.float64)


def from_synth(synth) -> tuple[Shape, Skeleton, Joints]:
    """(Shape, Skeleton, Joints) of a data_synth SynthShape, in unit space."""
    norm = synth.normalization()
    v = norm.to_unit(synth.vertices)
    shape = Shape(vertices=v, faces=synth.faces, normalization=norm, name=synth.name)
    nodes = norm.to_unit(synth.skeleton_nodes)
    radii = surface_distance(v, synth.faces, nodes)
    skeleton = Skeleton(nodes=nodes, radii=radii, edges=synth.skeleton_edges)
    jc = norm.to_unit(synth.joints)
    joints = Joints(centers=jc, radii=surface_distance(v, synth.faces, jc), source="manual")
    return shape, skeleton, joints


def manifold_shape(manifold: m3d.Manifold, name: str = "shape") -> tuple[Shape, Normalization]:
    """Shape of a manifold3d solid, normalised to the unit sphere like shape.make_shape."""
    lo, hi = manifold.bounding_box()[:3], manifold.bounding_box()[3:]
    size = float(np.linalg.norm(np.subtract(hi, lo)))
    v, f = from_manifold(manifold.refine_to_length(0.03 * size))
    center = 0.5 * (v.max(axis=0) + v.min(axis=0))
    scale = float(np.linalg.norm(v - center, axis=1).max())
    norm = Normalization(center=center, scale=scale)
    return Shape(vertices=norm.to_unit(v), faces=f, normalization=norm, name=name), norm


def _skeleton(shape: Shape, norm: Normalization, nodes: np.ndarray, edges, subdivide: int = 4) -> Skeleton:
    """Skeleton from nodes (input units) and edges, each edge split into ``subdivide`` pieces."""
    nodes = [np.asarray(p, dtype=np.float64) for p in norm.to_unit(np.asarray(nodes, dtype=np.float64))]
    out_edges = []
    for a, b in edges:
        prev = a
        for k in range(1, subdivide):
            nodes.append(nodes[a] + (nodes[b] - nodes[a]) * k / subdivide)
            out_edges.append((prev, len(nodes) - 1))
            prev = len(nodes) - 1
        out_edges.append((prev, b))
    pts = np.array(nodes)
    radii = surface_distance(shape.vertices, shape.faces, pts)
    return Skeleton(nodes=pts, radii=radii, edges=np.array(out_edges, dtype=np.int32))


def capsule_case(length: float = 1.6, radius: float = 0.25) -> tuple[Shape, Skeleton, Joints]:
    """A straight capsule along x with a two-leaf skeleton and one joint in the middle."""
    h = 0.5 * length
    shape, norm = manifold_shape(capsule_solid((-h, 0, 0), (h, 0, 0), radius), "capsule")
    skel = _skeleton(shape, norm, [(-h, 0, 0), (h, 0, 0)], [(0, 1)], subdivide=8)
    joints = Joints(centers=norm.to_unit(np.array([[0.0, 0, 0]])), radii=np.array([radius / norm.scale]), source="manual")
    return shape, skel, joints


def chain_case(radius: float = 0.2) -> tuple[Shape, Skeleton, Joints]:
    """A bent chain of three capsules (an arm: shoulder, elbow, wrist, fingertip) with a
    joint at each of the two inner bends."""
    points = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.6, 0.8, 0.0), (1.6, 1.7, 0.3)]
    solid = m3d.Manifold.batch_boolean(
        [capsule_solid(points[k], points[k + 1], radius) for k in range(3)], m3d.OpType.Add)
    shape, norm = manifold_shape(solid, "chain")
    skel = _skeleton(shape, norm, points, [(0, 1), (1, 2), (2, 3)], subdivide=6)
    jc = norm.to_unit(np.array(points[1:3]))
    return shape, skel, Joints(centers=jc, radii=np.full(2, radius / norm.scale), source="manual")


def star_case(arms: int = 3, length: float = 1.0, radius: float = 0.15) -> tuple[Shape, Skeleton, Joints]:
    """``arms`` capsules radiating in the xy-plane from a ball at the origin; one joint per arm."""
    ang = 2 * np.pi * np.arange(arms) / arms + 0.1
    tips = np.stack([np.cos(ang), np.sin(ang), np.zeros(arms)], axis=1) * length
    parts = [m3d.Manifold.sphere(1.6 * radius, 32)] + [capsule_solid((0, 0, 0), t, radius) for t in tips]
    shape, norm = manifold_shape(m3d.Manifold.batch_boolean(parts, m3d.OpType.Add), f"star{arms}")
    nodes = np.concatenate([[[0.0, 0, 0]], tips])
    skel = _skeleton(shape, norm, nodes, [(0, i + 1) for i in range(arms)], subdivide=8)
    jc = norm.to_unit(0.6 * tips)
    return shape, skel, Joints(centers=jc, radii=np.full(arms, radius / norm.scale), source="manual")


def l_case(radius: float = 0.2) -> tuple[Shape, Skeleton, Joints]:
    """An L: two capsules meeting at a right angle; the corner is a joint."""
    a, c, b = (0.0, 1.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)
    solid = m3d.Manifold.batch_boolean([capsule_solid(a, c, radius), capsule_solid(c, b, radius)], m3d.OpType.Add)
    shape, norm = manifold_shape(solid, "L")
    skel = _skeleton(shape, norm, [a, c, b], [(0, 1), (1, 2)], subdivide=6)
    jc = norm.to_unit(np.array([c]))
    return shape, skel, Joints(centers=jc, radii=np.array([radius / norm.scale]), source="manual")


def torus_case(major: float = 1.0, minor: float = 0.25) -> tuple[Shape, Skeleton, Joints]:
    """A torus in the xy-plane with a 16-node cycle skeleton and no joints."""
    circle = m3d.CrossSection.circle(minor, 24).translate((major, 0.0))
    solid = m3d.Manifold.revolve(circle, 48).rotate((0.0, 0.0, 0.0))
    shape, norm = manifold_shape(solid, "torus")
    ang = 2 * np.pi * np.arange(16) / 16
    # revolve spins about z: the ring lies in the xy-plane
    nodes = np.stack([major * np.cos(ang), major * np.sin(ang), np.zeros(16)], axis=1)
    edges = [(i, (i + 1) % 16) for i in range(16)]
    skel = _skeleton(shape, norm, nodes, edges, subdivide=1)
    return shape, skel, Joints.empty("manual")


def mirror_exact(shape: Shape) -> Shape:
    """A copy of ``shape`` made exactly mirror-symmetric about x = 0, vertex for
    vertex: its half x >= 0 glued to that half's mirror image
    (:func:`o3dcage.symmetry.mirror.mirror_glue`), and of that the shell of largest
    volume.  (A half can hold a piece joined to the rest on the other side,
    e.g. a leg of data_synth quadruped 1: it and its image make a shell of
    their own, which would make a mesh of floating parts.)  Every shell of
    the glued mesh is its own mirror image, so the one kept is too."""
    from o3dcage.geometry.manifold_ops import to_manifold
    from o3dcage.symmetry.mirror import mirror_glue, mirror_mismatch

    plane = np.array([1.0, 0.0, 0.0, 0.0])
    vertices, faces = mirror_glue(shape.vertices, shape.faces, plane, one_shell=False)
    shells = to_manifold(vertices, faces).decompose()
    if len(shells) > 1:
        vertices, faces = from_manifold(max(shells, key=lambda solid: solid.volume()))
    out = Shape(vertices=vertices, faces=faces, normalization=shape.normalization, name=shape.name + "_sym")
    gap = mirror_mismatch(out, plane)
    if gap > 1e-12:
        raise ValueError(f"mirrored shape is not its own mirror image ({gap:.1e})")
    return out


def section_asymmetry(sections, plane) -> float:
    """Largest distance from a mirrored section quad to the nearest section quad (corner sets)."""
    from o3dcage.symmetry.detect import reflect

    quads = np.array([s.quad for s in sections])
    worst = 0.0
    for s in sections:
        rq = reflect(s.quad, plane)
        d = np.linalg.norm(rq[None, :, None, :] - quads[:, None, :, :], axis=3)  # (k, 4, 4)
        set_dist = np.maximum(d.min(axis=2).max(axis=1), d.min(axis=1).max(axis=1))
        worst = max(worst, float(set_dist.min()))
    return worst


def cage_asymmetry(cage, plane) -> float:
    """Largest distance of a mirrored cage vertex or face point to the cage surface (and vertex set)."""
    from o3dcage.symmetry.detect import reflect
    from o3dcage.geometry.tridist import point_triangle_distance

    v, f = np.asarray(cage.vertices), np.asarray(cage.faces)
    rv = reflect(v, plane)
    vertex_set = float(np.linalg.norm(rv[:, None] - v[None], axis=2).min(axis=1).max())
    tri = v[f]
    probes = np.concatenate([tri.mean(axis=1), (2 * tri[:, 0] + tri[:, 1] + tri[:, 2]) / 4])
    surface = float(point_triangle_distance(reflect(probes, plane), tri).min(axis=1).max())
    return max(vertex_set, surface)


def square_section(center, normal, half: float, node: int = 0):
    """A junction-arm Section whose quad (4, 3) is a square of half-size ``half``
    about ``center`` in the plane of ``normal``."""
    from o3dcage.records import NodeKind, Section

    n = np.asarray(normal, dtype=np.float64) / np.linalg.norm(normal)
    a = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.cross(n, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    c = np.asarray(center, dtype=np.float64)
    quad = np.array([c + half * (sa * a + sb * b) for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    return Section(node=node, kind=NodeKind.JUNCTION_ARM, origin=c, normal=n, quad=quad)
