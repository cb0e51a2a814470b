"""Run reports: the ``report.json`` dictionary and ``report.md``.

``build_report`` is pure (a dict from a result or an error); writing is done by
the CLI through :mod:`o3dcage.mesh.io`'s atomic writers.
"""
from __future__ import annotations

from dataclasses import asdict, is_dataclass
from typing import Any

from o3dcage.errors import O3dcageError
from o3dcage.records import CageResult, Shape, Verification

STATUS_OK = "ok"
STATUS_FAILED = "failed"
STATUS_INVALID = "invalid_input"


def config_dict(cfg: Any) -> dict[str, Any]:
    """A plain, JSON-friendly dict of a Config (dataclass or DictConfig)."""
    if is_dataclass(cfg):
        return _plain(asdict(cfg))
    try:
        from omegaconf import OmegaConf

        return _plain(OmegaConf.to_container(cfg, resolve=True))
    except Exception:  # pragma: no cover - defensive: never fail a report on config
        return {}


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "value") and hasattr(value, "name") and not isinstance(value, (str, int, float, bool)):
        return value.value
    return value


def input_facts(shape: Shape) -> dict[str, Any]:
    """report.json ``input`` facts of a validated shape, in the input's own units."""
    scale = shape.normalization.scale
    return {
        "name": shape.name,
        "vertices": int(len(shape.vertices)),
        "faces": int(len(shape.faces)),
        "volume": float(shape.volume * scale**3),
        "bbox_diagonal": float(shape.bbox_diagonal * scale),
        "repairs": list(shape.repairs),
        "normalization": {"center": shape.normalization.center.tolist(), "scale": scale},
    }


def verification_dict(v: Verification) -> dict[str, Any]:
    return v.to_dict()


def build_report(
    *,
    result: CageResult | None = None,
    error: BaseException | None = None,
    cfg: Any = None,
    input_path: str | None = None,
    cage_path: str | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The report.json content.

    ``status`` is ``ok`` (verified cage), ``failed`` (a cage that did not pass
    verification, or a stage error) or ``invalid_input`` (bad mesh/config).
    """
    report: dict[str, Any] = {"status": STATUS_FAILED, "error": None}
    if error is not None:
        if isinstance(error, O3dcageError):
            report["status"] = error.status
            report["error"] = error.to_dict()
        else:
            report["error"] = {"type": type(error).__name__, "message": str(error), "facts": {}}
    report["input"] = {"path": input_path}
    if result is not None:
        report["input"].update(input_facts(result.shape))
        report["input"].update(result.input_facts)
        report["cage"] = {
            "path": cage_path,
            "vertices": int(len(result.cage.vertices)),
            "faces": int(len(result.cage.faces)),
            "method": result.method,
        }
        report["verification"] = verification_dict(result.verification)
        report["timings"] = {k: float(v) for k, v in result.timings.items()}
        if result.skeleton is not None:
            sk = result.skeleton
            report["skeleton"] = {
                "nodes": int(len(sk.nodes)),
                "branch_nodes": int(len(sk.branch_nodes)),
                "leaf_nodes": int(len(sk.leaf_nodes)),
                **{k: v for k, v in result.stats.get("skeleton", {}).items()},
            }
        if result.joints is not None:
            report["joints"] = {"count": int(len(result.joints.centers)), "source": result.joints.source,
                                **result.stats.get("joints", {})}
        for key in ("sections", "coarse_cage", "inflation"):
            if key in result.stats:
                report[key] = result.stats[key]
        if error is None:
            report["status"] = STATUS_OK if result.verification.ok else STATUS_FAILED
            if not result.verification.ok:
                report["error"] = {
                    "type": "VerificationFailed",
                    "message": verification_failure(result.verification),
                    "facts": {},
                }
    if extra:
        report.update(extra)
    if cfg is not None:
        report["config"] = config_dict(cfg)
    return report


def verification_failure(v: Verification) -> str:
    """One line naming what a failed verification measured."""
    problems = []
    if not v.watertight:
        problems.append(f"cage is not a closed 2-manifold ({v.details.get('manifold_status', '?')})")
    if not v.enclosing and v.enclosing_input is None:
        problems.append(
            f"cage does not enclose the mesh (outside volume {v.outside_volume:.3g}, "
            f"max outside distance {v.max_outside_distance:.3g})"
        )
    if v.enclosing_input is not None and not v.enclosing_input:
        held = v.details.get("input", {})
        problems.append(
            f"cage does not enclose the input triangles ({held.get('outside_vertices', '?')} vertices outside, "
            f"{held.get('crossing_pairs', '?')} triangles crossing it)"
        )
    if v.self_intersecting:
        problems.append(f"cage intersects itself ({v.details.get('self_intersecting_pairs', '?')} face pairs)")
    return "; ".join(problems) or "verified"


def report_markdown(report: dict[str, Any]) -> str:
    """report.md: the same facts as report.json, for people."""
    lines = [f"# o3dcage report: {report.get('input', {}).get('name') or report.get('input', {}).get('path')}", ""]
    lines.append(f"**status:** {report['status']}")
    if report.get("error"):
        lines.append(f"**error:** {report['error']['message']}")
    lines.append("")
    inp = report.get("input", {})
    if "vertices" in inp:
        lines += [
            "## Input",
            "",
            f"- path: `{inp.get('path')}`",
            f"- vertices / faces: {inp['vertices']} / {inp['faces']}",
            f"- volume: {inp['volume']:.6g}; bbox diagonal: {inp['bbox_diagonal']:.6g}",
            f"- repairs: {', '.join(inp.get('repairs') or []) or 'none'}",
            f"- mode: {inp.get('mode', 'closed')}",
            "",
        ]
        if "soup" in inp:
            soup, proxy = inp["soup"], inp.get("proxy", {})
            lines[-1:-1] = [
                f"- soup: {soup['vertices']} vertices, {soup['faces']} triangles; not closed: {soup['not_closed']}",
                f"- proxy (the vertices, faces and volume above): margin {proxy.get('margin', 0.0):.4g}, "
                f"grid spacing {proxy.get('edge_length', 0.0):.4g}, {proxy.get('attempts')} attempt(s)",
            ]
    if "cage" in report:
        c = report["cage"]
        lines += ["## Cage", "", f"- method: {c.get('method')}; vertices {c.get('vertices')}; faces {c.get('faces')}",
                  f"- file: `{c.get('path')}`", ""]
    if "verification" in report:
        v = report["verification"]
        lines += [
            "## Verification",
            "",
            "| fact | value |",
            "| --- | --- |",
        ]
        for key in ("watertight", "enclosing", "enclosing_input", "self_intersecting", "volume_ratio", "faces",
                    "cage_volume", "mesh_volume", "outside_volume", "max_outside_distance", "min_gap"):
            value = v.get(key)
            lines.append(f"| {key} | {value:.6g} |" if isinstance(value, float) else f"| {key} | {value} |")
        lines.append("")
    if "skeleton" in report:
        s = report["skeleton"]
        lines += ["## Skeleton", "", ", ".join(f"{k}: {v}" for k, v in s.items()), ""]
    if "timings" in report:
        lines += ["## Timings (s)", "", "| stage | seconds |", "| --- | --- |"]
        lines += [f"| {k} | {v:.3f} |" for k, v in report["timings"].items()]
        lines.append("")
    return "\n".join(lines)
