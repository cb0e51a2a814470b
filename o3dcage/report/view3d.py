"""The interactive 3D view of ``report.html``: a plotly figure of one run, embedded offline.

It shows the mesh, the cage (a translucent shell and its edges), the curve
skeleton, the joints (spheres of their radius, labelled with their source) and
the sections, coloured by whether the final cage rings them. Each layer is a
legend entry that toggles it. plotly.js is written into the page inline, so the
page needs no network; the only JavaScript is what plotly writes.

Building and writing are two steps so that a later stage can add poses:
:func:`build_view3d` returns a :class:`View3d` holding the figure, the mesh as
displayed and the indices of the traces that move when the shape deforms
(:class:`MovingTraces`); :func:`view3d_html` turns a view into HTML. Bend
sliders are plotly frames that restyle exactly those traces with deformed
vertex positions of :attr:`View3d.mesh` (whose vertices may be a simplified
copy of the input's) and of the cage.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from o3dcage.records import CageResult, Joints, Section, Skeleton
from o3dcage.report.polylines import edge_strips, polyline_xyz, strips_xyz
from o3dcage.report.render import UNRINGED_COLOR, display_mesh, unique_edges

#: faces of the mesh drawn at most; a larger mesh is shown simplified (the page says so)
VIEW3D_FACES = 40_000
#: height of the plot in CSS pixels
VIEW3D_HEIGHT = 640
#: CSS pixels above the scene (the plot's title)
VIEW3D_TOP_MARGIN = 36
#: the element id of the plot, for links and the browser test
VIEW3D_DIV_ID = "view3d"

MESH_COLOR = "#9eadc2"
#: the mesh is see-through so the skeleton, joints and sections inside it show
MESH_OPACITY = 0.5
CAGE_COLOR = "#e6731a"
CAGE_OPACITY = 0.15
SKELETON_COLOR = "#1f3b73"
BRANCH_NODE_COLOR = "#d62728"
LEAF_NODE_COLOR = "#2ca02c"
JOINT_COLOR = "#9467bd"
#: a section the final cage has a ring of vertices around (the ring test of o3dcage.verify.rings)
RINGED_COLOR = "#1a9850"
#: sections when the ring test did not run
SECTION_COLOR = "#7f7f7f"

#: readable names of :attr:`o3dcage.records.Joints.source`
JOINT_SOURCES = {"pointnet2": "learned (PointNet++)", "radius": "radius", "manual": "manual"}


@dataclass(frozen=True, eq=False, slots=True)
class DisplayedMesh:
    """The mesh as the view draws it.

    vertices: (n, 3) float64 in input coordinates; faces: (m, 3) int64;
    input_faces: the face count of the mesh it was made from (``m`` when not simplified).
    """

    vertices: np.ndarray
    faces: np.ndarray
    input_faces: int

    @property
    def simplified(self) -> bool:
        return len(self.faces) < self.input_faces


@dataclass(frozen=True, eq=False, slots=True)
class MovingTraces:
    """Indices into ``figure.data`` of the traces a deformation moves (-1 when absent)."""

    mesh: int
    cage_shell: int
    cage_edges: int


@dataclass(frozen=True, eq=False, slots=True)
class View3d:
    """A built 3D view: the plotly figure, the displayed mesh and the traces that move.

    frames: plotly frames as plain dicts (their arrays already plotly.js typed-array specs), written
    into the page beside the figure without plotly.py's validation (see :mod:`o3dcage.report.bend_frames`).
    """

    figure: Any
    mesh: DisplayedMesh
    moving: MovingTraces
    frames: tuple[dict[str, Any], ...] = ()


def displayed_mesh(vertices: np.ndarray, faces: np.ndarray, max_faces: int = VIEW3D_FACES) -> DisplayedMesh:
    """The mesh simplified to about ``max_faces`` faces when it has more (vertices (n, 3), faces (m, 3))."""
    shown_v, shown_f = display_mesh(vertices, faces, max_faces=max_faces)
    return DisplayedMesh(vertices=shown_v, faces=shown_f, input_faces=len(faces))


def unit_sphere(resolution: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """A coarse unit sphere (Open3D's UV sphere): (v, 3) float64 vertices, (f, 3) int64 faces."""
    import open3d as o3d

    sphere = o3d.geometry.TriangleMesh.create_sphere(radius=1.0, resolution=resolution)
    return np.asarray(sphere.vertices, dtype=np.float64), np.asarray(sphere.triangles, dtype=np.int64)


def _xyz(points: np.ndarray) -> dict[str, np.ndarray]:
    """plotly's x/y/z arguments from (p, 3) points, as float32 (half the bytes in the page)."""
    p = np.asarray(points, dtype=np.float32)
    return {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}


def _ijk(faces: np.ndarray) -> dict[str, np.ndarray]:
    f = np.asarray(faces, dtype=np.int32)
    return {"i": f[:, 0], "j": f[:, 1], "k": f[:, 2]}


def mesh_trace(mesh: DisplayedMesh) -> Any:
    import plotly.graph_objects as go

    label = f"mesh ({len(mesh.faces)} faces" + (f", simplified from {mesh.input_faces})" if mesh.simplified else ")")
    return go.Mesh3d(**_xyz(mesh.vertices), **_ijk(mesh.faces), name=label, color=MESH_COLOR, opacity=MESH_OPACITY,
                     flatshading=False, hoverinfo="skip", showlegend=True, legendgroup="mesh",
                     lighting={"ambient": 0.45, "diffuse": 0.75, "specular": 0.12, "roughness": 0.7},
                     lightposition={"x": 3e4, "y": 6e4, "z": 9e4})


def cage_edge_strips(faces: np.ndarray) -> np.ndarray:
    """(q,) int64 the cage's edges (faces (f, 3)) as strips: see :func:`o3dcage.report.polylines.edge_strips`."""
    return edge_strips(unique_edges(faces))


def cage_traces(vertices: np.ndarray, faces: np.ndarray) -> tuple[Any, Any]:
    """The cage's translucent shell and its edges (vertices (c, 3), faces (f, 3)); the edges are
    :func:`cage_edge_strips` (pose frames redraw them with the same strips)."""
    import plotly.graph_objects as go

    shell = go.Mesh3d(**_xyz(vertices), **_ijk(faces), name=f"cage shell ({len(faces)} faces)", color=CAGE_COLOR,
                      opacity=CAGE_OPACITY, flatshading=True, hoverinfo="skip", showlegend=True, legendgroup="cage shell")
    edges = go.Scatter3d(**_xyz(strips_xyz(vertices, cage_edge_strips(faces))), mode="lines", name="cage edges",
                         line={"color": CAGE_COLOR, "width": 3}, hoverinfo="skip", legendgroup="cage edges",
                         connectgaps=False)
    return shell, edges


def skeleton_traces(skeleton: Skeleton) -> list[Any]:
    """Skeleton edges with its branch and leaf nodes, one legend entry."""
    import plotly.graph_objects as go

    traces = [go.Scatter3d(**_xyz(polyline_xyz(skeleton.nodes, skeleton.edges)), mode="lines",
                           name=f"skeleton ({len(skeleton.nodes)} nodes)", line={"color": SKELETON_COLOR, "width": 5},
                           hoverinfo="skip", legendgroup="skeleton", connectgaps=False)]
    for nodes, color, kind in ((skeleton.branch_nodes, BRANCH_NODE_COLOR, "branch"),
                               (skeleton.leaf_nodes, LEAF_NODE_COLOR, "leaf")):
        if len(nodes):
            traces.append(go.Scatter3d(**_xyz(skeleton.nodes[nodes]), mode="markers", name=f"{kind} nodes",
                                       marker={"color": color, "size": 4}, legendgroup="skeleton", showlegend=False,
                                       text=[f"{kind} node {int(n)}" for n in nodes], hoverinfo="text"))
    return traces


def joint_label(source: str) -> str:
    """``pointnet2+manual`` -> ``learned (PointNet++) + manual``."""
    return " + ".join(JOINT_SOURCES.get(part, part) for part in source.split("+"))


def joint_traces(joints: Joints) -> list[Any]:
    """Each joint as a translucent sphere of its radius, and its centre with a hover label."""
    import plotly.graph_objects as go

    unit_v, unit_f = unit_sphere()
    count = len(joints.centers)
    spheres_v = (joints.centers[:, None, :] + joints.radii[:, None, None] * unit_v[None]).reshape(-1, 3)
    spheres_f = (unit_f[None] + len(unit_v) * np.arange(count)[:, None, None]).reshape(-1, 3)
    source = joint_label(joints.source)
    return [
        go.Mesh3d(**_xyz(spheres_v), **_ijk(spheres_f), name=f"joints: {source} ({count})", color=JOINT_COLOR,
                  opacity=0.35, hoverinfo="skip", showlegend=True, legendgroup="joints"),
        go.Scatter3d(**_xyz(joints.centers), mode="markers", name="joint centres", legendgroup="joints",
                     showlegend=False, marker={"color": JOINT_COLOR, "size": 3, "symbol": "x"}, hoverinfo="text",
                     text=[f"joint {k} ({source}), radius {r:.4g}" for k, r in enumerate(joints.radii)]),
    ]


def section_traces(sections: Sequence[Section], unringed: Sequence[int] | None) -> list[Any]:
    """Section quads: one trace of the ringed and one of the unringed, or one when not measured.

    unringed: the indices into ``sections`` the final cage does not ring; None when the ring test did not run.
    """
    import plotly.graph_objects as go

    quads = np.stack([np.asarray(s.quad) for s in sections])
    if unringed is None:
        groups = [(np.arange(len(sections)), f"sections ({len(sections)}, ring test not run)", SECTION_COLOR)]
    else:
        missing = np.zeros(len(sections), dtype=bool)
        missing[np.asarray(list(unringed), dtype=np.int64)] = True
        groups = [(np.flatnonzero(~missing), f"sections ringed by the cage ({int((~missing).sum())})",
                   RINGED_COLOR),
                  (np.flatnonzero(missing), f"sections not ringed by the cage ({int(missing.sum())})",
                   UNRINGED_COLOR)]
    traces = []
    for indices, name, color in groups:
        if not len(indices):
            continue
        corners = quads[indices].reshape(-1, 3)
        paths = np.arange(len(corners)).reshape(-1, 4)
        labels = [f"section {int(k)}: {sections[k].kind.value} at node {sections[k].node}" for k in indices]
        traces.append(go.Scatter3d(**_xyz(polyline_xyz(corners, paths, closed=True)), mode="lines", name=name,
                                   line={"color": color, "width": 6}, legendgroup=name,
                                   connectgaps=False, hoverinfo="text", text=[t for t in labels for _ in range(6)]))
    return traces


def scene_layout(title: str) -> dict[str, Any]:
    """Layout of the view: y up, seen from the front and a little from the side and above (like the PNGs),
    from far enough that a tall figure's head and feet stay in the picture."""
    hidden = {"visible": False}
    return {
        "template": "none",
        "title": {"text": title, "x": 0.01, "font": {"size": 14}},
        "height": VIEW3D_HEIGHT,
        "margin": {"l": 0, "r": 0, "t": VIEW3D_TOP_MARGIN, "b": 0},
        "paper_bgcolor": "white",
        "legend": {"x": 0.0, "y": 0.98, "bgcolor": "rgba(255,255,255,0.8)", "itemclick": "toggle",
                   "itemdoubleclick": "toggleothers", "groupclick": "togglegroup"},
        "scene": {"xaxis": hidden, "yaxis": hidden, "zaxis": hidden, "aspectmode": "data",
                  "camera": {"up": {"x": 0, "y": 1, "z": 0}, "eye": {"x": 0.95, "y": 0.55, "z": 2.05},
                             "projection": {"type": "perspective"}},
                  "dragmode": "orbit"},
        "uirevision": "view3d",
    }


def build_view3d(result: CageResult, max_faces: int = VIEW3D_FACES) -> View3d:
    """The 3D view of a run: mesh, cage, and the skeleton, joints and sections when the method made them."""
    import plotly.graph_objects as go

    mesh = displayed_mesh(result.shape.input_vertices(), result.shape.faces, max_faces)
    traces: list[Any] = [mesh_trace(mesh), *cage_traces(result.cage.vertices, result.cage.faces)]
    moving = MovingTraces(mesh=0, cage_shell=1, cage_edges=2)
    if result.skeleton is not None and len(result.skeleton.nodes):
        traces += skeleton_traces(result.skeleton)
    if result.joints is not None and len(result.joints.centers):
        traces += joint_traces(result.joints)
    if len(result.sections):
        ring_stats = result.stats.get("sections", {})
        unringed = ring_stats.get("unringed", ()) if "ringed" in ring_stats else None
        traces += section_traces(result.sections, unringed)
    figure = go.Figure(data=traces, layout=scene_layout(f"{result.shape.name}: {result.method} cage"))
    return View3d(figure=figure, mesh=mesh, moving=moving)


def view3d_html(view: View3d) -> str:
    """The view as an HTML fragment: a ``<div id="view3d">`` and plotly's scripts, plotly.js inline.

    The frames (if any) wait for a slider: nothing plays when the page opens."""
    import plotly.io as pio

    config = {"displaylogo": False, "responsive": True, "scrollZoom": True,
              "toImageButtonOptions": {"format": "png", "filename": "o3dcage_view3d"}}
    height = view.figure.layout.height or VIEW3D_HEIGHT
    figure = view.figure.to_dict()
    if view.frames:
        figure["frames"] = list(view.frames)
    return pio.to_html(figure, config=config, include_plotlyjs=True, include_mathjax=False, full_html=False,
                       default_width="100%", default_height=f"{height}px", div_id=VIEW3D_DIV_ID,
                       validate=False, auto_play=False)


def view3d_note(view: View3d) -> str:
    """One sentence for the page: how to use the view, and whether the mesh is shown simplified."""
    mesh = view.mesh
    simplified = (f" The mesh is shown simplified to {len(mesh.faces)} of its {mesh.input_faces} faces to keep the "
                  "page small; the cage, skeleton, joints and sections are drawn exactly."
                  if mesh.simplified else "")
    return ("Drag to turn, scroll to zoom, click a legend entry to hide or show that layer (double-click to show it "
            f"alone).{simplified}")
