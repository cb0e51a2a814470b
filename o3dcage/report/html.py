"""``report.html``: one self-contained page per run (PNG renders embedded as base64).

It shows an interactive 3D view (plotly, its JavaScript inline: see
:mod:`o3dcage.report.view3d`), the mesh with its cage from three views, the
skeleton with joints and sections when the method produced them, the
verification facts and a per-stage timing chart. :func:`report_html` is pure
(report dict + result -> HTML text); :func:`write_report_html` writes it atomically.
"""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from o3dcage.mesh.io import write_text
from o3dcage.records import Cage, CageResult, Shape, Verification

if TYPE_CHECKING:  # the bend sliders load o3dcage.deform (numba) only when a page has them
    from o3dcage.report.bend_poses import BendOptions

#: the verification facts shown first, with their labels
FACTS: tuple[tuple[str, str], ...] = (
    ("watertight", "watertight (closed 2-manifold)"),
    ("enclosing", "encloses the mesh (a soup: its closed proxy)"),
    ("enclosing_input", "encloses the input (every vertex inside, no triangle crossing)"),
    ("self_intersecting", "self-intersecting"),
    ("volume_ratio", "c/v (cage volume / mesh volume)"),
    ("faces", "cage faces f"),
    ("vertices", "cage vertices"),
    ("outside_volume", "mesh volume outside the cage"),
    ("max_outside_distance", "max distance of a mesh vertex outside"),
    ("min_gap", "min gap mesh-cage"),
    ("cage_volume", "cage volume c"),
    ("mesh_volume", "mesh volume v"),
)

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:24px auto;max-width:1240px;
color:#222;padding:0 12px}
h1{font-size:1.5em;margin-bottom:4px} h2{font-size:1.15em;margin-top:28px;border-bottom:1px solid #ddd}
.status{display:inline-block;padding:2px 10px;border-radius:10px;color:#fff;font-weight:600}
.ok{background:#2e7d32}.failed{background:#c62828}.invalid_input{background:#6d4c41}
table{border-collapse:collapse;font-size:.92em}td,th{border:1px solid #ddd;padding:3px 9px;text-align:left}
td.num{text-align:right;font-variant-numeric:tabular-nums}.good{color:#2e7d32;font-weight:600}
.bad{color:#c62828;font-weight:600}.error{background:#fdecea;border:1px solid #f5c2c0;padding:8px 12px}
img{max-width:100%;height:auto}.note{color:#666;font-style:italic}pre{background:#f6f8fa;padding:8px;
overflow:auto;font-size:.8em}
"""


def png_data_uri(png: bytes) -> str:
    """PNG bytes -> ``data:image/png;base64,...``."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def img_tag(png: bytes, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="{png_data_uri(png)}">'


def verification_result(
    shape: Shape,
    cage_vertices: np.ndarray,
    cage_faces: np.ndarray,
    verification: Verification,
    timings: dict[str, float] | None = None,
    method: str = "external",
) -> CageResult:
    """A CageResult for a cage made elsewhere (``o3dcage-verify``), so it renders like a run.

    cage_vertices: (c, 3) float64 in the mesh's own coordinates; cage_faces: (f, 3) int.
    """
    return CageResult(
        cage=Cage.unlabelled(cage_vertices, cage_faces),
        verification=verification,
        shape=shape,
        method=method,
        timings=dict(timings or {}),
    )


#: facts whose good value is False (shown green when False)
_GOOD_WHEN_FALSE = frozenset({"self_intersecting"})


def _fmt(value: Any, key: str = "") -> str:
    if isinstance(value, bool):
        good = (not value) if key in _GOOD_WHEN_FALSE else value
        return f'<span class="{"good" if good else "bad"}">{"yes" if value else "no"}</span>'
    if isinstance(value, float):
        return f"{value:.6g}"
    if value is None:
        return "&ndash;"
    return html.escape(str(value))


def _facts_table(verification: dict[str, Any]) -> str:
    rows = []
    for key, label in FACTS:
        if key in verification:
            value = verification[key]
            cls = ' class="num"' if isinstance(value, (int, float)) and not isinstance(value, bool) else ""
            rows.append(f"<tr><th>{html.escape(label)}</th><td{cls} data-fact=\"{key}\">{_fmt(value, key)}</td></tr>")
    for key, value in sorted((verification.get("details") or {}).items()):
        rows.append(f"<tr><th>{html.escape(key)}</th><td data-fact=\"{html.escape(key)}\">{_fmt(value)}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def _summary_list(report: dict[str, Any]) -> str:
    inp = report.get("input") or {}
    cage = report.get("cage") or {}
    items = [f"<li>input: <code>{_fmt(inp.get('path'))}</code></li>"]
    if "vertices" in inp:
        items.append(f"<li>mesh: {inp['vertices']} vertices, {inp['faces']} faces; volume {_fmt(inp.get('volume'))}; "
                     f"bbox diagonal {_fmt(inp.get('bbox_diagonal'))}</li>")
        items.append(f"<li>repairs: {html.escape(', '.join(inp.get('repairs') or []) or 'none')}</li>")
    if cage:
        items.append(f"<li>cage: method <b>{_fmt(cage.get('method'))}</b>, {_fmt(cage.get('vertices'))} vertices, "
                     f"{_fmt(cage.get('faces'))} faces; file <code>{_fmt(cage.get('path'))}</code></li>")
    for key in ("skeleton", "joints", "sections", "coarse_cage", "inflation"):
        if isinstance(report.get(key), dict):
            text = ", ".join(f"{k}: {v}" for k, v in report[key].items() if not isinstance(v, (dict, list)))
            items.append(f"<li>{key}: {html.escape(text)}</li>")
    return "<ul>" + "".join(items) + "</ul>"


def _timings_table(timings: dict[str, float]) -> str:
    rows = "".join(f'<tr><td>{html.escape(k)}</td><td class="num">{v:.3f}</td></tr>' for k, v in timings.items())
    return f"<table><tr><th>stage</th><th>seconds</th></tr>{rows}</table>"


def _render_block(make: Callable[[], bytes], alt: str) -> str:
    """An <img> from ``make()``; a visible note naming the error when rendering fails."""
    try:
        return img_tag(make(), alt)
    except Exception as error:  # the facts above still stand; the page says what went wrong
        return f'<p class="error">render "{html.escape(alt)}" failed: {html.escape(type(error).__name__)}: ' \
               f"{html.escape(str(error))}</p>"


def _view3d_block(result: CageResult, bend: BendOptions | None) -> str:
    """The interactive 3D view with its notes (and bend sliders when ``bend`` is given); a visible
    note naming the error when it cannot be built (the static view stays when only the sliders fail)."""
    from o3dcage.report import view3d

    def failed(what: str, error: Exception) -> str:
        return f'<p class="error">{what} failed: {html.escape(type(error).__name__)}: {html.escape(str(error))}</p>'

    notes, view = [], None
    if bend is not None:
        try:
            from o3dcage.report.bend_frames import bend_note, build_bend_view

            bent = build_bend_view(result, bend)
            view = bent.view
            notes.append(f'<p class="note" id="bend-note">{html.escape(bend_note(bent))}</p>')
        except Exception as error:  # the view without sliders still stands
            notes.append(failed("bend sliders", error))
    try:
        view = view or view3d.build_view3d(result)
        return "\n".join([f'<p class="note">{html.escape(view3d.view3d_note(view))}</p>', *notes,
                          view3d.view3d_html(view)])
    except Exception as error:  # the PNG views below still stand
        return failed("3D view", error)


def _ring_note(sections: dict[str, Any]) -> str:
    """One line: how many sections the final and the coarse cage ring (empty when not measured)."""
    if "ringed" not in sections:
        return ""
    coarse = sections.get("coarse", {})
    coarse_part = f"; the coarse cage rings {coarse['ringed']} of {coarse['count']}" if coarse else ""
    return (f'<p class="note">The final cage rings {sections["ringed"]} of {sections["count"]} sections'
            f"{coarse_part}. Sections it does not ring are drawn dashed in magenta.</p>")


def report_html(report: dict[str, Any], result: CageResult | None = None, bend: BendOptions | None = None) -> str:
    """The report.html text: facts from ``report`` (report.json content), renders from ``result``;
    bend sliders in the 3D view when ``bend`` is given."""
    from o3dcage.report import render

    inp = report.get("input") or {}
    name = inp.get("name") or inp.get("path") or "o3dcage run"
    status = str(report.get("status", "failed"))
    parts = [
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">",
        f"<title>o3dcage report: {html.escape(str(name))}</title><style>{_CSS}</style></head><body>",
        f"<h1>o3dcage report: {html.escape(str(name))}</h1>",
        f'<p>status: <span class="status {html.escape(status)}" id="status">{html.escape(status)}</span></p>',
    ]
    if report.get("error"):
        parts.append(f'<p class="error" id="error"><b>{html.escape(str(report["error"].get("type", "error")))}:</b> '
                     f'{html.escape(str(report["error"].get("message", "")))}</p>')
    parts.append(_summary_list(report))
    if report.get("verification"):
        parts += ["<h2>Verification</h2>", _facts_table(report["verification"])]
    if result is not None:
        mesh_v, mesh_f = result.shape.input_vertices(), result.shape.faces
        parts += [
            "<h2>3D view</h2>",
            _view3d_block(result, bend),
            "<h2>Mesh and cage</h2>",
            '<p class="note">Orthographic views; the cage is orange (translucent front faces, wireframe; '
            "edges hidden behind the mesh drawn faint).</p>",
            _render_block(lambda: render.render_cage_views(mesh_v, mesh_f, result.cage.vertices, result.cage.faces),
                          "mesh with cage, three views"),
        ]
        if result.skeleton is not None or result.joints is not None or len(result.sections):
            unringed = result.stats.get("sections", {}).get("unringed", ())
            parts += [
                "<h2>Skeleton, joints and sections</h2>",
                _ring_note(result.stats.get("sections", {})),
                _render_block(lambda: render.render_skeleton_views(mesh_v, mesh_f, result.skeleton, result.joints,
                                                                   result.sections, unringed=unringed),
                              "skeleton with joints and sections, three views"),
            ]
        else:
            parts.append(f'<p class="note">No skeleton, joints or sections: method '
                         f'<b>{html.escape(result.method)}</b> does not build them.</p>')
    timings = report.get("timings") or (dict(result.timings) if result is not None else {})
    if timings:
        parts += ["<h2>Timing</h2>", _render_block(lambda: render.render_timings(timings), "per-stage timing chart"),
                  _timings_table(timings)]
    if report.get("config"):
        parts += ["<h2>Configuration</h2>", "<details><summary>config</summary><pre>",
                  html.escape(json.dumps(report["config"], indent=2, default=str)), "</pre></details>"]
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report_html(path: Path, report: dict[str, Any], result: CageResult | None,
                      bend: BendOptions | None = None) -> Path:
    """Write ``report.html`` (atomically) and return its path."""
    return write_text(Path(path), report_html(report, result, bend))
