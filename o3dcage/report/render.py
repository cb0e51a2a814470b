"""Headless PNG renders with matplotlib's Agg canvas (no display, no GPU, no pyplot state).

Meshes are drawn with an orthographic camera: back faces culled, faces sorted
back to front (painter's algorithm) and Lambert-shaded. A cage is overlaid as
translucent front faces plus a wireframe whose edges are split into short
segments and tested against a depth map of the mesh, so the parts of the cage
hidden behind the mesh are drawn faint. Every figure is a
:class:`matplotlib.figure.Figure` on its own :class:`FigureCanvasAgg`; functions
return PNG bytes and never touch files or global state.
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from o3dcage.geometry.normals import face_areas, face_normals

#: faces drawn per mesh at most; larger meshes are simplified for display
DISPLAY_FACES = 6000
#: depth-map resolution (cells along the longer image side) for the hidden-line test
DEPTH_CELLS = 240

MESH_RGB = np.array([0.62, 0.68, 0.76])
CAGE_RGB = np.array([0.90, 0.45, 0.10])
SECTION_COLORS = {"leaf": "#2ca02c", "branch": "#d62728", "joint": "#9467bd", "junction_arm": "#17becf", "bend": "#ff7f0e"}
#: a section the final cage has no ring of vertices around (the ring test of o3dcage.verify.rings)
UNRINGED_COLOR = "#e6007e"


@dataclass(frozen=True, slots=True)
class View:
    """An orthographic camera: it looks along ``forward`` with ``up`` pointing up on screen."""

    name: str
    forward: tuple[float, float, float]
    up: tuple[float, float, float]

    def basis(self) -> np.ndarray:
        """(3, 3) rows: screen right, screen up, towards the viewer."""
        f = np.asarray(self.forward, dtype=np.float64)
        f = f / np.linalg.norm(f)
        u = np.asarray(self.up, dtype=np.float64)
        u = u - f * (u @ f)
        u = u / np.linalg.norm(u)
        return np.stack([np.cross(f, u), u, -f])


#: the three views of a report: front (+z to the viewer), side (+x), top (+y)
VIEWS: tuple[View, ...] = (
    View("front", (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    View("side", (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    View("top", (0.0, -1.0, 0.0), (0.0, 0.0, -1.0)),
)


# --------------------------------------------------------------------------- geometry helpers
#: vertex clustering is tried again with a finer cell while it keeps fewer than this share of the budget
CLUSTER_FLOOR = 0.7
#: ... at most this many times
CLUSTER_TRIES = 3


def display_mesh(vertices: np.ndarray, faces: np.ndarray, max_faces: int = DISPLAY_FACES) -> tuple[np.ndarray, np.ndarray]:
    """A copy of the mesh with at most about ``max_faces`` faces, for drawing only.

    vertices: (n, 3) float64; faces: (m, 3) int. Open3D vertex clustering with a
    cell sized from the surface area brings big meshes close to the budget in
    milliseconds (a finer cell again while it keeps less than
    :data:`CLUSTER_FLOOR` of it); quadric decimation of that (small) result
    finishes the job. Returns ``(vertices (n', 3) float64, faces (m', 3) int64)``.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) <= max_faces:
        return v, f
    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.array(v, copy=True)), o3d.utility.Vector3iVector(np.array(f, dtype=np.int32))
    )
    cell = np.sqrt(2.0 * float(face_areas(v, f).sum()) / max_faces) * 0.7
    simple = mesh
    for _ in range(CLUSTER_TRIES if cell > 0 else 0):
        simple = mesh.simplify_vertex_clustering(cell)
        kept = len(simple.triangles)
        if kept >= CLUSTER_FLOOR * max_faces:
            break
        cell *= 0.9 * np.sqrt(max(kept, 1) / max_faces)
    if len(simple.triangles) > 1.3 * max_faces or len(simple.triangles) < 0.2 * max_faces:
        simple = (simple if len(simple.triangles) > max_faces else mesh).simplify_quadric_decimation(max_faces)
    simple.remove_degenerate_triangles()
    simple.remove_unreferenced_vertices()
    return np.asarray(simple.vertices, dtype=np.float64), np.asarray(simple.triangles, dtype=np.int64)


def unique_edges(faces: np.ndarray) -> np.ndarray:
    """(e, 2) int64 undirected edges of a triangle mesh, each once, sorted."""
    f = np.asarray(faces, dtype=np.int64)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


class DepthMap:
    """Largest view-space depth of a mesh per screen cell (towards the viewer = larger).

    Built by splatting points spread over every face (more points on faces that
    cover more cells), then dilated by one cell to close pinholes.
    """

    def __init__(self, xy: np.ndarray, depth: np.ndarray, faces: np.ndarray, lo: np.ndarray, cell: float) -> None:
        self.lo = lo
        self.cell = cell
        shape = np.maximum(np.ceil((xy.max(axis=0) - lo) / cell).astype(int) + 2, 1)
        grid = np.full(tuple(shape), -np.inf)
        a, b, c = xy[faces[:, 0]], xy[faces[:, 1]], xy[faces[:, 2]]
        ab, ac = b - a, c - a
        area_cells = 0.5 * np.abs(ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]) / cell**2
        per_face = np.clip(np.ceil(area_cells * 1.5).astype(np.int64), 1, 400)
        face_of = np.repeat(np.arange(len(faces)), per_face)
        rng = np.random.default_rng(0)
        r1 = np.sqrt(rng.random(len(face_of)))
        r2 = rng.random(len(face_of))
        w = np.stack([1.0 - r1, r1 * (1.0 - r2), r1 * r2], axis=1)
        tri = faces[face_of]
        pts = np.einsum("ki,kij->kj", w, xy[tri])
        dep = np.einsum("ki,ki->k", w, depth[tri])
        pts = np.concatenate([pts, xy])
        dep = np.concatenate([dep, depth])
        ij = np.clip(((pts - lo) / cell).astype(np.int64), 0, np.array(shape) - 1)
        cell_id = ij[:, 0] * shape[1] + ij[:, 1]
        order = np.lexsort((dep, cell_id))
        last = np.append(cell_id[order][1:] != cell_id[order][:-1], True)
        grid.reshape(-1)[cell_id[order][last]] = dep[order][last]
        from scipy.ndimage import maximum_filter

        self.grid = maximum_filter(grid, size=3, mode="constant", cval=-np.inf)

    def hidden(self, xy: np.ndarray, depth: np.ndarray, tolerance: float) -> np.ndarray:
        """(k,) bool: the points lie behind the mesh by more than ``tolerance``."""
        ij = ((xy - self.lo) / self.cell).astype(np.int64)
        inside = np.all((ij >= 0) & (ij < np.array(self.grid.shape)), axis=1)
        out = np.zeros(len(xy), dtype=bool)
        ij_in = ij[inside]
        out[inside] = depth[inside] < self.grid[ij_in[:, 0], ij_in[:, 1]] - tolerance
        return out


# --------------------------------------------------------------------------- drawing primitives
def _new_figure(width_in: float, height_in: float, dpi: int) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _png(fig: Any) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=fig.dpi, metadata={"Software": None})
    return buffer.getvalue()


def _shade(normals_view: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """(m, 3) view-space normals -> (m, 3) Lambert-shaded colours (light over the viewer's shoulder)."""
    light = np.array([-0.35, 0.45, 0.82])
    light /= np.linalg.norm(light)
    intensity = 0.28 + 0.72 * np.clip(normals_view @ light, 0.0, 1.0)
    return np.clip(rgb[None, :] * intensity[:, None] + 0.08, 0.0, 1.0)


def _draw_mesh(ax: Any, xy: np.ndarray, depth: np.ndarray, faces: np.ndarray, normals_view: np.ndarray,
               rgb: np.ndarray, alpha: float = 1.0) -> None:
    """Front faces of a closed mesh, painter-sorted, Lambert-shaded."""
    from matplotlib.collections import PolyCollection

    front = normals_view[:, 2] > 0.0
    f = faces[front]
    order = np.argsort(depth[f].mean(axis=1), kind="stable")
    f = f[order]
    colors = np.concatenate([_shade(normals_view[front][order], rgb), np.full((len(f), 1), alpha)], axis=1)
    polys = xy[f]
    edge = colors.copy() if alpha >= 1.0 else "none"
    ax.add_collection(PolyCollection(polys, facecolors=colors, edgecolors=edge, linewidths=0.25, antialiased=True))


def _draw_cage(ax: Any, xy: np.ndarray, depth: np.ndarray, faces: np.ndarray, normals_view: np.ndarray,
               depth_map: DepthMap | None, tolerance: float) -> None:
    """Translucent front faces plus a wireframe; edge segments hidden by the mesh drawn faint."""
    from matplotlib.collections import LineCollection, PolyCollection

    front = normals_view[:, 2] > 0.0
    fill = faces[front]
    if depth_map is not None and len(fill):
        centroid_hidden = depth_map.hidden(xy[fill].mean(axis=1), depth[fill].mean(axis=1), tolerance)
        fill = fill[~centroid_hidden]
    if len(fill):
        ax.add_collection(PolyCollection(xy[fill], facecolors=(*CAGE_RGB, 0.16), edgecolors="none"))
    edges = unique_edges(faces)
    n = len(xy)
    is_front = np.isin(edges[:, 0] * n + edges[:, 1], (lambda e: e[:, 0] * n + e[:, 1])(unique_edges(faces[front])))
    steps = 12
    t = (np.arange(steps) + 0.5) / steps
    t0, t1 = np.arange(steps) / steps, (np.arange(steps) + 1) / steps
    a, b = edges[:, 0], edges[:, 1]
    seg0 = xy[a][:, None, :] + (xy[b] - xy[a])[:, None, :] * t0[None, :, None]
    seg1 = xy[a][:, None, :] + (xy[b] - xy[a])[:, None, :] * t1[None, :, None]
    mid_xy = xy[a][:, None, :] + (xy[b] - xy[a])[:, None, :] * t[None, :, None]
    mid_d = depth[a][:, None] + (depth[b] - depth[a])[:, None] * t[None, :]
    segments = np.stack([seg0, seg1], axis=2).reshape(-1, 2, 2)
    if depth_map is not None:
        hidden = depth_map.hidden(mid_xy.reshape(-1, 2), mid_d.reshape(-1), tolerance)
    else:
        hidden = np.zeros(len(segments), dtype=bool)
    # 0 hidden by the mesh, 1 visible back-only edge, 2 visible front edge; straight runs of one class
    # along an edge merge into a single segment
    cls = np.where(hidden, 0, np.where(np.repeat(is_front, steps), 2, 1))
    flat_edge = np.repeat(np.arange(len(edges)), steps)
    start = np.ones(len(cls), dtype=bool)
    start[1:] = (cls[1:] != cls[:-1]) | (flat_edge[1:] != flat_edge[:-1])
    starts = np.flatnonzero(start)
    ends = np.append(starts[1:], len(cls)) - 1
    runs = np.stack([segments[starts, 0], segments[ends, 1]], axis=1)
    run_cls = cls[starts]
    thin = float(np.clip(np.sqrt(500.0 / max(len(edges), 1)), 0.3, 1.0))  # dense cages: thinner lines
    styles = (
        (0, (*CAGE_RGB * 0.8, 0.30), 0.5),
        (1, (*CAGE_RGB * 0.8, 0.55), 0.6),
        (2, (*CAGE_RGB * 0.75, 0.95), 1.0),
    )
    for value, color, width in styles:
        mask = run_cls == value
        if mask.any():
            ax.add_collection(LineCollection(runs[mask], colors=[color], linewidths=width * thin, capstyle="round"))


def _frame(ax: Any, xy_all: np.ndarray, title: str) -> None:
    lo, hi = xy_all.min(axis=0), xy_all.max(axis=0)
    pad = 0.04 * float(np.max(hi - lo) or 1.0)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=10)


def _project(points: np.ndarray, basis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) -> screen (n, 2), depth (n,) (towards the viewer = larger)."""
    p = np.asarray(points, dtype=np.float64) @ basis.T
    return p[:, :2], p[:, 2]


# --------------------------------------------------------------------------- public renders
def render_cage_views(
    mesh_vertices: np.ndarray,
    mesh_faces: np.ndarray,
    cage_vertices: np.ndarray | None = None,
    cage_faces: np.ndarray | None = None,
    views: Sequence[View] = VIEWS,
    panel_inches: float = 4.0,
    dpi: int = 100,
    title: str | None = None,
) -> bytes:
    """PNG of the mesh (shaded) with the cage overlaid, one panel per view.

    mesh_vertices: (n, 3); mesh_faces: (m, 3); cage_vertices: (c, 3) | None;
    cage_faces: (f, 3) | None — all in the same coordinates.
    """
    fig = _new_figure(panel_inches * len(views), panel_inches + (0.35 if title else 0.0), dpi)
    _cage_row(fig, 0, 1, mesh_vertices, mesh_faces, cage_vertices, cage_faces, views)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.86 if title else 0.92, wspace=0.04)
    return _png(fig)


def _cage_row(fig: Any, row: int, rows: int, mesh_vertices: np.ndarray, mesh_faces: np.ndarray,
              cage_vertices: np.ndarray | None, cage_faces: np.ndarray | None, views: Sequence[View],
              label: str = "") -> None:
    """Row ``row`` of ``rows`` in ``fig``: one panel per view of the mesh with its cage (None: none)."""
    mv, mf = display_mesh(mesh_vertices, mesh_faces)
    has_cage = cage_vertices is not None and cage_faces is not None and len(cage_faces) > 0
    if has_cage:
        cv, cf = display_mesh(cage_vertices, cage_faces, max_faces=4 * DISPLAY_FACES)
        cage_normals = face_normals(cv, cf, zero_degenerate=True)[0]
    diag = float(np.linalg.norm(mv.max(axis=0) - mv.min(axis=0)))
    mesh_normals = face_normals(mv, mf, zero_degenerate=True)[0]
    for i, view in enumerate(views):
        ax = fig.add_subplot(rows, len(views), row * len(views) + i + 1)
        basis = view.basis()
        mxy, md = _project(mv, basis)
        _draw_mesh(ax, mxy, md, mf, mesh_normals @ basis.T, MESH_RGB)
        extent = [mxy]
        if has_cage:
            cxy, cd = _project(cv, basis)
            span = float(np.max(mxy.max(axis=0) - mxy.min(axis=0)) or 1.0)
            dmap = DepthMap(mxy, md, mf, mxy.min(axis=0), span / DEPTH_CELLS)
            _draw_cage(ax, cxy, cd, cf, cage_normals @ basis.T, dmap, tolerance=0.004 * diag)
            extent.append(cxy)
        _frame(ax, np.concatenate(extent), f"{label}{view.name}")


def render_before_after(
    rest_vertices: np.ndarray,
    deformed_vertices: np.ndarray,
    mesh_faces: np.ndarray,
    rest_cage_vertices: np.ndarray,
    deformed_cage_vertices: np.ndarray,
    cage_faces: np.ndarray,
    views: Sequence[View] = VIEWS,
    panel_inches: float = 3.6,
    dpi: int = 100,
    title: str | None = None,
) -> bytes:
    """PNG of a cage deformation: the rest mesh (n, 3) in its cage (c, 3) above, the deformed
    mesh (n, 3) in the deformed cage (c, 3) below, one panel per view; faces (m, 3) / (f, 3)."""
    fig = _new_figure(panel_inches * len(views), 2 * panel_inches + (0.35 if title else 0.0), dpi)
    _cage_row(fig, 0, 2, rest_vertices, mesh_faces, rest_cage_vertices, cage_faces, views, "before: ")
    _cage_row(fig, 1, 2, deformed_vertices, mesh_faces, deformed_cage_vertices, cage_faces, views, "after: ")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.92 if title else 0.96, wspace=0.04, hspace=0.08)
    return _png(fig)


def render_thumbnail(
    mesh_vertices: np.ndarray,
    mesh_faces: np.ndarray,
    cage_vertices: np.ndarray | None = None,
    cage_faces: np.ndarray | None = None,
    view: View | None = None,
    inches: float = 2.4,
    dpi: int = 90,
) -> bytes:
    """A small single-view PNG of the mesh with its cage (for benchmark tables)."""
    oblique = view or View("", (-0.55, -0.35, -0.76), (0.0, 1.0, 0.0))
    return render_cage_views(mesh_vertices, mesh_faces, cage_vertices, cage_faces, views=(oblique,),
                             panel_inches=inches, dpi=dpi)


def render_skeleton_views(
    mesh_vertices: np.ndarray,
    mesh_faces: np.ndarray,
    skeleton: Any = None,
    joints: Any = None,
    sections: Sequence[Any] = (),
    views: Sequence[View] = VIEWS,
    panel_inches: float = 4.0,
    dpi: int = 100,
    unringed: Sequence[int] = (),
) -> bytes:
    """PNG of the curve skeleton (edges, branch and leaf nodes), joint spheres and
    section quads over a faint silhouette of the mesh, one panel per view.
    The sections listed in ``unringed`` (indices) are drawn dashed in
    :data:`UNRINGED_COLOR`: the cage has no ring of vertices around them.

    skeleton: :class:`~o3dcage.records.Skeleton` | None (nodes (q, 3), edges (e, 2));
    joints: :class:`~o3dcage.records.Joints` | None (centers (j, 3), radii (j,));
    sections: :class:`~o3dcage.records.Section` records (quad (4, 3), kind).
    All in the mesh's coordinates.
    """
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    mv, mf = display_mesh(mesh_vertices, mesh_faces)
    normals = face_normals(mv, mf, zero_degenerate=True)[0]
    fig = _new_figure(panel_inches * len(views), panel_inches + 0.45, dpi)
    for i, view in enumerate(views):
        ax = fig.add_subplot(1, len(views), i + 1)
        basis = view.basis()
        mxy, md = _project(mv, basis)
        _draw_mesh(ax, mxy, md, mf, normals @ basis.T, np.array([0.80, 0.82, 0.86]), alpha=0.35)
        extent = [mxy]
        if skeleton is not None and len(skeleton.nodes):
            sxy, _ = _project(skeleton.nodes, basis)
            if len(skeleton.edges):
                ax.add_collection(LineCollection(sxy[np.asarray(skeleton.edges)], colors="#1f3b73", linewidths=1.4))
            ax.scatter(sxy[:, 0], sxy[:, 1], s=3, color="#1f3b73", zorder=3)
            for nodes, color, size in ((skeleton.branch_nodes, "#d62728", 22), (skeleton.leaf_nodes, "#2ca02c", 16)):
                if len(nodes):
                    ax.scatter(sxy[nodes, 0], sxy[nodes, 1], s=size, color=color, zorder=4, edgecolors="white",
                               linewidths=0.5)
            extent.append(sxy)
        if joints is not None and len(joints.centers):
            jxy, _ = _project(joints.centers, basis)
            for (x, y), r in zip(jxy, np.asarray(joints.radii)):
                ax.add_patch(Circle((x, y), float(r), facecolor=(0.58, 0.40, 0.74, 0.25), edgecolor="#9467bd",
                                    linewidth=1.0, zorder=5))
            ax.scatter(jxy[:, 0], jxy[:, 1], s=10, marker="x", color="#5b2a86", zorder=6)
        if sections:
            quads = np.stack([_project(np.asarray(s.quad), basis)[0] for s in sections])
            colors = [SECTION_COLORS.get(getattr(s.kind, "value", str(s.kind)), "#7f7f7f") for s in sections]
            dashed = set(int(i) for i in unringed)
            for k in dashed:
                colors[k] = UNRINGED_COLOR
            styles = ["--" if k in dashed else "-" for k in range(len(sections))]
            ax.add_collection(PolyCollection(quads, facecolors="none", edgecolors=colors, linestyles=styles,
                                             linewidths=1.2, zorder=7))
            extent.append(quads.reshape(-1, 2))
        _frame(ax, np.concatenate(extent), view.name)
    handles = [Line2D([], [], color="#1f3b73", lw=1.4, label="skeleton"),
               Line2D([], [], marker="o", ls="", color="#d62728", label="branch node"),
               Line2D([], [], marker="o", ls="", color="#2ca02c", label="leaf node")]
    if joints is not None and len(joints.centers):
        handles.append(Line2D([], [], marker="o", ls="", mfc=(0.58, 0.40, 0.74, 0.3), mec="#9467bd",
                              label=f"joint ({joints.source})"))
    kinds = sorted({getattr(s.kind, "value", str(s.kind)) for s in sections})
    handles += [Line2D([], [], color=SECTION_COLORS.get(k, "#7f7f7f"), lw=1.2, label=f"section: {k}") for k in kinds]
    if len(unringed):
        handles.append(Line2D([], [], color=UNRINGED_COLOR, lw=1.2, ls="--", label="section not ringed by the cage"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.1, top=0.93, wspace=0.04)
    return _png(fig)


def render_timings(timings: Mapping[str, float], width_in: float = 6.0, dpi: int = 100) -> bytes:
    """Horizontal bar chart of per-stage seconds (``total`` shown in the title, not as a bar)."""
    stages = [(k, float(v)) for k, v in timings.items() if k != "total"]
    total = float(timings.get("total", sum(v for _, v in stages)))
    fig = _new_figure(width_in, 0.6 + 0.32 * max(len(stages), 1), dpi)
    ax = fig.add_subplot(1, 1, 1)
    names = [k for k, _ in stages]
    values = np.array([v for _, v in stages])
    y = np.arange(len(stages))[::-1]
    ax.barh(y, values, color="#4c72b0", height=0.6)
    ax.set_yticks(y, names, fontsize=9)
    ax.set_xlabel("seconds", fontsize=9)
    ax.set_title(f"per-stage time (total {total:.2f} s)", fontsize=10)
    vmax = float(values.max()) if len(values) else 1.0
    for yi, v in zip(y, values):
        ax.text(v + 0.01 * vmax, yi, f"{v:.3f}", va="center", fontsize=8)
    ax.set_xlim(0, vmax * 1.18 if vmax > 0 else 1.0)
    ax.tick_params(axis="x", labelsize=8)
    fig.tight_layout()
    return _png(fig)


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(k,) bool: points not dominated when both ``x`` (faces) and ``y`` (c/v) are minimised.

    A point is dominated when another is <= in both and < in at least one.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    le = (x[None, :] <= x[:, None]) & (y[None, :] <= y[:, None])
    lt = (x[None, :] < x[:, None]) | (y[None, :] < y[:, None])
    return ~np.any(le & lt, axis=1)


def render_scatter(
    groups: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    xlabel: str = "cage faces f",
    ylabel: str = "c/v (cage volume / mesh volume)",
    title: str = "",
    pareto: bool = False,
    labels: Mapping[str, Sequence[str]] | None = None,
    width_in: float = 6.4,
    dpi: int = 100,
) -> bytes:
    """Scatter plot, one colour per group: ``groups[name] = (x values, y values)``.

    pareto: also draw each group's Pareto front (both axes minimised) as a line;
    labels: optional text per point, per group.
    """
    fig = _new_figure(width_in, 0.72 * width_in, dpi)
    ax = fig.add_subplot(1, 1, 1)
    for index, (name, (xs, ys)) in enumerate(groups.items()):
        x = np.asarray(xs, dtype=np.float64)
        y = np.asarray(ys, dtype=np.float64)
        ok = np.isfinite(x) & np.isfinite(y)
        x, y = x[ok], y[ok]
        color = f"C{index % 10}"
        ax.scatter(x, y, s=26, color=color, label=name, alpha=0.85, edgecolors="white", linewidths=0.5)
        if pareto and len(x):
            front = pareto_front(x, y)
            order = np.argsort(x[front])
            ax.plot(x[front][order], y[front][order], color=color, lw=1.2, ls="--", drawstyle="steps-post")
            ax.scatter(x[front], y[front], s=60, facecolors="none", edgecolors=color, linewidths=1.2)
        if labels and name in labels:
            texts = np.asarray(list(labels[name]), dtype=object)[ok]
            for xi, yi, text in zip(x, y, texts):
                ax.annotate(str(text), (xi, yi), fontsize=6, xytext=(3, 3), textcoords="offset points")
    every_x = np.concatenate([np.asarray(xs, dtype=np.float64) for xs, _ in groups.values()] or [np.ones(1)])
    every_y = np.concatenate([np.asarray(ys, dtype=np.float64) for _, ys in groups.values()] or [np.ones(1)])
    from matplotlib.ticker import FuncFormatter

    plain = FuncFormatter(lambda value, _: f"{value:g}")
    minor = FuncFormatter(lambda value, _: f"{value:g}" if f"{value:.1e}"[0] in "25" else "")
    for values, axis, set_scale in ((every_x, ax.xaxis, ax.set_xscale), (every_y, ax.yaxis, ax.set_yscale)):
        positive = values[np.isfinite(values) & (values > 0)]
        if len(positive) == len(values[np.isfinite(values)]) and len(positive) and positive.max() > 20 * positive.min():
            set_scale("log")  # spans more than a decade and a bit: log axis, plain numbers
            axis.set_major_formatter(plain)
            axis.set_minor_formatter(minor)
    ax.set_xlabel(xlabel, fontsize=9)
    ax.set_ylabel(ylabel, fontsize=9)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelsize=8)
    if groups:
        ax.legend(fontsize=8, frameon=False)
    fig.tight_layout()
    return _png(fig)
