"""Means of the bend test per family and cage method, the mat / hull ratios and the acceptance verdict.

Input rows are :class:`~o3dcage.deform.bend_test.JointRow` records; the
outputs are plain JSON-ready dicts (they go to ``bend.json`` and the
benchmark pages).
"""
from __future__ import annotations

import math
from typing import Any, Sequence

from o3dcage.deform.bend_test import MEASURES, JointRow

#: acceptance of the mat cages (means over every family): at most these, and at most half the hull's
TARGETS: dict[str, float] = {"rigidity": 0.03, "leak": 0.01, "angle_error_deg": 5.0}
#: the largest mat / hull ratio the acceptance allows
RATIO_TARGET = 0.5


def _mean(values: Sequence[float | None]) -> float | None:
    finite = [float(v) for v in values if v is not None and math.isfinite(v)]
    return sum(finite) / len(finite) if finite else None


def method_means(rows: Sequence[JointRow]) -> dict[str, Any]:
    """Means of the measures over the rows without an error, with joint, shape and failure counts."""
    ok = [r for r in rows if r.error is None]
    out: dict[str, Any] = {m: _mean([getattr(r, m) for r in ok]) for m in MEASURES}
    out.update(joints=len(ok), shapes=len({(r.family, r.seed) for r in rows}), failed_joints=len(rows) - len(ok))
    return out


def _ratios(mat: dict[str, Any], hull: dict[str, Any]) -> dict[str, float | None]:
    return {m: (mat[m] / hull[m] if mat[m] is not None and hull[m] else None) for m in MEASURES}


def summarise(rows: Sequence[JointRow], families: Sequence[str], methods: Sequence[str]) -> dict[str, Any]:
    """{family or "all": {method: means, "mat/hull": ratios of the means}}."""
    summary: dict[str, Any] = {}
    for family in [*families, "all"]:
        chosen = [r for r in rows if family == "all" or r.family == family]
        group = {method: method_means([r for r in chosen if r.method == method]) for method in methods}
        if "mat" in methods and "hull" in methods:
            group["mat/hull"] = _ratios(group["mat"], group["hull"])
        summary[family] = group
    return summary


def verdict(summary: dict[str, Any]) -> dict[str, Any]:
    """Per measure: the mat mean over all families, its target, the mat / hull ratio and whether each is met."""
    every = summary.get("all", {})
    mat, ratio = every.get("mat"), every.get("mat/hull")
    if mat is None:
        return {}
    out = {}
    for m, target in TARGETS.items():
        r = None if ratio is None else ratio[m]
        out[m] = {"mat": mat[m], "target": target, "met": mat[m] is not None and mat[m] <= target,
                  "ratio_mat_hull": r, "half_of_hull": None if r is None else r <= RATIO_TARGET}
    return out
