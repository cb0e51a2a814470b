"""Structured configuration: one dataclass schema per stage, composed by Hydra.

The YAML tree lives in ``conf/`` (installed as the package ``o3dcage.conf``);
the schemas below type-check it.  The CLI and the Python API compose the very
same config: the CLI through ``hydra.main``, the API through :func:`compose`.
Nothing here starts Hydra at import time.
"""
from __future__ import annotations

import enum
import glob
import math
import os
import re
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

from o3dcage.errors import ConfigError

#: Hydra's name for our config package (``conf/`` in a checkout)
CONFIG_MODULE = "o3dcage.conf"
CONFIG_PATH = "pkg://o3dcage.conf"


def _require(ok: bool, key: str, value: Any, rule: str) -> None:
    """Raise ConfigError ``"<key> must be <rule>, got <value>"`` unless ``ok``.

    The schemas below call it from ``__post_init__``, so a bad value is refused
    wherever a config object is built: by hand, or by ``OmegaConf.to_object``
    from a composed config (:func:`to_object`)."""
    if not ok:
        raise ConfigError(f"{key} must be {rule}, got {value!r}")


class ComponentsPolicy(str, enum.Enum):
    union = "union"
    largest = "largest"
    error = "error"


class InputMode(str, enum.Enum):
    """How an input mesh is taken (``input.mode``)."""

    #: one closed 2-manifold after the safe repairs; anything else is refused
    closed = "closed"
    #: any triangle set: the pipeline runs on a closed proxy that contains every triangle
    soup = "soup"
    #: ``closed`` when the safe repairs give one closed 2-manifold, ``soup`` otherwise
    auto = "auto"


class CageMethod(str, enum.Enum):
    hull = "hull"
    obb = "obb"
    mat = "mat"


class JointsMethod(str, enum.Enum):
    pointnet2 = "pointnet2"
    radius = "radius"
    manual = "manual"
    none = "none"


class SymmetryMode(str, enum.Enum):
    auto = "auto"
    off = "off"
    plane = "plane"


class SupportMode(str, enum.Enum):
    """Which mesh vertices bound a cage face in Eq. 3 (inflate.eq5.support)."""

    #: the paper: every vertex of the face's part M'
    part = "part"
    #: the vertices whose nearest coarse-cage feature is (on) the face
    nearest = "nearest"
    #: as ``nearest``, among the faces of the vertex's own part
    nearest_part = "nearest_part"


class InflateMethod(str, enum.Enum):
    """Inflation methods (inflate.methods lists them in the order tried)."""

    #: the paper's Eq. 3-5 on the coarse cage's faces, with repair rounds
    eq5 = "eq5"
    #: as ``parts``, with parts whose hull strays from their points split (tighter)
    split = "split"
    #: every convex part pushed out to its mesh part, re-welded by a union
    parts = "parts"
    #: one coarse convex hull around the whole mesh (the last resort)
    hull = "hull"
    #: the mesh itself pushed out by Δd (meshes of at most inflate.mesh.max_faces faces)
    mesh = "mesh"


class MedialMethod(str, enum.Enum):
    """Shrinking-ball search of the medial stage."""

    #: bound search in a kd-tree with fitted surface-shell bounds (o3dcage.medial.surface_tree)
    tree = "tree"
    #: Ma et al.'s nearest-neighbour iteration with scipy's cKDTree (slow on spheres)
    kdtree = "kdtree"


class PiecePlanes(str, enum.Enum):
    """Where the planes of a convex piece come from (inflate.parts.piece_planes)."""

    #: the hull of the coarse piece
    coarse = "coarse"
    #: the hull of the mesh points the piece must hold
    points = "points"


class DeformMethod(str, enum.Enum):
    """Coordinates that bind a mesh to its cage (:func:`o3dcage.deform.bind`)."""

    #: mean value coordinates (Ju et al. 2005): affine-exact, defined everywhere
    mvc = "mvc"
    #: Green coordinates (Lipman et al. 2008): conformal, shape-preserving; points inside the cage only
    green = "green"


class MeshFormat(str, enum.Enum):
    obj = "obj"
    ply = "ply"
    off = "off"
    stl = "stl"
    glb = "glb"
    gltf = "gltf"


@dataclass
class ProxyConfig:
    """The closed solid built around a triangle soup (``input.proxy``).

    The proxy is the level set ``distance = margin`` of the unsigned distance to
    the soup's triangles, with the enclosed space filled, sampled at about
    ``grid_points`` points (the cost of the proxy is about proportional to it)."""

    #: points of the sampling grid (both lattices of manifold3d's body-centred grid)
    grid_points: int = 250000
    #: bounds of the grid cells along the longest side of the bounding box
    min_resolution: int = 24
    max_resolution: int = 256
    #: offset of the proxy surface from the triangles, in grid cells (>= 1 keeps every
    #: triangle inside the sampled field; the containment is verified after)
    margin_cells: float = 1.1
    #: directions of the visibility rays that fill space enclosed by a surface with holes
    rays: int = 16
    #: a grid point the outside reaches is filled when at least this fraction of its rays hit the soup
    enclosed_fraction: float = 0.9
    #: margin growth per retry when the proxy fails to contain a triangle
    growth: float = 1.5
    #: proxies built before giving up
    attempts: int = 4

    def __post_init__(self) -> None:
        _require(self.grid_points >= 1000, "input.proxy.grid_points", self.grid_points, ">= 1000")
        _require(8 <= self.min_resolution <= self.max_resolution, "input.proxy.min_resolution",
                 self.min_resolution, f"in [8, input.proxy.max_resolution={self.max_resolution}]")
        _require(self.margin_cells >= 0.5, "input.proxy.margin_cells", self.margin_cells, ">= 0.5")
        _require(self.rays >= 1, "input.proxy.rays", self.rays, ">= 1")
        _require(0.0 < self.enclosed_fraction <= 1.0, "input.proxy.enclosed_fraction", self.enclosed_fraction,
                 "in (0, 1]")
        _require(self.growth > 1.0, "input.proxy.growth", self.growth, "> 1")
        _require(self.attempts >= 1, "input.proxy.attempts", self.attempts, ">= 1")


@dataclass
class InputConfig:
    """``input.path`` (the CLI also takes ``input=PATH``), the input mode and the repair policy."""

    path: Optional[str] = None
    #: ``closed`` | ``soup`` | ``auto`` (closed when the safe repairs give one closed 2-manifold)
    mode: InputMode = InputMode.auto
    proxy: ProxyConfig = field(default_factory=ProxyConfig)
    #: apply the safe repairs: weld duplicates, drop degenerate/duplicate faces, orient
    repair: bool = True
    components: ComponentsPolicy = ComponentsPolicy.union
    #: vertices closer than this fraction of the bbox diagonal are welded
    weld_tolerance: float = 1e-7
    #: a face with area below this fraction of diagonal**2 is degenerate
    degenerate_area: float = 1e-14
    #: |volume| below this fraction of the bbox diagonal cubed is "near zero"
    min_volume_fraction: float = 1e-6

    def __post_init__(self) -> None:
        _require(self.weld_tolerance >= 0, "input.weld_tolerance", self.weld_tolerance, ">= 0")


@dataclass
class SamplingConfig:
    #: number of surface samples in the dense cloud
    points: int = 50000
    #: oversampling factor before Poisson-disk thinning
    oversample: int = 3
    #: sample normals interpolate corner normals averaged over the faces around each
    #: vertex within this angle of the sample's face (0 = flat triangle normals)
    smooth_angle_deg: float = 30.0

    def __post_init__(self) -> None:
        _require(self.points >= 1000, "sampling.points", self.points, ">= 1000")
        _require(self.oversample >= 1, "sampling.oversample", self.oversample, ">= 1")


@dataclass
class MedialConfig:
    #: shrinking search: ``tree`` (bounded surface kd-tree, default) or ``kdtree`` (scipy, Ma et al. iteration)
    method: MedialMethod = MedialMethod.tree
    #: a sample blocks a ball only when deeper than this fraction of the ray-start radius
    #: (kdtree method: of the current radius); hides the facets of curved meshes
    tolerance: float = 0.005
    #: denoise: minimum separation angle (degrees) at the centre between the two contacts
    min_separation_deg: float = 25.0
    #: denoise: drop balls smaller than this (unit space)
    min_radius: float = 1e-4
    #: denoise: drop balls smaller than this multiple of the mean sample spacing
    min_radius_spacing: float = 0.5
    #: rays start this far inside the surface along the inward normal (unit space)
    ray_offset: float = 1e-6
    #: tree method: target samples per leaf
    leaf_size: int = 8
    #: tree method: second-pass samples start from the seed contacts of 2**this nearby leaves
    seed_leaves_log2: int = 2
    #: kdtree method: maximum shrinking iterations (unconverged balls are dropped)
    max_iterations: int = 30
    #: threads for the searches (-1 = all cores)
    workers: int = 2


@dataclass
class SkeletonConfig:
    #: width of the geodesic level-set bands (unit space): about the node spacing
    band_width: float = 0.04
    #: prune a leaf branch sticking out of its branch node's ball by less than this
    #: multiple of its own thickness
    prune_ratio: float = 1.5
    #: surface samples of the level-set graph
    graph_points: int = 12000
    #: nearest neighbours each graph sample links to
    neighbors: int = 10
    #: links longer than this multiple of the median sample spacing are dropped
    link_factor: float = 3.0
    #: rounds of cycle collapse, branch-node merging and leaf pruning
    max_clean_rounds: int = 8
    #: node radius = this quantile of the distances to the node's surface samples
    #: (at least the inscribed radius); 0 = inscribed radius
    radius_quantile: float = 0.3

    def __post_init__(self) -> None:
        _require(self.band_width > 0, "skeleton.band_width", self.band_width, "> 0")
        _require(0 <= self.radius_quantile <= 1, "skeleton.radius_quantile", self.radius_quantile, "in [0, 1]")


@dataclass
class JointsConfig:
    method: JointsMethod = JointsMethod.pointnet2
    #: manual joints, input coordinates: [[x, y, z], ...]
    points: list[Any] = field(default_factory=list)
    #: manual joints added to the predicted ones (input coordinates)
    extra: list[Any] = field(default_factory=list)
    #: path of PointNet++ weights; null = the shipped ones (o3dcage/joints/weights/)
    weights: Optional[str] = None
    #: pointnet2: existence score threshold; null = the value chosen in training (weights card)
    threshold: Optional[float] = None
    #: pointnet2: candidates this close (unit space) to a stronger one merge into it; null = from the weights
    nms_distance: Optional[float] = None
    #: pointnet2: import PyTorch and load the weights in a helper process while the surface is
    #: sampled and the medial axis shrunk (the same joints); null = when a core is free (the
    #: 1-minute load average is below the usable cores less a quarter), false = all in this process
    helper: Optional[bool] = None
    #: joints closer than this (unit space) merge; a projected joint this close to a skeleton node takes the node
    merge_distance: float = 0.03
    #: a joint at most this far (unit space) from the skeleton keeps its position: the skeleton
    #: bends through it (0 = project every joint onto the skeleton)
    pull_distance: float = 0.3
    #: ... when the bent edges stay inside the shape, or outside by less than this (unit space)
    pull_tolerance: float = 0.02
    #: radius heuristic: relative radius change that marks a joint
    radius_change: float = 0.25
    #: radius heuristic: window half-width, multiple of the branch's median radius
    radius_window: float = 2.0
    #: radius heuristic: no joint closer (arc length) than this multiple of the node radius to a branch end
    radius_end_margin: float = 1.0


@dataclass
class SectionsConfig:
    """Cutting planes at joint, leaf and branch nodes (:mod:`o3dcage.sections.cut`).

    Lengths are multiples of the local skeleton radius unless stated.
    """

    #: sections closer than this multiple of the local radius along a branch merge
    min_spacing: float = 1.0
    #: a junction's arm sections sit this multiple of the branch node's radius
    #: along each incident branch (just outside the junction ball)
    junction_scale: float = 1.0
    #: ... then moved out along the branch until the quad's half-diagonal is at
    #: most this multiple of the branch's own cross-section (the smaller quad of
    #: four radii further out and of the next joint / mid-branch; 0 = never move)
    arm_ratio: float = 1.5
    #: a branch between two junctions too short for two arm sections gets one
    #: short tube this multiple of the local radius long, where the junction balls meet
    short_tube_length: float = 0.5
    #: ... and a short tube never spans more than this fraction of its branch
    #: (a leaf branch too short for its arm section: the tube sits at the tip)
    short_tube_fraction: float = 0.5
    #: a leaf branch shorter than this (unit space: the bounding sphere has
    #: radius 1) and without a joint is absorbed by its junction (0 = keep all:
    #: every skeleton branch gets a tube)
    min_leaf_length: float = 0.0
    #: add a section where a branch leaves the straight tube between its
    #: neighbouring sections by more than this multiple of the radius (0 = never)
    bend_deviation: float = 1.0
    #: ... and by at least this much (unit space), so thin wiggly branches get no bend sections
    bend_min_deviation: float = 0.05
    #: coarse-cage face budget: while a genus-0 cage on the planned sections would
    #: have more triangles (8 x sections - 4), the bend sections are given up, then
    #: leaf sections of branches that keep a tube without them; every branch keeps
    #: one tube and every joint its section (0 = no budget)
    max_faces: int = 150
    #: ... a leaf section is given up only when the section before it is at most this
    #: multiple of its quad's smaller half-size away (a tip pyramid then closes the branch)
    leaf_drop_ratio: float = 12.0
    #: ... then a joint section is given up when another section of its branch lies
    #: within this distance (unit space; it still covers the joint; 0 = never); two joints
    #: closer than min_spacing share one section halfway when it lies this near to both
    joint_cover: float = 0.05
    #: the skeleton direction at a section is averaged over +- this multiple of the radius
    tangent_window: float = 1.0
    #: when no contour loop surrounds the node, accept the nearest one within this multiple of the radius
    max_loop_distance: float = 2.0
    #: smallest quad half-size (unit space); thinner quads are widened
    min_quad_half: float = 0.002

    def __post_init__(self) -> None:
        _require(0 <= self.short_tube_fraction <= 1, "sections.short_tube_fraction", self.short_tube_fraction,
                 "in [0, 1]")


@dataclass
class SymmetryConfig:
    mode: SymmetryMode = SymmetryMode.auto
    #: explicit plane [nx, ny, nz, d] (unit space, n.x = d) when mode=plane
    plane: Optional[list[float]] = None
    #: accept a plane when the mean reflection error is below this (unit space)
    tolerance: float = 0.02
    #: surface samples used to detect and score the plane
    samples: int = 4000
    #: refinement iterations per candidate plane (reflect, closest points, refit)
    iterations: int = 12
    #: a plane that maps every mesh vertex within this (unit space) of a mesh vertex (a
    #: mesh mirror-symmetric vertex for vertex: ~1e-9) makes the skeleton, joints, sections
    #: and coarse cage one half and its mirror image (:mod:`o3dcage.symmetry.mirror`); 0 = never
    exact_tolerance: float = 1e-6


@dataclass
class CageConfig:
    #: ``mat`` (the medial-axis pipeline) or a baseline: ``hull``, ``obb``
    method: CageMethod = CageMethod.mat
    #: outward offset of baseline cages, fraction of the bbox diagonal
    offset: float = 0.005
    #: cage=mat, coarse cage (:func:`o3dcage.coarse.build.build_coarse_cage`): 0 = a leaf
    #: quad closes its tube flat; > 0 = a pyramid cap whose apex is this multiple of
    #: the quad's smaller half-size beyond it
    cap_height: float = 0.0
    #: ... coplanar triangles of the welded cage merge within this distance (unit space; 0 = off)
    merge_tolerance: float = 1e-4

    def __post_init__(self) -> None:
        _require(self.offset >= 0, "cage.offset", self.offset, ">= 0")


@dataclass
class SurfacePointsConfig:
    """The mesh points that bound the cage faces (``inflate.points``)."""

    #: spacing of the surface points on long triangles, fraction of the bbox diagonal
    spacing: float = 0.01
    #: at most this many extra surface points (the spacing grows to fit)
    budget: int = 50000

    def __post_init__(self) -> None:
        _require(self.spacing > 0, "inflate.points.spacing", self.spacing, "> 0")
        _require(self.budget >= 0, "inflate.points.budget", self.budget, ">= 0")


@dataclass
class CleanConfig:
    """Clean-up of the coarse cage before and of the cages after inflation (``inflate.clean``)."""

    #: simplify the coarse cage within this fraction of the diagonal first (0 = off)
    coarse_simplify: float = 0.003
    #: vertices closer than this fraction of the diagonal are welded (else move as one);
    #: thinner faces get no anchor plane
    tie_tolerance: float = 0.001
    #: degenerate output triangles (lower than this fraction of the diagonal) are welded / flipped away
    tidy_tolerance: float = 1.0e-6

    def __post_init__(self) -> None:
        for key in ("coarse_simplify", "tie_tolerance", "tidy_tolerance"):
            value = getattr(self, key)
            _require(value >= 0, f"inflate.clean.{key}", value, ">= 0")


@dataclass
class Eq5Config:
    """The paper's Eq. 3-5 on the coarse cage's own faces (``inflate.eq5``, method ``eq5``)."""

    #: λ of Eq. 5: weight of the face-normal term against the proximity term
    lambda_normal: float = 0.1
    #: Eq. 3-5 passes per solve
    iterations: int = 5
    #: weight of the (soft) plane rows against the proximity rows in the least squares
    plane_weight: float = 100.0
    #: each Eq. 3-5 pass takes the faces' current normals (else the coarse ones throughout)
    update_normals: bool = True
    #: which mesh points bound a face in Eq. 3 (see SupportMode)
    support: SupportMode = SupportMode.nearest

    def __post_init__(self) -> None:
        _require(self.lambda_normal >= 0, "inflate.eq5.lambda_normal", self.lambda_normal, ">= 0")
        _require(self.iterations >= 1, "inflate.eq5.iterations", self.iterations, ">= 1")
        _require(self.plane_weight > 0, "inflate.eq5.plane_weight", self.plane_weight, "> 0")


@dataclass
class PartsConfig:
    """Convex pieces pushed out to their mesh parts and re-welded (``inflate.parts``, methods
    ``parts`` and ``split``)."""

    #: the planes of a piece come from its points' hull or the coarse piece
    piece_planes: PiecePlanes = PiecePlanes.points
    #: facet normals of a piece within this angle (degrees) merge into one plane
    piece_angle: float = 16.0
    #: piece hulls triangulated from qhull instead of manifold3d's hull (which can fold on
    #: near-degenerate points); a parts / split cage that fails crossing itself is built
    #: once more this way in any case
    robust_hulls: bool = False
    #: manifold3d simplification tolerance of the weld, fraction of the diagonal (0 = off)
    weld_simplify: float = 0.0005

    def __post_init__(self) -> None:
        _require(0 <= self.piece_angle <= 90, "inflate.parts.piece_angle", self.piece_angle, "in [0, 90]")
        _require(self.weld_simplify >= 0, "inflate.parts.weld_simplify", self.weld_simplify, ">= 0")


@dataclass
class SplitConfig:
    """Concave pieces cut before the parts inflation (``inflate.split``, method ``split``)."""

    #: a piece whose hull has a facet farther than this fraction of the diagonal from its
    #: points is cut in two (recursively, up to ``depth`` cuts)
    concavity: float = 0.03
    depth: int = 2
    #: ... the most concave pieces first, at most this many cuts in all (null = no limit)
    budget: Optional[int] = None

    def __post_init__(self) -> None:
        _require(self.concavity >= 0, "inflate.split.concavity", self.concavity, ">= 0")
        _require(self.depth >= 0, "inflate.split.depth", self.depth, ">= 0")
        _require(self.budget is None or self.budget >= 0, "inflate.split.budget", self.budget, "null or >= 0")


@dataclass
class HullConfig:
    """One coarse convex hull around the whole mesh (``inflate.hull``, method ``hull``)."""

    #: facet normals within this angle (degrees) merge into one plane
    angle: float = 8.0

    def __post_init__(self) -> None:
        _require(0 <= self.angle <= 90, "inflate.hull.angle", self.angle, "in [0, 90]")


@dataclass
class MeshMethodConfig:
    """The mesh itself pushed out by Δd (``inflate.mesh``, method ``mesh``)."""

    #: only for meshes with at most this many faces (offsets of finer meshes cross
    #: themselves at creases and thin parts too often to be worth the decimation)
    max_faces: int = 160

    def __post_init__(self) -> None:
        _require(self.max_faces >= 0, "inflate.mesh.max_faces", self.max_faces, ">= 0")


@dataclass
class DecimateConfig:
    """Enclosing edge collapses of a verified cage down to ``inflate.max_faces`` (``inflate.decimate``)."""

    #: no collapse may add more than this fraction of the mesh volume
    max_cost: float = 0.003
    #: ... raised by this factor when the collapses stall above max_faces, at most
    #: ``cap_levels`` times
    cap_growth: float = 2.0
    cap_levels: int = 5
    #: the cheapest collapses whose star has at most this many planes get the exact (LP) position
    lp_planes: int = 16
    #: ... once the cage has at most this multiple of max_faces faces (earlier collapses are cheap)
    lp_faces: float = 4.0
    #: at most this many rounds of collapses per decimation call (then the next cap level, or
    #: the mesh collapses, go on)
    rounds: int = 60
    #: a cage still above max_faces after the last cap level (and with no ring left to give
    #: up) gets one more level without a cap: max_faces is a budget, not a wish
    uncapped_last: bool = True

    def __post_init__(self) -> None:
        _require(self.max_cost >= 0, "inflate.decimate.max_cost", self.max_cost, ">= 0")
        _require(self.cap_growth >= 1.0, "inflate.decimate.cap_growth", self.cap_growth, ">= 1")
        _require(self.cap_levels >= 0, "inflate.decimate.cap_levels", self.cap_levels, ">= 0")
        _require(self.lp_planes >= 0, "inflate.decimate.lp_planes", self.lp_planes, ">= 0")
        _require(self.lp_faces >= 0, "inflate.decimate.lp_faces", self.lp_faces, ">= 0")
        _require(self.rounds >= 1, "inflate.decimate.rounds", self.rounds, ">= 1")


@dataclass
class MeshCollapseConfig:
    """Collapses tested against the mesh for a cage the decimation leaves above
    ``inflate.max_faces`` (``inflate.mesh_collapse``, :mod:`o3dcage.inflate.mesh_collapse`)."""

    #: on: a cage stuck above max_faces gets these collapses, each adding at most the
    #: volume cap of its level
    enabled: bool = True
    #: ... from this cap level on (0: already at the first cap), before the cap is raised
    level: int = 1


@dataclass
class ShrinkConfig:
    """Vertices moved back towards the mesh after every decimation (``inflate.shrink``)."""

    #: a shrunk cage the verification finds leaking gets its vertices near the leak put back
    #: (then verified again) at most this many times before the whole shrink is undone
    repairs: int = 2
    #: decimate-then-shrink rounds per cap level (each capped decimation is followed by a shrink)
    rounds: int = 1
    #: shrink sweeps after every decimation (0 = off)
    sweeps: int = 4
    #: ... but only this many while the cage is still above max_faces (its next decimation
    #: undoes part of it, so the full sweeps there cost time for little volume)
    sweeps_between: int = 1
    #: a soup's cage (built around its proxy) gets this many sweeps toward the input triangles
    #: themselves at the end (0 = off)
    soup_sweeps: int = 8

    def __post_init__(self) -> None:
        _require(self.repairs >= 0, "inflate.shrink.repairs", self.repairs, ">= 0")
        _require(self.rounds >= 0, "inflate.shrink.rounds", self.rounds, ">= 0")
        _require(self.soup_sweeps >= 0, "inflate.shrink.soup_sweeps", self.soup_sweeps, ">= 0")
        _require(self.sweeps <= 0 or 0 <= self.sweeps_between <= self.sweeps, "inflate.shrink.sweeps_between",
                 self.sweeps_between, f"in 0..inflate.shrink.sweeps ({self.sweeps})")


@dataclass
class RingsConfig:
    """The rings the inflation keeps at the sections (``inflate.rings``,
    :mod:`o3dcage.inflate.ring_guard`, :mod:`o3dcage.inflate.ring_budget`)."""

    #: cut every built cage along the section planes and keep the rings through the
    #: decimation and the shrink (false: the cage is decimated as a generic enclosing mesh)
    keep: bool = True
    #: the vertices one ring is expected to cost: the guarded sections are thinned to
    #: what max_faces has room for before the decimation, then one by one while it stalls
    vertices_per_ring: float = 4.0
    #: the ring the refinement keeps (stricter than the reported test: 0.35 r, 2.5 r, 3, 180°):
    #: at least this many vertices within ``slab`` x r of the plane and ``reach`` x r of the
    #: centre, no angular gap of ``max_gap_deg`` or more around the axis
    min_vertices: int = 3
    slab: float = 0.3
    reach: float = 2.3
    max_gap_deg: float = 170.0
    #: from this cap level on, a ladder stalled above max_faces gives up rings (the next ones
    #: of the release order) before it raises the cap (inflate.decimate.cap_levels: only at the top)
    release_level: int = 3
    #: ... that many rings at a time: this share of the rings the faces above max_faces
    #: would hold (at least one; the other faces may go by dearer collapses)
    release_share: float = 1.0

    def __post_init__(self) -> None:
        _require(self.release_level >= 0, "inflate.rings.release_level", self.release_level, ">= 0")
        _require(0 < self.release_share <= 1, "inflate.rings.release_share", self.release_share, "in (0, 1]")
        _require(self.vertices_per_ring > 0, "inflate.rings.vertices_per_ring", self.vertices_per_ring, "> 0")
        _require(self.min_vertices >= 1, "inflate.rings.min_vertices", self.min_vertices, ">= 1")
        _require(self.slab > 0 and self.reach > 0, "inflate.rings.slab / reach", (self.slab, self.reach), "> 0")
        _require(0 < self.max_gap_deg <= 360, "inflate.rings.max_gap_deg", self.max_gap_deg, "in (0, 360]")


@dataclass
class InflateConfig:
    """Cage inflation (:mod:`o3dcage.inflate.driver`): Eq. 3-5, repair rounds, fallbacks,
    then decimation and shrink.  The settings of one method or step are in its section."""

    #: anchor offset Δd, fraction of the bbox diagonal (0 = tight wrapping)
    delta: float = 0.002
    #: methods tried in order until one verifies
    methods: list[InflateMethod] = field(
        default_factory=lambda: [
            InflateMethod.mesh, InflateMethod.split, InflateMethod.parts, InflateMethod.eq5, InflateMethod.hull
        ]
    )
    #: after the first method that verifies, these run too; the best verified cage wins
    compete: list[InflateMethod] = field(default_factory=lambda: [InflateMethod.hull])
    #: a verified cage with more faces is decimated (enclosing edge collapses) down to this
    max_faces: int = 160
    #: local repair rounds after the solve (eq5) or the weld (parts, split), per method
    repair_budget: int = 12
    #: let faces (eq5) and piece planes (parts, split) that start outside their part move
    #: in to it (the paper keeps them)
    inward: bool = False
    #: smallest clearance a face keeps when it gives up Δd to untangle, fraction of the diagonal
    min_clearance: float = 0.0001
    points: SurfacePointsConfig = field(default_factory=SurfacePointsConfig)
    clean: CleanConfig = field(default_factory=CleanConfig)
    eq5: Eq5Config = field(default_factory=Eq5Config)
    parts: PartsConfig = field(default_factory=PartsConfig)
    split: SplitConfig = field(default_factory=SplitConfig)
    hull: HullConfig = field(default_factory=HullConfig)
    mesh: MeshMethodConfig = field(default_factory=MeshMethodConfig)
    decimate: DecimateConfig = field(default_factory=DecimateConfig)
    mesh_collapse: MeshCollapseConfig = field(default_factory=MeshCollapseConfig)
    shrink: ShrinkConfig = field(default_factory=ShrinkConfig)
    rings: RingsConfig = field(default_factory=RingsConfig)

    def __post_init__(self) -> None:
        _require(self.delta >= 0, "inflate.delta", self.delta, ">= 0")
        _require(self.max_faces >= 4, "inflate.max_faces", self.max_faces, ">= 4")
        _require(self.repair_budget >= 0, "inflate.repair_budget", self.repair_budget, ">= 0")
        _require(self.min_clearance >= 0, "inflate.min_clearance", self.min_clearance, ">= 0")
        levels = self.decimate.cap_levels
        _require(0 <= self.mesh_collapse.level <= levels, "inflate.mesh_collapse.level", self.mesh_collapse.level,
                 f"in 0..inflate.decimate.cap_levels ({levels})")


@dataclass
class VerifyConfig:
    #: the cage encloses when outside volume <= this fraction of the mesh volume
    volume_tolerance: float = 1e-6
    #: ... and no mesh vertex lies farther outside than this fraction of the diagonal
    distance_tolerance: float = 1e-5
    #: run the self-intersection check (costly for dense cages)
    self_intersection: bool = True

    def __post_init__(self) -> None:
        _require(self.volume_tolerance >= 0, "verify.volume_tolerance", self.volume_tolerance, ">= 0")
        _require(self.distance_tolerance >= 0, "verify.distance_tolerance", self.distance_tolerance, ">= 0")


@dataclass
class OutputConfig:
    #: directory for outputs; null = Hydra's run directory (CLI) / nothing written (API)
    dir: Optional[str] = None
    format: MeshFormat = MeshFormat.obj
    #: also write medial/skeleton/sections/joints debug files
    debug: bool = False
    #: write report.html / report.md with renders
    html: bool = True
    #: the CLI refuses an output folder whose disk has less free space (MB) before it starts
    min_free_mb: float = 32.0
    #: give report.html's 3D view a bend slider per joint (-60..+60 degrees; needs output.html)
    bend: bool = False
    #: sliders at most, the largest limbs first (each adds 12 poses to the page)
    bend_joints: int = 12

    def __post_init__(self) -> None:
        _require(self.min_free_mb >= 0, "output.min_free_mb", self.min_free_mb, ">= 0")
        _require(1 <= self.bend_joints <= 12, "output.bend_joints", self.bend_joints, "in 1..12")


@dataclass
class DeformConfig:
    """How a mesh follows its cage (``o3dcage-deform``, ``o3dcage-bend``)."""

    method: DeformMethod = DeformMethod.mvc


@dataclass
class RunConfig:
    """Limits of one run: a stage still running ``timeout_s`` seconds after the run started
    stops with :class:`o3dcage.errors.RunTimeoutError` (null: no limit; enforced where the run
    owns the main thread); a run whose estimated peak memory exceeds ``max_memory_gb`` (null: 80 %
    of the machine's memory) is refused before the heavy stages."""

    timeout_s: Optional[float] = 1800.0
    max_memory_gb: Optional[float] = None

    def __post_init__(self) -> None:
        _require(self.timeout_s is None or self.timeout_s > 0, "run.timeout_s", self.timeout_s, "> 0 or null")
        _require(self.max_memory_gb is None or self.max_memory_gb > 0, "run.max_memory_gb", self.max_memory_gb,
                 "> 0 or null")


@dataclass
class Config:
    seed: int = 0
    #: measure CD-Con / HD-Con of the skeleton (cage=mat) for report.json
    skeleton_metrics: bool = True
    input: InputConfig = field(default_factory=InputConfig)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    medial: MedialConfig = field(default_factory=MedialConfig)
    skeleton: SkeletonConfig = field(default_factory=SkeletonConfig)
    joints: JointsConfig = field(default_factory=JointsConfig)
    sections: SectionsConfig = field(default_factory=SectionsConfig)
    symmetry: SymmetryConfig = field(default_factory=SymmetryConfig)
    cage: CageConfig = field(default_factory=CageConfig)
    inflate: InflateConfig = field(default_factory=InflateConfig)
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    deform: DeformConfig = field(default_factory=DeformConfig)
    run: RunConfig = field(default_factory=RunConfig)


@dataclass
class VerifyAppConfig:
    """Config of ``o3dcage-verify mesh=PATH cage=PATH``."""

    mesh: Optional[str] = None
    #: the CLI accepts ``cage=PATH`` for this
    cage_path: Optional[str] = None
    input: InputConfig = field(default_factory=InputConfig)
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    output: OutputConfig = field(default_factory=OutputConfig)


@dataclass
class DeformAppConfig:
    """Config of ``o3dcage-deform mesh=PATH cage=PATH deformed_cage=PATH``."""

    #: the mesh to deform (the CLI also takes ``input=PATH``); its vertex order is kept
    mesh: Optional[str] = None
    #: the rest cage (the CLI takes ``cage=PATH``)
    cage_path: Optional[str] = None
    #: the same cage (same faces) in its new pose
    deformed_cage: Optional[str] = None
    #: a ``binding.npz`` of this mesh and rest cage to reuse; null = bind anew
    binding: Optional[str] = None
    deform: DeformConfig = field(default_factory=DeformConfig)
    output: OutputConfig = field(default_factory=OutputConfig)


@dataclass
class BendAppConfig(Config):
    """Config of ``o3dcage-bend input=PATH joint=K angle=DEG``: the pipeline's config plus the bend."""

    #: a cage to reuse instead of building one (the CLI takes ``cage=PATH``; ``cage=mat|hull|obb``
    #: still selects the cage method)
    cage_path: Optional[str] = None
    #: the joint to bend: its index in the joints found, or [x, y, z] (input coordinates) for the nearest
    joint: Any = None
    #: bend angle, degrees (the sign follows the right hand about ``axis``)
    angle: float = 45.0
    #: rotation axis hint [x, y, z], made perpendicular to the bone; null = the flexion axis of a bent
    #: joint, else the perpendicular nearest to +z (the front view's line of sight)
    axis: Optional[list[float]] = None

    def __post_init__(self) -> None:
        _require(math.isfinite(self.angle) and abs(self.angle) <= 180.0, "angle", self.angle, "in [-180, 180]")


def register_configs() -> None:
    """Store the schemas in Hydra's ConfigStore (idempotent; call before composing)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    cs.store(name="base_verify_app", node=VerifyAppConfig)
    cs.store(name="base_deform_app", node=DeformAppConfig)
    cs.store(name="base_bend_app", node=BendAppConfig)


def _expand_glob(value: str) -> str:
    """``a.obj,b.obj`` stays; a value with ``*``/``?``/``[`` becomes the sorted matches."""
    parts = []
    for part in value.split(","):
        if any(ch in part for ch in "*?[") and not part.startswith("glob("):
            matches = sorted(glob.glob(os.path.expanduser(part)))
            if not matches:
                raise ConfigError(f"input pattern {part!r} matches no file")
            parts.extend(matches)
        else:
            parts.append(part)
    return ",".join(parts)


#: characters Hydra's override grammar takes in an unquoted value
_PLAIN_VALUE = re.compile(r"[A-Za-z0-9_./\-+:~@%]*")


def _hydra_quoted(path: str) -> str:
    """``path`` as a Hydra override value: as it is when plain, else single-quoted (spaces,
    non-ASCII letters, brackets...), with its quotes and backslashes escaped."""
    if _PLAIN_VALUE.fullmatch(path) or (len(path) > 1 and path[0] == path[-1] and path[0] in "'\""):
        return path
    return "'" + path.replace("\\", "\\\\").replace("'", "\\'") + "'"


def rewrite_overrides(overrides: Sequence[str]) -> list[str]:
    """Accept ``input=PATH`` (and ``input=a,b`` / ``input='dir/*.obj'``) as ``input.path=...``.

    Everything else passes through unchanged.
    """
    out = []
    for item in overrides:
        if item.startswith("input=") or item.startswith("+input="):
            value = item.split("=", 1)[1]
            out.append("input.path=" + ",".join(_hydra_quoted(part) for part in _expand_glob(value).split(",")))
        else:
            out.append(item)
    return out


def compose(overrides: Sequence[str] = (), config_name: str = "config") -> Any:
    """Compose the config the CLI would use, as an OmegaConf DictConfig.

    ``overrides`` are Hydra override strings, e.g. ``["cage=obb", "seed=3"]``.
    Safe to call repeatedly and from inside a running Hydra app.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    register_configs()
    overrides = rewrite_overrides(list(overrides))
    try:
        if GlobalHydra.instance().is_initialized():
            return hydra_compose(config_name=config_name, overrides=overrides)
        with initialize_config_module(config_module=CONFIG_MODULE, version_base=None):
            return hydra_compose(config_name=config_name, overrides=overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(f"bad configuration: {' '.join(str(exc).split())}") from exc


def to_object(cfg: Any) -> Any:
    """DictConfig -> the typed dataclass tree (``Config``, ``VerifyAppConfig``, ...).

    ``OmegaConf.to_object`` builds every dataclass through its constructor, so the
    range checks of their ``__post_init__`` run here and raise ConfigError."""
    from omegaconf import OmegaConf

    if isinstance(cfg, (Config, VerifyAppConfig, DeformAppConfig)):
        return cfg
    return OmegaConf.to_object(cfg)
