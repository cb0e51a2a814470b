"""Frozen records that flow between the pipeline stages.

Every record is a frozen, slotted dataclass; numpy arrays inside are converted
to the documented dtype and made read-only on construction, so a stage can
never modify the output of another.  Records compare by identity (``eq=False``).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np


def _frozen(array: Any, dtype: Any, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    """Return ``array`` as a read-only C-contiguous array of ``dtype``.

    ``shape`` gives the expected trailing sizes; ``None`` matches any size.
    """
    out = np.array(array, dtype=dtype, copy=True, order="C")
    if out.ndim != len(shape):
        if out.size == 0 and len(shape) == 2 and shape[1] is not None:
            out = out.reshape(0, shape[1])
        else:
            raise ValueError(f"{name}: expected {len(shape)} dimensions, got shape {out.shape}")
    for axis, size in enumerate(shape):
        if size is not None and out.shape[axis] != size:
            raise ValueError(f"{name}: expected shape {shape}, got {out.shape}")
    out.setflags(write=False)
    return out


class NodeKind(str, enum.Enum):
    """Role of a skeleton node that carries a cross-section."""

    LEAF = "leaf"
    BRANCH = "branch"
    JOINT = "joint"
    #: a section placed on one incident branch just outside a junction ball
    JUNCTION_ARM = "junction_arm"
    #: a section added where a branch bends away from the chord between its
    #: neighbouring sections (or to split a skeleton cycle), not at a joint
    BEND = "bend"


@dataclass(frozen=True, eq=False, slots=True)
class Normalization:
    """Similarity that maps input coordinates into the unit bounding sphere.

    ``to_unit(x) = (x - center) / scale``; ``from_unit(u) = u * scale + center``.

    center: (3,) float64; scale: float > 0 (radius of the bounding sphere).
    """

    center: np.ndarray
    scale: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _frozen(self.center, np.float64, (3,), "center"))
        scale = float(self.scale)
        if not np.isfinite(scale) or scale <= 0.0:
            raise ValueError(f"normalization scale must be positive and finite, got {scale}")
        object.__setattr__(self, "scale", scale)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """(..., 3) input coordinates -> (..., 3) unit-sphere coordinates."""
        return (np.asarray(x, dtype=np.float64) - self.center) / self.scale

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """(..., 3) unit-sphere coordinates -> (..., 3) input coordinates."""
        return np.asarray(u, dtype=np.float64) * self.scale + self.center

    def length_from_unit(self, d: np.ndarray | float) -> np.ndarray | float:
        """Scale a length (or volume via ``**3`` by the caller) back to input units."""
        return d * self.scale

    @staticmethod
    def identity() -> "Normalization":
        return Normalization(center=np.zeros(3), scale=1.0)


@dataclass(frozen=True, eq=False, slots=True)
class Shape:
    """A validated, closed, outward-oriented triangle mesh in unit-sphere space.

    vertices: (n, 3) float64 — unit-sphere coordinates;
    faces: (m, 3) int32 — counter-clockwise seen from outside;
    normalization: maps input coordinates to these;
    name: a label for reports (file stem or shape name);
    repairs: the repairs applied while loading, in order (human readable).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normalization: Normalization
    name: str = "shape"
    repairs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _frozen(self.vertices, np.float64, (None, 3), "vertices"))
        object.__setattr__(self, "faces", _frozen(self.faces, np.int32, (None, 3), "faces"))
        object.__setattr__(self, "repairs", tuple(self.repairs))

    @property
    def volume(self) -> float:
        """Enclosed volume in unit-sphere space (divergence theorem)."""
        return mesh_volume(self.vertices, self.faces)

    @property
    def bbox_diagonal(self) -> float:
        """Length of the axis-aligned bounding-box diagonal in unit-sphere space."""
        return float(np.linalg.norm(self.vertices.max(axis=0) - self.vertices.min(axis=0)))

    def input_vertices(self) -> np.ndarray:
        """(n, 3) float64 vertices in the input's own coordinates."""
        return self.normalization.from_unit(self.vertices)


@dataclass(frozen=True, eq=False, slots=True)
class Soup:
    """An input taken as a set of triangles: open, multi-part, non-manifold or
    self-intersecting, in the input's own coordinates.

    vertices: (n, 3) float64; faces: (m, 3) int32, each with three distinct
    vertices (orientation is not used); name: a label for reports;
    reason: why it was not taken as one closed 2-manifold (one line);
    dropped_faces: faces left out because they repeat a vertex (no area).
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = "soup"
    reason: str = ""
    dropped_faces: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _frozen(self.vertices, np.float64, (None, 3), "vertices"))
        object.__setattr__(self, "faces", _frozen(self.faces, np.int32, (None, 3), "faces"))

    @property
    def bbox_diagonal(self) -> float:
        """Length of the axis-aligned bounding-box diagonal (input units)."""
        return float(np.linalg.norm(self.vertices.max(axis=0) - self.vertices.min(axis=0)))


@dataclass(frozen=True, eq=False, slots=True)
class ProxyFacts:
    """How the closed proxy of a soup was built (input units).

    margin: offset of the proxy surface from the triangles; edge_length: grid
    spacing; attempts: proxies built (the margin grows after a failed
    containment check); faces: triangles of the proxy; seconds: build time.
    """

    margin: float
    edge_length: float
    attempts: int
    faces: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {"margin": float(self.margin), "edge_length": float(self.edge_length),
                "attempts": int(self.attempts), "faces": int(self.faces), "seconds": float(self.seconds)}


@dataclass(frozen=True, eq=False, slots=True)
class Samples:
    """Dense surface samples with outward unit normals.

    points: (k, 3) float64; normals: (k, 3) float64, unit length, outward.
    """

    points: np.ndarray
    normals: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", _frozen(self.points, np.float64, (None, 3), "points"))
        object.__setattr__(self, "normals", _frozen(self.normals, np.float64, (None, 3), "normals"))
        if len(self.points) != len(self.normals):
            raise ValueError("points and normals differ in length")


@dataclass(frozen=True, eq=False, slots=True)
class MedialAxis:
    """Medial balls from the shrinking-ball algorithm.

    centers: (p, 3) float64; radii: (p,) float64;
    contacts: (p, 2) int32 — the two sample indices each ball touches.
    """

    centers: np.ndarray
    radii: np.ndarray
    contacts: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "centers", _frozen(self.centers, np.float64, (None, 3), "centers"))
        object.__setattr__(self, "radii", _frozen(self.radii, np.float64, (None,), "radii"))
        object.__setattr__(self, "contacts", _frozen(self.contacts, np.int32, (None, 2), "contacts"))
        if not (len(self.centers) == len(self.radii) == len(self.contacts)):
            raise ValueError("centers, radii and contacts differ in length")


@dataclass(frozen=True, eq=False, slots=True)
class Skeleton:
    """Curve-skeleton graph with one ball per node.

    nodes: (q, 3) float64; radii: (q,) float64; edges: (e, 2) int32, undirected,
    each pair listed once.
    """

    nodes: np.ndarray
    radii: np.ndarray
    edges: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", _frozen(self.nodes, np.float64, (None, 3), "nodes"))
        object.__setattr__(self, "radii", _frozen(self.radii, np.float64, (None,), "radii"))
        object.__setattr__(self, "edges", _frozen(self.edges, np.int32, (None, 2), "edges"))
        if len(self.nodes) != len(self.radii):
            raise ValueError("nodes and radii differ in length")
        if len(self.edges) and (self.edges.min() < 0 or self.edges.max() >= len(self.nodes)):
            raise ValueError("edge index out of range")

    @property
    def degree(self) -> np.ndarray:
        """(q,) int64 number of incident edges per node."""
        return np.bincount(self.edges.ravel(), minlength=len(self.nodes)).astype(np.int64)

    @property
    def branch_nodes(self) -> np.ndarray:
        """(b,) int64 indices of nodes with degree > 2."""
        return np.flatnonzero(self.degree > 2)

    @property
    def leaf_nodes(self) -> np.ndarray:
        """(l,) int64 indices of nodes with degree 1."""
        return np.flatnonzero(self.degree == 1)

    def neighbors(self) -> list[list[int]]:
        """Adjacency list: ``neighbors()[i]`` is the sorted list of nodes joined to ``i``."""
        adj: list[list[int]] = [[] for _ in range(len(self.nodes))]
        for a, b in self.edges.tolist():
            adj[a].append(b)
            adj[b].append(a)
        return [sorted(n) for n in adj]

    def branches(self) -> list[list[int]]:
        """Paths between non-degree-2 nodes, as lists of node indices.

        Each path starts and ends at a node whose degree is not 2 (leaf or
        branch node); a cycle made only of degree-2 nodes is returned once,
        starting and ending at its smallest node.  Deterministic order.
        """
        adj = self.neighbors()
        deg = self.degree
        seen_edges: set[tuple[int, int]] = set()
        paths: list[list[int]] = []

        def walk(start: int, nxt: int) -> list[int]:
            path = [start, nxt]
            seen_edges.add((min(start, nxt), max(start, nxt)))
            prev, cur = start, nxt
            while deg[cur] == 2 and cur != start:
                a, b = adj[cur]
                step = b if a == prev else a
                key = (min(cur, step), max(cur, step))
                if key in seen_edges:
                    break
                seen_edges.add(key)
                path.append(step)
                prev, cur = cur, step
            return path

        for s in range(len(self.nodes)):
            if deg[s] != 2:
                for n in adj[s]:
                    if (min(s, n), max(s, n)) not in seen_edges:
                        paths.append(walk(s, n))
        for s in range(len(self.nodes)):
            if deg[s] == 2:
                for n in adj[s]:
                    if (min(s, n), max(s, n)) not in seen_edges:
                        paths.append(walk(s, n))
        return paths

    def components(self) -> np.ndarray:
        """(q,) int64 connected-component label per node (0-based, by smallest node)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        q = len(self.nodes)
        if q == 0:
            return np.zeros(0, dtype=np.int64)
        e = self.edges
        graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(q, q))
        _, labels = connected_components(graph, directed=False)
        return labels.astype(np.int64)


@dataclass(frozen=True, eq=False, slots=True)
class Joints:
    """Joint spheres (bending nodes).

    centers: (j, 3) float64; radii: (j,) float64;
    source: ``pointnet2`` | ``radius`` | ``manual`` (``+manual`` when extras were added).
    """

    centers: np.ndarray
    radii: np.ndarray
    source: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "centers", _frozen(self.centers, np.float64, (None, 3), "centers"))
        object.__setattr__(self, "radii", _frozen(self.radii, np.float64, (None,), "radii"))
        if len(self.centers) != len(self.radii):
            raise ValueError("centers and radii differ in length")

    @staticmethod
    def empty(source: str) -> "Joints":
        return Joints(centers=np.zeros((0, 3)), radii=np.zeros(0), source=source)


@dataclass(frozen=True, eq=False, slots=True)
class Section:
    """One cutting plane and its fitted quad.

    node: skeleton node index; kind: role of the node;
    origin: (3,) float64 point on the plane; normal: (3,) float64 unit;
    quad: (4, 3) float64 corners, in cyclic order.
    """

    node: int
    kind: NodeKind
    origin: np.ndarray
    normal: np.ndarray
    quad: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _frozen(self.origin, np.float64, (3,), "origin"))
        object.__setattr__(self, "normal", _frozen(self.normal, np.float64, (3,), "normal"))
        object.__setattr__(self, "quad", _frozen(self.quad, np.float64, (4, 3), "quad"))
        object.__setattr__(self, "kind", NodeKind(self.kind))

    @property
    def half_size(self) -> float:
        """Half the quad's shorter side (its sides 0-1 and 0-3)."""
        q = self.quad
        return 0.5 * min(float(np.linalg.norm(q[1] - q[0])), float(np.linalg.norm(q[3] - q[0])))


@dataclass(frozen=True, eq=False, slots=True)
class Cage:
    """A closed triangle cage.

    vertices: (c, 3) float64; faces: (f, 3) int32, outward;
    face_part: (f,) int32 — which tube / junction / cap each face came from
    (-1 where not applicable, e.g. baselines).
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_part: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _frozen(self.vertices, np.float64, (None, 3), "vertices"))
        object.__setattr__(self, "faces", _frozen(self.faces, np.int32, (None, 3), "faces"))
        object.__setattr__(self, "face_part", _frozen(self.face_part, np.int32, (None,), "face_part"))
        if len(self.face_part) != len(self.faces):
            raise ValueError("face_part and faces differ in length")

    @staticmethod
    def unlabelled(vertices: np.ndarray, faces: np.ndarray) -> "Cage":
        return Cage(vertices=vertices, faces=faces, face_part=np.full(len(faces), -1, dtype=np.int32))

    def transformed(self, normalization: Normalization) -> "Cage":
        """The same cage with vertices mapped from unit space to input coordinates."""
        return Cage(
            vertices=normalization.from_unit(self.vertices),
            faces=self.faces,
            face_part=self.face_part,
        )


@dataclass(frozen=True, eq=False, slots=True)
class Verification:
    """Measured facts about a cage against a mesh (no verdict strings).

    Volumes and distances are in the coordinates the check was run in.
    ``max_outside_distance`` is the largest signed distance of a mesh vertex
    outside the cage (0 when none is outside); ``min_gap`` the smallest distance
    between mesh and cage surfaces (0 when they touch or cross).
    ``enclosing_input``: the cage encloses the input itself (None: the same as
    ``enclosing``, the input being the closed mesh checked); for a triangle
    soup, whose ``enclosing`` and volumes are measured on its closed proxy,
    every input vertex is inside the cage and no input triangle crosses a cage
    triangle.
    """

    watertight: bool
    enclosing: bool
    self_intersecting: bool
    cage_volume: float
    mesh_volume: float
    volume_ratio: float
    faces: int
    outside_volume: float
    max_outside_distance: float
    min_gap: float
    vertices: int = 0
    details: dict[str, Any] = field(default_factory=dict)
    enclosing_input: bool | None = None

    @property
    def encloses_input(self) -> bool:
        """``enclosing_input``, or ``enclosing`` when the input is the mesh checked."""
        return bool(self.enclosing if self.enclosing_input is None else self.enclosing_input)

    @property
    def ok(self) -> bool:
        """Watertight, enclosing the input and free of self-intersection (for a closed mesh the
        input is the mesh checked; a soup's cage need not enclose its proxy, only its triangles)."""
        return bool(self.watertight and self.encloses_input and not self.self_intersecting)

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "watertight": bool(self.watertight),
            "enclosing": bool(self.enclosing),
            "enclosing_input": self.encloses_input,
            "self_intersecting": bool(self.self_intersecting),
            "volume_ratio": float(self.volume_ratio),
            "cage_volume": float(self.cage_volume),
            "mesh_volume": float(self.mesh_volume),
            "faces": int(self.faces),
            "vertices": int(self.vertices),
            "outside_volume": float(self.outside_volume),
            "max_outside_distance": float(self.max_outside_distance),
            "min_gap": float(self.min_gap),
            "details": dict(self.details),
        }


@dataclass(frozen=True, eq=False, slots=True)
class CageResult:
    """Everything one run produced, in the input's own coordinates.

    ``shape`` is the validated input (its vertices in unit space, with the
    normalisation to map back); ``method`` is the cage method that ran;
    ``medial``, ``skeleton``, ``joints``, ``sections`` and ``coarse_cage``
    (cage=mat only) are in input coordinates too; ``symmetry_plane`` is
    (4,) [n, d] with n.x = d in input coordinates, or None;
    ``stats`` holds stage facts for the report (skeleton metrics, counts, ...);
    ``input_facts`` how the input was taken (``mode`` closed | soup, and for a
    soup its triangles and proxy).
    """

    cage: Cage
    verification: Verification
    shape: Shape
    method: str
    skeleton: Skeleton | None = None
    joints: Joints | None = None
    sections: tuple[Section, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)
    medial: MedialAxis | None = None
    coarse_cage: Cage | None = None
    symmetry_plane: np.ndarray | None = None
    input_facts: dict[str, Any] = field(default_factory=lambda: {"mode": "closed"})


def mesh_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh.

    vertices: (n, 3) float64; faces: (m, 3) int. Positive for outward faces.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return 0.0
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


@dataclass(frozen=True, eq=False, slots=True)
class CoarseCage:
    """The coarse cage before inflation, with the mesh split into its parts.

    cage: the closed coarse cage; ``cage.face_part`` names the tube / junction /
    cap of every face; vertex_part: (n,) int32 part id of every *shape* vertex
    (the mesh cut by the section planes), matching the ids of ``face_part``;
    part_kind: one string per part id (``tube`` | ``junction`` | ``cap``).
    """

    cage: Cage
    vertex_part: np.ndarray
    part_kind: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertex_part", _frozen(self.vertex_part, np.int32, (None,), "vertex_part"))
        object.__setattr__(self, "part_kind", tuple(self.part_kind))
