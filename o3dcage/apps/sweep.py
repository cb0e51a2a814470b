"""Hydra callback that summarises an ``o3dcage -m`` sweep when every job has finished.

``on_multirun_end`` reads each job's ``report.json`` (in the job's run directory, or
in its ``output.dir``) and writes into the sweep directory:

- ``sweep_summary.json`` — one row per job: its overrides, status, error, c/v, f, times;
- ``sweep_summary.md`` — the same as a table, failed jobs with their errors;
- ``pareto.png`` — c/v versus faces per input mesh with the Pareto front (both
  minimised, verified cages only), when some mesh was run with two or more settings
  (e.g. a sweep over ``inflate.delta`` or the ``sections`` settings).

Enabled in ``conf/config.yaml`` under ``hydra.callbacks``.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
from hydra.experimental.callback import Callback

from o3dcage.mesh.io import write_bytes, write_json, write_text

log = logging.getLogger(__name__)

INPUT_KEYS = ("input.path", "input", "+input.path", "+input")


def _load_yaml(path: Path) -> Any:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(path), resolve=False)


def _job_dirs(sweep_dir: Path) -> list[Path]:
    """Directories under ``sweep_dir`` holding a Hydra job record (``.hydra/overrides.yaml``)."""
    dirs = {p.parent.parent for p in sweep_dir.glob("**/.hydra/overrides.yaml")}
    dirs.discard(sweep_dir)  # the sweep's own record, when there is one
    return sorted(dirs, key=lambda d: (len(d.relative_to(sweep_dir).parts), _natural(d.name), str(d)))


def _natural(name: str) -> tuple[int, str]:
    return (int(name), "") if name.isdigit() else (1 << 30, name)


def _parse_overrides(overrides: list[str]) -> dict[str, str]:
    params = {}
    for item in overrides:
        if "=" in item:
            key, value = item.split("=", 1)
            params[key.lstrip("+~")] = value
    return params


def job_row(job_dir: Path, sweep_dir: Path) -> dict[str, Any]:
    """One summary row for the job whose Hydra record is in ``job_dir``."""
    overrides = [str(o) for o in (_load_yaml(job_dir / ".hydra" / "overrides.yaml") or [])]
    params = _parse_overrides(overrides)
    report_dir = job_dir
    config_file = job_dir / ".hydra" / "config.yaml"
    if config_file.exists():
        out_dir = ((_load_yaml(config_file) or {}).get("output") or {}).get("dir")
        if out_dir and "${" not in str(out_dir):
            report_dir = Path(out_dir)
    row: dict[str, Any] = {
        "job": str(job_dir.relative_to(sweep_dir)),
        "dir": str(report_dir),
        "overrides": overrides,
        "params": {k: v for k, v in params.items() if k not in INPUT_KEYS},
        "input": next((params[k] for k in INPUT_KEYS if k in params), None),
    }
    report_file = report_dir / "report.json"
    if not report_file.exists():
        row.update(status="failed", error={"type": "MissingReport", "message": f"no report.json in {report_dir}"})
        return row
    return {**row, **report_row(json.loads(report_file.read_text()))}


def report_row(report: dict[str, Any]) -> dict[str, Any]:
    """The summary facts of one report.json."""
    inp = report.get("input") or {}
    row: dict[str, Any] = {
        "status": report.get("status"),
        "error": report.get("error"),
        "name": inp.get("name") or (Path(inp["path"]).stem if inp.get("path") else None),
        "method": (report.get("cage") or {}).get("method"),
    }
    ver = report.get("verification")
    if ver:
        row.update(
            cv=ver.get("volume_ratio"),
            f=ver.get("faces"),
            v=ver.get("mesh_volume"),
            c=ver.get("cage_volume"),
            watertight=ver.get("watertight"),
            enclosing=ver.get("enclosing"),
            self_intersecting=ver.get("self_intersecting"),
        )
    if report.get("timings"):
        row["total_s"] = report["timings"].get("total")
    return row


def mark_pareto(rows: list[dict[str, Any]]) -> dict[str, list[int]]:
    """Set ``row["pareto"]`` on verified rows; returns {input: indices of its verified rows}.

    The front is taken per input mesh over the verified cages (faces and c/v minimised).
    """
    from o3dcage.report.render import pareto_front

    groups: dict[str, list[int]] = {}
    for i, row in enumerate(rows):
        if row.get("status") == "ok" and row.get("cv") is not None and row.get("f") is not None:
            groups.setdefault(str(row.get("name") or row.get("input")), []).append(i)
    for members in groups.values():
        front = pareto_front(np.array([rows[i]["f"] for i in members]), np.array([rows[i]["cv"] for i in members]))
        for i, on in zip(members, front):
            rows[i]["pareto"] = bool(on)
    return groups


def summary_markdown(summary: dict[str, Any]) -> str:
    rows = summary["jobs"]
    keys = summary["swept"]
    head = ["job", "input", *keys, "status", "c/v", "f", "total s", "pareto"]
    lines = [f"# o3dcage sweep: {summary['sweep_dir']}", "",
             f"{len(rows)} jobs: {summary['ok']} verified, {summary['failed']} failed."
             + (" Same in every job: " + ", ".join(f"`{k}={v}`" for k, v in summary["fixed"].items()) + "."
                if summary["fixed"] else ""), "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cv = f"{r['cv']:.4f}" if r.get("cv") is not None else "–"
        total = f"{r['total_s']:.2f}" if r.get("total_s") is not None else "–"
        pareto = "yes" if r.get("pareto") else ""
        cells = [r["job"], str(r.get("name") or r.get("input")), *[r["params"].get(k, "") for k in keys],
                 str(r.get("status")), cv, str(r.get("f", "–")), total, pareto]
        lines.append("| " + " | ".join(cells) + " |")
    failed = [r for r in rows if r.get("status") != "ok"]
    if failed:
        lines += ["", "## Failed jobs", ""]
        for r in failed:
            err = r.get("error") or {}
            lines.append(f"- job {r['job']} ({r.get('input')}): {r.get('status')}: "
                         f"{err.get('type', '?')}: {err.get('message', '')}")
    return "\n".join(lines) + "\n"


def summarize_sweep(sweep_dir: Path) -> dict[str, Any]:
    """Collect every job of ``sweep_dir`` and write sweep_summary.json / .md (+ pareto.png).

    Returns the summary dict.
    """
    sweep_dir = Path(sweep_dir)
    rows = [job_row(d, sweep_dir) for d in _job_dirs(sweep_dir)]
    groups = mark_pareto(rows)
    keys = sorted({k for r in rows for k in r["params"]})
    # swept: a value that differs between jobs (or is missing from some); fixed: the same everywhere
    swept = [k for k in keys if len({r["params"].get(k) for r in rows}) > 1]
    fixed = {k: rows[0]["params"][k] for k in keys if k not in swept}
    summary: dict[str, Any] = {
        "sweep_dir": str(sweep_dir),
        "jobs": rows,
        "swept": swept,
        "fixed": fixed,
        "ok": sum(r.get("status") == "ok" for r in rows),
        "failed": sum(r.get("status") != "ok" for r in rows),
        "pareto_plot": None,
    }
    multi = {name: idx for name, idx in groups.items() if len(idx) >= 2}
    if multi:
        from o3dcage.report.render import render_scatter

        png = render_scatter(
            {name: ([rows[i]["f"] for i in idx], [rows[i]["cv"] for i in idx]) for name, idx in multi.items()},
            title="sweep: c/v versus faces (dashed: Pareto front, verified cages)",
            pareto=True,
            labels={name: [" ".join(f"{k}={rows[i]['params'].get(k, '')}" for k in swept) for i in idx]
                    for name, idx in multi.items()},
        )
        summary["pareto_plot"] = str(write_bytes(sweep_dir / "pareto.png", png))
    write_json(sweep_dir / "sweep_summary.json", summary)
    write_text(sweep_dir / "sweep_summary.md", summary_markdown(summary))
    return summary


class SweepSummary(Callback):
    """``hydra.callbacks`` entry: writes the sweep summary at the end of a multirun."""

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        if not sweep_dir.is_dir():
            log.warning("sweep summary: %s does not exist; nothing to summarise", sweep_dir)
            return
        summary = summarize_sweep(sweep_dir)
        print(f"o3dcage sweep: {summary['ok']} verified, {summary['failed']} failed -> "
              f"{sweep_dir / 'sweep_summary.md'}")
        for row in summary["jobs"]:
            if row.get("status") != "ok":
                err = row.get("error") or {}
                print(f"o3dcage sweep: job {row['job']} ({row.get('input')}): {row.get('status')}: "
                      f"{err.get('message', '')}")
