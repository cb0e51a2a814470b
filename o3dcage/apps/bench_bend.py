"""The bend section of ``o3dcage-bench`` (``bend.enabled=true``) and of ``scripts/bench_bend.py``.

Over data_synth shapes (``bend.families`` x ``bend.seeds``), every cage
method of ``bend.methods`` builds its cage around each shape in the same run
and every ground-truth joint is bent by ``bend.angle`` degrees inside it
(:mod:`o3dcage.deform.bend_test`). The section holds every joint's row, the
means per family and method, the mat / hull ratios and the verdict against
the acceptance targets (:mod:`o3dcage.deform.bend_summary`), with the time of
the pure-Python 1e7-squares loop run at its start.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from o3dcage.apps.stamp import loop_seconds
from o3dcage.errors import ConfigError

FAMILIES = ["humanoid", "hand", "quadruped", "octopus", "chair", "table", "airplane"]


@dataclass
class BendBenchConfig:
    """The bend test of ``o3dcage-bench`` (section ``bend``)."""

    #: run the bend test (tens of minutes for the full set: off by default)
    enabled: bool = False
    families: list[str] = field(default_factory=lambda: list(FAMILIES))
    #: shapes per family: seeds seed_start .. seed_start + seeds - 1
    seeds: int = 10
    seed_start: int = 0
    #: cage methods compared; the mat / hull ratios need both
    methods: list[str] = field(default_factory=lambda: ["mat", "hull", "obb"])
    #: bend angle, degrees
    angle: float = 45.0
    #: extra pipeline overrides for every cage
    overrides: list[str] = field(default_factory=list)


def check_bend_config(cfg: BendBenchConfig) -> None:
    """ConfigError for an unknown family or method, or no shape at all."""
    from o3dcage.deform.bend_test import CAGE_OVERRIDES

    unknown = [f for f in cfg.families if f not in FAMILIES] + [m for m in cfg.methods if m not in CAGE_OVERRIDES]
    if unknown:
        raise ConfigError(f"bend: unknown families or methods {', '.join(map(str, unknown))}; families are "
                          f"{', '.join(FAMILIES)}, methods {', '.join(CAGE_OVERRIDES)}")
    if cfg.seeds < 1 or not cfg.families or not cfg.methods:
        raise ConfigError(f"bend: needs seeds >= 1 (got {cfg.seeds}), families and methods")


def run_bend_test(cfg: BendBenchConfig, on_shape: Optional[Callable[[str, int], None]] = None) -> dict[str, Any]:
    """The bend section: {rows, failures, summary, verdict, seconds, loop_seconds, config}.

    ``on_shape(family, seed)`` is called after each shape (progress)."""
    from data_synth.families import make_shape

    from o3dcage.deform.bend_summary import summarise, verdict
    from o3dcage.deform.bend_test import shape_rows

    check_bend_config(cfg)
    loop, start = loop_seconds(), time.perf_counter()
    rows, failures = [], []
    for family in cfg.families:
        for seed in range(cfg.seed_start, cfg.seed_start + cfg.seeds):
            shape_joint_rows, failed = shape_rows(make_shape(family, seed), cfg.methods, cfg.angle, cfg.overrides)
            rows.extend(shape_joint_rows)
            failures.extend({"family": family, "seed": seed, "method": m, "error": e} for m, e in failed.items())
            if on_shape is not None:
                on_shape(family, seed)
    summary = summarise(rows, cfg.families, cfg.methods)
    return {"angle_deg": cfg.angle, "families": list(cfg.families), "seeds": cfg.seeds, "seed_start": cfg.seed_start,
            "methods": list(cfg.methods), "overrides": list(cfg.overrides), "summary": summary,
            "verdict": verdict(summary), "failures": failures, "rows": [r.to_dict() for r in rows],
            "seconds": time.perf_counter() - start, "loop_seconds": loop}


def _cell(value: Any, digits: int = 4) -> str:
    return "–" if value is None else f"{value:.{digits}g}"


def bend_markdown(section: dict[str, Any]) -> str:
    """A table: per family, per method the mean rigidity, leak and angle error, then the mat / hull ratios."""
    from o3dcage.deform.bend_test import MEASURES

    methods, summary = section["methods"], section["summary"]
    ratio = "mat/hull" in summary["all"]
    head = [f"{m} {name}" for m in methods for name in ("rigidity", "leak", "angle err °")]
    head += [f"mat/hull {name}" for name in ("rigidity", "leak", "angle err")] if ratio else []
    lines = [f"Bend test: every ground-truth joint bent by {section['angle_deg']:g}° with MVC, "
             f"{section['seeds']} shapes per family; {section['seconds']:.0f} s "
             f"(pure-Python 1e7 loop {section['loop_seconds']:.2f} s).", "",
             "| family | joints | " + " | ".join(head) + " |", "|" + "---|" * (len(head) + 2)]
    for family, group in summary.items():
        cells = [_cell(group[m][k]) for m in methods for k in MEASURES]
        cells += [_cell(group["mat/hull"][k], 3) for k in MEASURES] if ratio else []
        lines.append(f"| {family} | {group[methods[0]]['joints']} | " + " | ".join(cells) + " |")
    for measure, v in section["verdict"].items():
        lines.append(f"\n- {measure}: mat {_cell(v['mat'])} (target ≤ {v['target']:g}: "
                     f"{'met' if v['met'] else 'missed'}); mat / hull {_cell(v['ratio_mat_hull'], 3)} "
                     f"(target ≤ 0.5: {'met' if v['half_of_hull'] else 'missed'})")
    if section["failures"]:
        lines.append(f"\n{len(section['failures'])} cages failed: " + "; ".join(
            f"{f['family']} {f['seed']} {f['method']}: {f['error'][:120]}" for f in section["failures"]))
    return "\n".join(lines) + "\n"
