"""Size and writing time of report.html, without bend sliders and with them.

Cases (the cage, skeleton and joints come from one pipeline run each):

* ``tpose``: the built-in T-pose character (``o3dcage`` without ``input``);
* ``oded_human_man``: ``../shared/meshes/oded_human_man.obj`` (left out when absent);
* ``tpose_97920``: the T-pose mesh split twice by midpoint subdivision (each face into 4, twice:
  97,920 faces on exactly the same surface), with the T-pose run's cage, skeleton and joints.

For each case the page is written with no bend sliders, with 6 and with 12
(``--sliders``), in the process that ran the pipeline, as ``o3dcage`` does: the
first write of each kind is timed (``first_s``; it pays for loading what the
page needs, e.g. numba's cached MVC kernel) and then ``--repeats`` more
(``best_s``). The 3D view (plotly figure and its HTML), the bend view (poses
and frames, with its HTML) and the three PNG renders the page had before the 3D
view are also timed alone. Every time sits beside the seconds of the
pure-Python loop of 1e7 squares run just before it (the machine may be shared).

    .venv/bin/python scripts/bench_report.py --out report_bench.json
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from o3dcage.records import CageResult, Shape  # noqa: E402

SHARED_MESH = ROOT.parent / "shared" / "meshes" / "oded_human_man.obj"
#: the issue's targets: page size of the 100k-face mesh, seconds the page adds without / with 6 sliders
TARGETS = {"size_mb": 15.0, "adds_s_plain": 1.0, "adds_s_6_sliders": 3.0}


def loop_seconds() -> float:
    """Seconds of the pure-Python loop of 1e7 squares, now."""
    start = time.perf_counter()
    s = 0
    for i in range(10**7):
        s += i * i
    return time.perf_counter() - start


def subdivided(result: CageResult, times: int) -> CageResult:
    """``result`` with its mesh split by midpoint subdivision ``times`` times (the same surface)."""
    import open3d as o3d

    shape = result.shape
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.array(shape.vertices)),
                                     o3d.utility.Vector3iVector(np.array(shape.faces, dtype=np.int32)))
    mesh = mesh.subdivide_midpoint(number_of_iterations=times)
    finer = Shape(vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.triangles),
                  normalization=shape.normalization, name=f"{shape.name}_{len(mesh.triangles)}")
    return dataclasses.replace(result, shape=finer)


def timed(fn: Callable[[], Any], repeats: int) -> dict[str, float]:
    """The first call's seconds, the best of ``repeats`` more, and the 1e7 loop just before."""
    loop = loop_seconds()
    start = time.perf_counter()
    fn()
    first = time.perf_counter() - start
    again = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        again.append(time.perf_counter() - start)
    return {"first_s": first, "best_s": min(again) if again else first, "loop_s": loop}


def png_renders(result: CageResult, report: dict[str, Any]) -> None:
    """The three PNG renders of report.html (mesh and cage, skeleton, timing chart)."""
    from o3dcage.report import render

    mesh_v, mesh_f = result.shape.input_vertices(), result.shape.faces
    render.render_cage_views(mesh_v, mesh_f, result.cage.vertices, result.cage.faces)
    render.render_skeleton_views(mesh_v, mesh_f, result.skeleton, result.joints, result.sections,
                                 unringed=result.stats.get("sections", {}).get("unringed", ()))
    render.render_timings(report.get("timings") or result.timings)


def page_figures(result: CageResult, sliders: int, folder: Path, repeats: int) -> dict[str, Any]:
    """Size and seconds of report.html of ``result`` with ``sliders`` bend sliders (0: none)."""
    from o3dcage.report.bend_frames import build_bend_view
    from o3dcage.report.bend_poses import BendOptions
    from o3dcage.report.html import write_report_html
    from o3dcage.report.summary import build_report
    from o3dcage.report.view3d import build_view3d, view3d_html

    bend = BendOptions(joints=sliders) if sliders else None
    report = build_report(result=result, input_path=result.shape.name)
    path = folder / f"{result.shape.name}_{sliders}.html"
    page = timed(lambda: write_report_html(path, report, result, bend), repeats)
    out: dict[str, Any] = {"sliders_asked": sliders, "page": page}
    out["size_mb"] = path.stat().st_size / 1e6
    if bend is None:
        out["view3d"] = timed(lambda: view3d_html(build_view3d(result)), repeats)
        out["pngs"] = timed(lambda: png_renders(result, report), repeats)
        return out
    bent = build_bend_view(result, bend)
    out["bend_view"] = timed(lambda: view3d_html(build_bend_view(result, bend).view), repeats)
    out.update(sliders=len(bent.poses.joints), frames=len(bent.view.frames), frame_mesh_faces=len(bent.view.mesh.faces),
               mesh_faces=bent.view.mesh.input_faces, poses_s=bent.poses.seconds)
    return out


def case_results(shared: bool) -> dict[str, CageResult]:
    """The runs of the cases, each timed by the pipeline itself."""
    from o3dcage.pipeline import generate_cage

    tpose = generate_cage(None)
    runs = {"tpose": tpose}
    if shared and SHARED_MESH.exists():
        runs["oded_human_man"] = generate_cage(str(SHARED_MESH))
    else:
        print(f"# {SHARED_MESH} absent: that case is left out", file=sys.stderr)
    finer = subdivided(tpose, 2)
    runs[finer.shape.name] = finer
    return runs


def markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["| case | mesh faces | sliders (asked) | frames' mesh faces | size MB | page s (first / best) | 1e7 loop s |"
             " 3D view s (first / best) | PNG renders s (first / best) |", "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        page, view = row["page"], row.get("bend_view") or row.get("view3d")
        pngs = f"{row['pngs']['first_s']:.2f} / {row['pngs']['best_s']:.2f}" if "pngs" in row else "-"
        lines.append(f"| {row['case']} | {row['input_faces']} | {row.get('sliders', 0)} ({row['sliders_asked']}) | "
                     f"{row.get('frame_mesh_faces', '-')} | {row['size_mb']:.2f} | {page['first_s']:.2f} / "
                     f"{page['best_s']:.2f} | {page['loop_s']:.2f} | {view['first_s']:.2f} / {view['best_s']:.2f} | "
                     f"{pngs} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sliders", type=int, nargs="+", default=[0, 6, 12])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--no-shared", action="store_true", help="leave out the shared mesh")
    ap.add_argument("--out", type=Path, help="write the figures as JSON here")
    args = ap.parse_args()
    runs = case_results(shared=not args.no_shared)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for case, result in runs.items():
            for sliders in args.sliders:
                row = {"case": case, "input_faces": len(result.shape.faces),
                       **page_figures(result, sliders, Path(folder), args.repeats)}
                rows.append(row)
                print(f"# {case}, {sliders} sliders: {row['size_mb']:.2f} MB, {row['page']['first_s']:.2f} s",
                      file=sys.stderr, flush=True)
    print(markdown(rows))
    if args.out:
        args.out.write_text(json.dumps({"targets": TARGETS, "rows": rows}, indent=2, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
