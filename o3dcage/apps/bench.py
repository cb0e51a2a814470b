"""``o3dcage-bench``: the default pipeline and the hull / obb baselines over a folder of meshes.

``o3dcage-bench [input=DIR] [output.dir=DIR] [output.format=obj] [methods=[default,hull,obb]] [limit=N]
[docs=PATH|null] [history=DIR|null]``
runs every method on every mesh in the same run and writes into ``output.dir``
``results.json``, ``results.md`` (the reference paper's Table 3 columns: v, c,
c/v, f, per-stage times, total; plus watertight / enclosing / self-intersecting),
``results.html`` (a thumbnail per mesh, a c/v-versus-faces scatter plot) and
every cage as ``cages/<mesh>.<method>.<format>``.  A mesh that fails is recorded
with its error and the batch goes on.

``input`` defaults to ``../shared/meshes`` beside the checkout when that folder
exists, else a synthetic set (``data_synth``) written to ``<output.dir>/synthetic/``.
``default`` in ``methods`` is whatever ``conf/config.yaml`` selects.

Run from a checkout, it also regenerates ``docs/benchmarks.md`` and keeps a
stamped copy of ``results.json`` in ``benchmarks/history/`` (see
:mod:`o3dcage.apps.bench_docs`).  ``meshes=`` and ``out=`` are the old spellings
of ``input=`` and ``output.dir=``.
"""
from __future__ import annotations

import enum
import html
import math
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from o3dcage.apps.bench_bend import BendBenchConfig, bend_markdown, run_bend_test
from o3dcage.apps.bench_docs import (
    DOCS_IN_CHECKOUT, HISTORY_IN_CHECKOUT, history_name, portable_results, resolve_target,
    write_benchmarks_page,
)
from o3dcage.apps.overrides import CommandLine, KeyAlias, prepare_argv
from o3dcage.apps.stamp import checkout_root, loop_seconds, make_stamp, utc_now
from o3dcage.config import MeshFormat
from o3dcage.errors import ConfigError, O3dcageError
from o3dcage.mesh.io import MESH_SUFFIXES, write_bytes, write_json, write_mesh, write_text
from o3dcage.report.summary import config_dict

BASELINES = ("hull", "obb")


class BenchMethod(str, enum.Enum):
    """A cage method of the benchmark; ``default`` is the one ``config.yaml`` selects."""

    default = "default"
    hull = "hull"
    obb = "obb"
    mat = "mat"


@dataclass
class SyntheticSetConfig:
    """The fallback mesh set when no folder is given and ``../shared/meshes`` is absent."""

    #: data_synth families, one shape per family and seed
    families: list[str] = field(
        default_factory=lambda: ["humanoid", "hand", "quadruped", "octopus", "chair", "table", "airplane"]
    )
    #: shapes per family (seeds 0 .. seeds-1)
    seeds: int = 1
    #: also include the built-in T-pose character
    character: bool = True


@dataclass
class BenchOutputConfig:
    """Where the results go."""

    #: folder for results.json / results.md / results.html / scatter.png and the cages
    dir: str = "bench_output"
    #: format of the cage files ``cages/<mesh>.<method>.<format>``; null = no cage files
    format: Optional[MeshFormat] = MeshFormat.obj


@dataclass
class BenchConfig:
    """Config of ``o3dcage-bench`` (``conf/bench.yaml``)."""

    #: folder of meshes (top-level files only); null = ../shared/meshes when present, else synthetic
    input: Optional[str] = None
    output: BenchOutputConfig = field(default_factory=BenchOutputConfig)
    #: the generated benchmarks page; auto = docs/benchmarks.md of the checkout when run from one; null = none
    docs: Optional[str] = "auto"
    #: folder for a stamped copy of results.json per run; auto = benchmarks/history of the checkout; null = none
    history: Optional[str] = "auto"
    methods: list[BenchMethod] = field(
        default_factory=lambda: [BenchMethod.default, BenchMethod.hull, BenchMethod.obb]
    )
    #: extra pipeline overrides applied to every run, e.g. ["verify.self_intersection=false"]
    overrides: list[str] = field(default_factory=list)
    #: only the first N meshes (sorted by name); null = all
    limit: Optional[int] = None
    #: render a thumbnail per mesh and method into results.html
    thumbnails: bool = True
    #: run each (mesh, method) in its own process, so a crash or a hang costs only that run
    isolate: bool = True
    #: seconds one (mesh, method) run may take before it is stopped and recorded (isolate=true); null = no limit
    timeout_s: Optional[float] = 900.0
    #: runs at once (isolate=true)
    jobs: int = 1
    #: show a tqdm progress bar on stderr
    progress: bool = True
    synthetic: SyntheticSetConfig = field(default_factory=SyntheticSetConfig)
    #: the bend test of cage-based deformation over data_synth shapes (bend.json, bend.md)
    bend: BendBenchConfig = field(default_factory=BendBenchConfig)


def register_bench_config() -> None:
    """Store the BenchConfig schema as ``base_bench`` (idempotent; call before composing)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="base_bench", node=BenchConfig)


# --------------------------------------------------------------------------- inputs
def default_mesh_dir() -> Path | None:
    """``../shared/meshes`` relative to the checkout (or to the working directory), when it exists."""
    candidates = [Path(__file__).resolve().parents[2].parent / "shared" / "meshes", Path.cwd().parent / "shared" / "meshes"]
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    return None


def list_meshes(folder: Path) -> list[Path]:
    """Mesh files directly inside ``folder``, sorted by name."""
    if not folder.is_dir():
        raise ConfigError(f"input folder {folder} does not exist")
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)


def synthetic_meshes(cfg: SyntheticSetConfig, folder: Path) -> list[Path]:
    """Write the synthetic set into ``folder`` as OBJ files and return their paths.

    Uses ``data_synth.families.make_shape`` (one shape per family and seed) and the
    T-pose character; deterministic for a given config.
    """
    shapes = []
    if cfg.character:
        from data_synth.character import tpose_character

        shapes.append(tpose_character(seed=0))
    if cfg.families and cfg.seeds > 0:
        from data_synth.families import make_shape

        for family in cfg.families:
            for seed in range(cfg.seeds):
                shapes.append(make_shape(family, seed))
    if not shapes:
        raise ConfigError("the synthetic set is empty: give synthetic.families or synthetic.character=true")
    return [write_mesh(folder / f"{s.name}.obj", s.vertices, s.faces) for s in shapes]


def resolve_methods(methods: Sequence[Any]) -> tuple[list[str], str]:
    """``[default, hull, obb]`` -> (unique cage methods in order, the default method's name)."""
    from o3dcage.config import compose

    selected = compose([]).cage.method
    default = str(getattr(selected, "value", selected))
    names: list[str] = []
    for method in methods:
        value = getattr(method, "value", str(method))
        name = default if value == BenchMethod.default.value else value
        if name not in names:
            names.append(name)
    if not names:
        raise ConfigError("methods is empty")
    return names, default


# --------------------------------------------------------------------------- one run
def run_one(path: Path, method: str, overrides: Sequence[str]) -> tuple[dict[str, Any], Any]:
    """Run ``method`` on ``path``: (a results row, the CageResult or None when it failed)."""
    from o3dcage.pipeline import generate_cage

    row: dict[str, Any] = {"mesh": path.stem, "path": str(path), "method": method, "status": "failed", "error": None}
    start = time.perf_counter()
    try:
        result = generate_cage(path, overrides=[f"cage={method}", *overrides])
    except O3dcageError as error:
        row.update(status=error.status, error=error.to_dict(), seconds=time.perf_counter() - start)
        return row, None
    except Exception as error:  # a bug in a stage: recorded, the batch goes on
        row.update(error={"type": type(error).__name__, "message": str(error), "facts": {},
                          "traceback": traceback.format_exc()}, seconds=time.perf_counter() - start)
        return row, None
    v = result.verification
    scale3 = result.shape.normalization.scale ** 3
    row.update(
        status="ok" if v.ok else "failed",
        mesh_vertices=int(len(result.shape.vertices)),
        mesh_faces=int(len(result.shape.faces)),
        v=float(v.mesh_volume / scale3),
        c=float(v.cage_volume / scale3),
        cv=float(v.volume_ratio),
        f=int(v.faces),
        cage_vertices=int(v.vertices),
        watertight=bool(v.watertight),
        enclosing=bool(v.enclosing),
        self_intersecting=bool(v.self_intersecting),
        outside_volume=float(v.outside_volume / scale3),
        min_gap=float(v.min_gap / result.shape.normalization.scale),
        timings={k: float(t) for k, t in result.timings.items()},
        seconds=time.perf_counter() - start,
    )
    if not v.ok:
        from o3dcage.report.summary import verification_failure

        row["error"] = {"type": "VerificationFailed", "message": verification_failure(v), "facts": {}}
    return row, result


@dataclass(frozen=True, eq=False, slots=True)
class RunOptions:
    """What every (mesh, method) run of a batch shares."""

    #: extra pipeline overrides, e.g. ("verify.self_intersection=false",)
    overrides: tuple[str, ...] = ()
    #: render a PNG thumbnail of the mesh with its cage
    thumbnail: bool = False
    #: folder for the cage files; None = none written
    cage_dir: Optional[Path] = None
    #: cage file suffix without the dot
    cage_format: str = "obj"


def cage_file(folder: Path, mesh: str, method: str, fmt: str, verified: bool) -> Path:
    """``<folder>/<mesh>.<method>.<fmt>`` (``.failed.<fmt>`` for a cage that did not verify)."""
    return folder / f"{mesh}.{method}.{fmt if verified else 'failed.' + fmt}"


def run_task(path: Path, method: str, options: RunOptions) -> tuple[dict[str, Any], bytes | None]:
    """:func:`run_one`, its cage written to ``options.cage_dir`` and a PNG thumbnail of the mesh with its
    cage (None when the run failed or no thumbnail is asked for)."""
    row, result = run_one(path, method, options.overrides)
    if result is None:
        return row, None
    if options.cage_dir is not None:
        target = cage_file(options.cage_dir, row["mesh"], method, options.cage_format, row["status"] == "ok")
        row["cage_path"] = str(write_mesh(target, result.cage.vertices, result.cage.faces, protect=(path,)))
    png = None
    if options.thumbnail:
        from o3dcage.report.render import render_thumbnail

        try:
            png = render_thumbnail(result.shape.input_vertices(), result.shape.faces, result.cage.vertices,
                                   result.cage.faces)
        except Exception as error:  # the row stands; the page says the thumbnail is missing
            row["thumbnail_error"] = f"{type(error).__name__}: {error}"
    return row, png


def _child(conn: Any, path: Path, method: str, options: RunOptions) -> None:
    """Worker process body: one run, its row and thumbnail sent back through ``conn``."""
    try:
        conn.send(run_task(path, method, options))
    finally:
        conn.close()


def _lost_row(path: Path, method: str, kind: str, message: str, seconds: float) -> dict[str, Any]:
    return {"mesh": path.stem, "path": str(path), "method": method, "status": "failed", "seconds": seconds,
            "error": {"type": kind, "message": message, "facts": {}}}


def run_isolated(tasks: Sequence[tuple[Path, str]], options: RunOptions, jobs: int, timeout_s: float | None,
                 on_done: Any = None) -> list[tuple[dict[str, Any], bytes | None]]:
    """Run every ``(path, method)`` in its own process, at most ``jobs`` at a time.

    A run that exceeds ``timeout_s`` is killed and recorded as ``Timeout``; one whose
    process dies (e.g. a native crash) as ``WorkerCrashed`` with its exit code.
    Results come back in task order. ``on_done(row)`` is called as each run ends.
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    results: list[Any] = [None] * len(tasks)
    queue = list(range(len(tasks)))[::-1]
    active: dict[Any, tuple[int, Any, float]] = {}

    def finish(index: int, value: tuple[dict[str, Any], bytes | None]) -> None:
        results[index] = value
        if on_done is not None:
            on_done(value[0])

    while queue or active:
        while queue and len(active) < max(int(jobs), 1):
            index = queue.pop()
            path, method = tasks[index]
            receiver, sender = ctx.Pipe(duplex=False)
            process = ctx.Process(target=_child, args=(sender, path, method, options), daemon=True)
            process.start()
            sender.close()
            active[receiver] = (index, process, time.monotonic())
        now = time.monotonic()
        wait_for = None
        if timeout_s is not None:
            wait_for = max(0.0, min(start + timeout_s - now for _, _, start in active.values()))
        for receiver in wait(list(active), timeout=wait_for):
            index, process, start = active.pop(receiver)
            path, method = tasks[index]
            try:
                value = receiver.recv()
            except EOFError:
                process.join()
                value = (_lost_row(path, method, "WorkerCrashed",
                                   f"the worker process died (exit code {process.exitcode}) without a result",
                                   time.monotonic() - start), None)
            receiver.close()
            process.join()
            finish(index, value)
        if timeout_s is not None:
            now = time.monotonic()
            for receiver, (index, process, start) in list(active.items()):
                if now - start >= timeout_s:
                    process.kill()
                    process.join()
                    receiver.close()
                    del active[receiver]
                    path, method = tasks[index]
                    finish(index, (_lost_row(path, method, "Timeout", f"stopped after {timeout_s:g} s",
                                             now - start), None))
    return results


# --------------------------------------------------------------------------- summary
#: per-run values whose ratios to the baselines the summary gives: summary key prefix -> value of a row
RATIO_VALUES = {
    "cv": lambda row: row["cv"],
    "f": lambda row: row["f"],
    "total_s": lambda row: row["timings"].get("total", math.nan),
}


def summarize(rows: list[dict[str, Any]], methods: Sequence[str]) -> dict[str, Any]:
    """Per method: counts, means of c/v, f and total seconds over the verified runs, and the ratios of
    c/v, f and total seconds to each baseline (``cv_ratio_to_hull``...: the mean over the meshes where
    both runs verified of the per-mesh ratio)."""
    by = {(r["mesh"], r["method"]): r for r in rows}
    meshes = sorted({r["mesh"] for r in rows})
    summary: dict[str, Any] = {}
    for method in methods:
        mine = [r for r in rows if r["method"] == method]
        ok = [r for r in mine if r["status"] == "ok"]
        entry: dict[str, Any] = {
            "runs": len(mine),
            "ok": len(ok),
            "failed": len(mine) - len(ok),
            "mean_cv": _mean([r["cv"] for r in ok]),
            "mean_f": _mean([r["f"] for r in ok]),
            "mean_total_s": _mean([r["timings"].get("total", math.nan) for r in ok]),
        }
        for base in BASELINES:
            if base == method or base not in methods:
                continue
            pairs = [(by[(m, method)], by[(m, base)]) for m in meshes
                     if by.get((m, method), {}).get("status") == "ok" and by.get((m, base), {}).get("status") == "ok"]
            for key, value in RATIO_VALUES.items():
                entry[f"{key}_ratio_to_{base}"] = _mean([_ratio(value(a), value(b)) for a, b in pairs])
            entry[f"cv_ratio_to_{base}_meshes"] = len(pairs)
        summary[method] = entry
    return summary


def _ratio(numerator: float, denominator: float) -> float:
    return float(numerator) / float(denominator) if denominator else math.nan


def _mean(values: Sequence[float]) -> float | None:
    finite = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return float(np.mean(finite)) if finite else None


def stage_names(rows: list[dict[str, Any]]) -> list[str]:
    """Every timing key but ``total`` in first-seen order (load first)."""
    names: list[str] = []
    for row in rows:
        for key in row.get("timings", {}):
            if key != "total" and key not in names:
                names.append(key)
    return names


def _num(value: Any, digits: int = 4) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}f}"


def results_markdown(results: dict[str, Any]) -> str:
    """results.md: Table 3 columns per mesh and method, failures with their errors, the summary."""
    rows = results["rows"]
    stages = stage_names(rows)
    head = ["mesh", "method", "v", "c", "c/v", "f", *[f"T {s}" for s in stages], "T total",
            "watertight", "enclosing", "self-intersecting", "status"]
    lines = [
        f"# o3dcage benchmark: {results['meshes']}",
        "",
        f"{len(results['mesh_names'])} meshes x {len(results['methods'])} methods "
        f"({', '.join(results['methods'])}; default = {results['default_method']}), "
        f"{results['seconds']:.1f} s wall. v and c are the mesh and cage volumes in the unit-sphere "
        "normalisation; times in seconds.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for r in rows:
        if "cv" in r:
            t = r["timings"]
            cells = [r["mesh"], r["method"], _num(r["v"]), _num(r["c"]), _num(r["cv"]), str(r["f"]),
                     *[_num(t.get(s), 3) for s in stages], _num(t.get("total"), 3),
                     _num(r["watertight"]), _num(r["enclosing"]), _num(r["self_intersecting"]), r["status"]]
        else:
            cells = [r["mesh"], r["method"], *["–"] * (len(head) - 3), r["status"]]
        lines.append("| " + " | ".join(cells) + " |")
    failures = [r for r in rows if r["error"]]
    if failures:
        lines += ["", "## Failures", ""]
        lines += [f"- {r['mesh']} / {r['method']}: {r['status']}: {r['error']['type']}: {r['error']['message']}"
                  for r in failures]
    if results.get("bend"):
        lines += ["", "## Bend test", "", bend_markdown(results["bend"])]
    lines += ["", "## Summary", "", "| method | ok / runs | mean c/v | mean f | mean total s | c/v ÷ hull | c/v ÷ obb |",
              "|---|---|---|---|---|---|---|"]
    for method, s in results["summary"].items():
        lines.append(
            f"| {method} | {s['ok']} / {s['runs']} | {_num(s['mean_cv'])} | {_num(s['mean_f'], 1)} | "
            f"{_num(s['mean_total_s'], 3)} | {_num(s.get('cv_ratio_to_hull'))} | {_num(s.get('cv_ratio_to_obb'))} |"
        )
    return "\n".join(lines) + "\n"


def results_html(results: dict[str, Any], thumbnails: dict[tuple[str, str], bytes], scatter: bytes | None) -> str:
    """results.html: the table, a thumbnail per mesh and the c/v-vs-faces scatter (images embedded)."""
    from o3dcage.report.html import img_tag

    methods = results["methods"]
    by = {(r["mesh"], r["method"]): r for r in results["rows"]}
    head = "".join(f"<th>{html.escape(m)}<br>c/v · f · total s</th>" for m in methods)
    body = []
    for mesh in results["mesh_names"]:
        cells = []
        size = ""
        for m in methods:
            r = by.get((mesh, m), {})
            thumb = img_tag(thumbnails[(mesh, m)], f"{mesh} {m} thumbnail") if (mesh, m) in thumbnails else ""
            if "cv" in r:
                size = size or f"{r['mesh_vertices']} vertices, {r['mesh_faces']} faces"
                cls = "ok" if r["status"] == "ok" else "bad"
                cells.append(f'<td class="{cls}">{thumb}{r["cv"]:.3f} · {r["f"]} · {r["timings"].get("total", 0):.2f}'
                             f'{"" if r["status"] == "ok" else "<br>" + html.escape(r["error"]["message"])}</td>')
            else:
                message = (r.get("error") or {}).get("message", "not run")
                cells.append(f'<td class="bad">{html.escape(r.get("status", "–"))}: {html.escape(message)}</td>')
        body.append(f"<tr><td><b>{html.escape(mesh)}</b><br>{size}</td>{''.join(cells)}</tr>")
    summary_rows = "".join(
        f"<tr><td>{html.escape(m)}</td><td>{s['ok']} / {s['runs']}</td><td>{_num(s['mean_cv'])}</td>"
        f"<td>{_num(s['mean_f'], 1)}</td><td>{_num(s['mean_total_s'], 3)}</td>"
        f"<td>{_num(s.get('cv_ratio_to_hull'))}</td><td>{_num(s.get('cv_ratio_to_obb'))}</td></tr>"
        for m, s in results["summary"].items()
    )
    css = ("body{font-family:system-ui,Helvetica,Arial,sans-serif;margin:20px;color:#222}"
           "table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ddd;padding:4px 8px;"
           "vertical-align:top}td.ok{background:#f1f8f1}td.bad{background:#fdecea}img{display:block}")
    return "\n".join([
        f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>o3dcage benchmark</title>"
        f"<style>{css}</style></head><body>",
        f"<h1>o3dcage benchmark</h1><p>{len(results['mesh_names'])} meshes from <code>{html.escape(results['meshes'])}"
        f"</code>; methods {html.escape(', '.join(methods))} (default = {html.escape(results['default_method'])}); "
        f"{results['seconds']:.1f} s.</p>",
        "<h2>Summary</h2><table><tr><th>method</th><th>ok / runs</th><th>mean c/v</th><th>mean f</th>"
        f"<th>mean total s</th><th>c/v ÷ hull</th><th>c/v ÷ obb</th></tr>{summary_rows}</table>"
        "<p>c/v ÷ baseline: mean over the meshes where both cages verified of the per-mesh c/v ratio.</p>",
        "<h2>c/v versus faces</h2>" + (img_tag(scatter, "c/v versus faces scatter plot") if scatter else ""),
        f"<h2>Meshes</h2><table><tr><th>mesh</th>{head}</tr>",
        "\n".join(body),
        "</table></body></html>",
    ])


# --------------------------------------------------------------------------- the batch
def check_config(cfg: BenchConfig) -> None:
    """Range checks of the values the type system cannot express; raises ConfigError."""
    if cfg.jobs < 1:
        raise ConfigError(f"jobs must be >= 1, got {cfg.jobs}")
    if cfg.isolate and cfg.timeout_s is not None and cfg.timeout_s <= 0:
        raise ConfigError(f"timeout_s must be > 0 or null, got {cfg.timeout_s}")


def bench_inputs(cfg: BenchConfig, out: Path) -> tuple[Path, list[Path]]:
    """(the mesh folder, its meshes to run): ``input``, else ../shared/meshes, else the synthetic set."""
    if cfg.input:
        folder = Path(cfg.input)
        paths = list_meshes(folder)
    elif (found := default_mesh_dir()) is not None:
        folder = found
        paths = list_meshes(folder)
    else:
        folder = out / "synthetic"
        paths = synthetic_meshes(cfg.synthetic, folder)
    if cfg.limit is not None:
        paths = paths[: max(int(cfg.limit), 0)]
    if not paths:
        raise ConfigError(f"no mesh files ({', '.join(MESH_SUFFIXES)}) in {folder}")
    return folder, paths


def run_options(cfg: BenchConfig, out: Path) -> RunOptions:
    fmt = cfg.output.format
    return RunOptions(
        overrides=tuple(cfg.overrides),
        thumbnail=bool(cfg.thumbnails),
        cage_dir=None if fmt is None else out / "cages",
        cage_format=str(getattr(fmt, "value", fmt or "obj")),
    )


def _import_for_workers(thumbnails: bool) -> None:
    """Import the heavy modules once, so that forked workers inherit them instead of importing them per run."""
    import open3d  # noqa: F401

    import o3dcage.baselines  # noqa: F401
    import o3dcage.pipeline  # noqa: F401
    import o3dcage.verify.checks  # noqa: F401

    if thumbnails:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.collections  # noqa: F401
        import matplotlib.figure  # noqa: F401


def run_tasks(cfg: BenchConfig, tasks: Sequence[tuple[Path, str]], options: RunOptions
              ) -> list[tuple[dict[str, Any], bytes | None]]:
    """Every (mesh, method) run, in task order, with a progress bar on stderr."""
    from tqdm import tqdm

    bar = tqdm(total=len(tasks), desc="o3dcage-bench", unit="run", disable=not cfg.progress, file=sys.stderr,
               dynamic_ncols=True)

    def done(row: dict[str, Any]) -> None:
        bar.set_postfix_str(f"{row['mesh']} {row['method']} {row['status']}")
        bar.update(1)

    try:
        if cfg.isolate:
            _import_for_workers(cfg.thumbnails)
            return run_isolated(tasks, options, cfg.jobs, cfg.timeout_s, on_done=done)
        outcomes = []
        for path, method in tasks:
            outcomes.append(run_task(path, method, options))
            done(outcomes[-1][0])
        return outcomes
    finally:
        bar.close()


def write_results(out: Path, results: dict[str, Any], thumbnails: dict[tuple[str, str], bytes]) -> None:
    """results.json, results.md, results.html and scatter.png in ``out``."""
    from o3dcage.report import render

    rows, methods = results["rows"], results["methods"]
    groups = {m: ([r["f"] for r in rows if r["method"] == m and "cv" in r],
                  [r["cv"] for r in rows if r["method"] == m and "cv" in r]) for m in methods}
    scatter = render.render_scatter(groups, title="c/v versus cage faces (one point per mesh)")
    write_json(out / "results.json", results)
    write_text(out / "results.md", results_markdown(results))
    write_text(out / "results.html", results_html(results, thumbnails, scatter))
    write_bytes(out / "scatter.png", scatter)


@dataclass(frozen=True, eq=False, slots=True)
class RecordTargets:
    """Where a run's benchmarks page and history copy go (None: not written)."""

    docs: Optional[Path]
    history: Optional[Path]
    #: the history folder as the page names it (relative to the checkout when inside it)
    history_shown: str

    def to_dict(self) -> dict[str, Optional[str]]:
        return {"docs": None if self.docs is None else str(self.docs),
                "history": None if self.history is None else str(self.history)}


def _shown(path: Path, root: Path | None) -> str:
    """``path`` relative to the checkout when it lies inside it."""
    try:
        return str(path.resolve().relative_to(root.resolve())) if root is not None else str(path)
    except ValueError:
        return str(path)


def record_targets(cfg: BenchConfig, stamp: dict[str, Any], root: Path | None) -> RecordTargets:
    """Resolve ``cfg.docs`` and ``cfg.history`` (``auto``: inside the checkout ``root``)."""
    folder = resolve_target(cfg.history, HISTORY_IN_CHECKOUT, root)
    return RecordTargets(
        docs=resolve_target(cfg.docs, DOCS_IN_CHECKOUT, root),
        history=None if folder is None else folder / history_name(stamp),
        history_shown=HISTORY_IN_CHECKOUT if folder is None else _shown(folder, root),
    )


def write_records(targets: RecordTargets, results: dict[str, Any]) -> None:
    """The history copy of ``results`` and the benchmarks page, where ``targets`` says."""
    if targets.history is not None:
        write_json(targets.history, portable_results(results))
    if targets.docs is not None:
        write_benchmarks_page(targets.docs, results, history_dir=targets.history_shown)


def run_bench(cfg: BenchConfig) -> dict[str, Any]:
    """Run the benchmark described by ``cfg``; write the result files into ``cfg.output.dir``, the
    benchmarks page into ``cfg.docs`` and the history copy into ``cfg.history``.

    Returns the results.json content: with its ``stamp`` (see :mod:`o3dcage.apps.stamp`) and the
    ``records`` written (the page and the history copy, null when skipped).
    """
    check_config(cfg)
    started_utc, start = utc_now(), time.perf_counter()
    out = Path(cfg.output.dir)
    out.mkdir(parents=True, exist_ok=True)
    folder, paths = bench_inputs(cfg, out)
    methods, default = resolve_methods(cfg.methods)
    loop_start = loop_seconds()
    outcomes = run_tasks(cfg, [(path, method) for path in paths for method in methods], run_options(cfg, out))
    rows = [row for row, _ in outcomes]
    seconds = time.perf_counter() - start
    root = checkout_root()
    stamp = make_stamp(started_utc, loop_start, root).to_dict()
    targets = record_targets(cfg, stamp, root)
    results: dict[str, Any] = {
        "meshes": str(folder),
        "mesh_names": [p.stem for p in paths],
        "methods": methods,
        "default_method": default,
        "overrides": list(cfg.overrides),
        "rows": rows,
        "summary": summarize(rows, methods),
        "seconds": seconds,
        "config": config_dict(cfg),
        "stamp": stamp,
        "records": targets.to_dict(),
    }
    if cfg.bend.enabled:
        results["bend"] = bend_section(cfg.bend, out, cfg.progress)
    write_results(out, results, {(row["mesh"], row["method"]): png for row, png in outcomes if png is not None})
    write_records(targets, results)
    return results


def bend_section(cfg: BendBenchConfig, out: Path, progress: bool) -> dict[str, Any]:
    """Run the bend test, write ``bend.json`` (every row) and ``bend.md`` into ``out``; returns the section
    without its rows (results.json keeps the summary; bend.json has the rest)."""
    from tqdm import tqdm

    bar = tqdm(total=len(cfg.families) * cfg.seeds, desc="bend test", unit="shape", disable=not progress,
               file=sys.stderr, dynamic_ncols=True)
    try:
        section = run_bend_test(cfg, on_shape=lambda family, seed: bar.update(1))
    finally:
        bar.close()
    write_json(out / "bend.json", section)
    write_text(out / "bend.md", bend_markdown(section))
    return {key: value for key, value in section.items() if key != "rows"}


#: ``meshes=`` and ``out=`` are the old ``input=`` and ``output.dir=``
BENCH_COMMAND_LINE = CommandLine(
    "o3dcage-bench", aliases=(KeyAlias("meshes", "input"), KeyAlias("out", "output.dir"))
)


def _bench_app(cfg: Any) -> None:
    from omegaconf import OmegaConf

    bench_cfg: BenchConfig = OmegaConf.to_object(cfg)
    try:
        results = run_bench(bench_cfg)
    except O3dcageError as error:
        print(f"o3dcage-bench: error: {error}", file=sys.stderr)
        sys.exit(2)
    import json

    print(results_markdown(results))
    print(json.dumps({"summary": results["summary"], "seconds": results["seconds"]}, indent=2))
    written = ", ".join(["results.md", "results.html", *[p for p in results["records"].values() if p]])
    print(f"o3dcage-bench: wrote {Path(bench_cfg.output.dir) / 'results.json'}, {written}")


def main() -> None:
    """Console script ``o3dcage-bench``."""
    import hydra

    from o3dcage.config import CONFIG_PATH

    register_bench_config()
    prepare_argv(BENCH_COMMAND_LINE)
    hydra.main(config_path=CONFIG_PATH, config_name="bench", version_base=None)(_bench_app)()


if __name__ == "__main__":
    main()
