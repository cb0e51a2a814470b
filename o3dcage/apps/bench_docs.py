"""``docs/benchmarks.md`` and ``benchmarks/history/``: the published record of a benchmark run.

:func:`benchmarks_markdown` turns a ``results.json`` (with its ``stamp``, see
:mod:`o3dcage.apps.stamp`) into the generated page: the stamp, the summary per
method with its ratios to the hull baseline, and a table per mesh of c/v,
faces, verified and seconds for every method.  The history folder keeps each
run's whole ``results.json`` as :func:`history_name` (``<UTC date>_<short
commit>.json``), so the history of the figures is data, not prose.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from o3dcage.mesh.io import write_text

#: where ``docs=auto`` and ``history=auto`` write, relative to the checkout
DOCS_IN_CHECKOUT = "docs/benchmarks.md"
HISTORY_IN_CHECKOUT = "benchmarks/history"
AUTO = "auto"

#: the baseline the page's ratios are taken to
RATIO_BASE = "hull"


def resolve_target(value: str | None, in_checkout: str, root: Path | None) -> Path | None:
    """``null`` -> None (skip); ``auto`` -> ``root / in_checkout`` from a checkout, else None; a path -> it."""
    if value is None:
        return None
    if str(value) == AUTO:
        return root / in_checkout if root is not None else None
    return Path(value)


def history_name(stamp: dict[str, Any]) -> str:
    """``<UTC date>_<short commit>.json`` of a run."""
    return f"{stamp['started_utc'][:10]}_{stamp['short_commit']}.json"


def portable_results(results: dict[str, Any]) -> dict[str, Any]:
    """``results`` with the machine's paths taken out, for the history kept in the repository:
    the mesh folder becomes its name and each row's ``path`` its file name in that folder."""
    out = dict(results)
    if out.get("meshes"):
        out["meshes"] = Path(str(out["meshes"])).name
    out["rows"] = [{**row, "path": Path(str(row["path"])).name} if row.get("path") else row
                   for row in results.get("rows", [])]
    return out


def write_benchmarks_page(path: Path, results: dict[str, Any], history_dir: str = HISTORY_IN_CHECKOUT) -> Path:
    """Write :func:`benchmarks_markdown` of ``results`` to ``path``."""
    return write_text(path, benchmarks_markdown(results, history_dir))


def _fmt(value: Any, digits: int) -> str:
    if value is None:
        return "–"
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    return f"{value:.{digits}f}"


def _method_label(method: str, default: str) -> str:
    return f"{method} (default)" if method == default else method


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(cells) + " |" for cells in rows]


def _stamp_lines(results: dict[str, Any]) -> list[str]:
    stamp = results["stamp"]
    cfg = results.get("config") or {}
    commit = f"`{stamp['short_commit']}`" + (" with uncommitted changes" if stamp["dirty"] else "")
    packages = ", ".join(f"{name} {version}" for name, version in stamp["packages"].items())
    methods = ", ".join(_method_label(m, results["default_method"]) for m in results["methods"])
    overrides = ", ".join(f"`{o}`" for o in results.get("overrides") or []) or "none"
    rows = [
        ["commit", commit],
        ["started (UTC)", stamp["started_utc"]],
        ["meshes", f"{len(results['mesh_names'])} from `{Path(results['meshes']).name}/`"],
        ["methods", methods],
        ["pipeline overrides", overrides],
        ["wall time", f"{results['seconds']:.1f} s, {cfg.get('jobs', 1)} runs at once"],
        ["CPU", f"{stamp['cpu_model']}, {stamp['cpu_cores']} cores"],
        ["loop figure", f"{stamp['loop_s_start']:.2f} s at the start, {stamp['loop_s_end']:.2f} s at the end"],
        ["software", f"python {stamp['python']}, {packages}"],
    ]
    return ["## Run", "", *_table(["", ""], rows), "",
            "The loop figure is the time of `sum(i * i for i in range(10**7))` in pure Python: "
            "compare the seconds of two runs only when their loop figures agree.", ""]


def _summary_lines(results: dict[str, Any]) -> list[str]:
    head = ["method", "verified", "mean c/v", "mean faces", "mean s",
            f"c/v ÷ {RATIO_BASE}", f"faces ÷ {RATIO_BASE}", f"s ÷ {RATIO_BASE}"]
    rows = []
    for method in results["methods"]:
        s = results["summary"][method]
        rows.append([_method_label(method, results["default_method"]), f"{s['ok']} / {s['runs']}",
                     _fmt(s["mean_cv"], 3), _fmt(s["mean_f"], 1), _fmt(s["mean_total_s"], 2),
                     _fmt(s.get(f"cv_ratio_to_{RATIO_BASE}"), 3), _fmt(s.get(f"f_ratio_to_{RATIO_BASE}"), 3),
                     _fmt(s.get(f"total_s_ratio_to_{RATIO_BASE}"), 3)])
    return ["## Summary", "", *_table(head, rows), "",
            "Means over the verified cages. A ratio to the hull is the mean, over the meshes where both cages "
            "verified, of the per-mesh ratio (c/v ÷ hull below 1: tighter than the offset convex hull).", ""]


def _verified(row: dict[str, Any]) -> str:
    if row.get("status") == "ok":
        return "yes"
    if "cv" in row:
        return "no"
    return str((row.get("error") or {}).get("type") or row.get("status") or "–")


def _seconds(row: dict[str, Any]) -> float | None:
    total = (row.get("timings") or {}).get("total")
    return total if total is not None else row.get("seconds")


def _mesh_lines(results: dict[str, Any]) -> list[str]:
    methods = results["methods"]
    by = {(r["mesh"], r["method"]): r for r in results["rows"]}
    head = ["mesh", *[f"{m} {col}" for m in methods for col in ("c/v", "faces", "verified", "s")]]
    rows = []
    for mesh in results["mesh_names"]:
        cells = [mesh]
        for method in methods:
            r = by.get((mesh, method), {})
            cells += [_fmt(r.get("cv"), 3), _fmt(r.get("f"), 0), _verified(r) if r else "–", _fmt(_seconds(r), 2)]
        rows.append(cells)
    mean_row, ratio_row = ["mean"], [f"÷ {RATIO_BASE}"]
    for method in methods:
        s = results["summary"][method]
        mean_row += [_fmt(s["mean_cv"], 3), _fmt(s["mean_f"], 1), f"{s['ok']} / {s['runs']}",
                     _fmt(s["mean_total_s"], 2)]
        ratio_row += [_fmt(s.get(f"cv_ratio_to_{RATIO_BASE}"), 3), _fmt(s.get(f"f_ratio_to_{RATIO_BASE}"), 3), "",
                      _fmt(s.get(f"total_s_ratio_to_{RATIO_BASE}"), 3)]
    rows += [mean_row, ratio_row]
    return ["## Per mesh", "", *_table(head, rows), "",
            "c/v: cage volume over mesh volume; s: seconds of the whole run (load to verification). "
            "A run without a cage shows its error in the verified column.", ""]


def benchmarks_markdown(results: dict[str, Any], history_dir: str = HISTORY_IN_CHECKOUT) -> str:
    """The generated ``docs/benchmarks.md`` of a ``results.json`` that carries a ``stamp``."""
    lines = [
        "# Benchmarks",
        "",
        "<!-- Generated by o3dcage-bench (`make bench`) from results.json; do not edit by hand. -->",
        "",
        "The cages of `o3dcage-bench` for every mesh and method of one run, with the stamp of the code "
        "and the machine that made them.",
        "",
        *_stamp_lines(results),
        *_summary_lines(results),
        *_mesh_lines(results),
        "## History",
        "",
        f"Each run's `results.json`, stamp included, is kept in `{history_dir}/` as "
        "`<UTC date>_<short commit>.json`.",
    ]
    return "\n".join(lines) + "\n"
