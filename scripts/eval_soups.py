"""Cages of triangle soups, verified against the input: one row per mesh file or synthetic soup.

    python scripts/eval_soups.py ../shared/rigged ../shared/meshes/bad/tm_soup.stl --out soups.json
    python scripts/eval_soups.py --synth 50 --out synth_soups.json

A row gives how the input was taken (``closed`` | ``soup``), whether the cage verified
(watertight, enclosing the input itself, no self-intersection), whether it holds the raw
triangles as read (every vertex inside, none crossing it), its faces, and its
tightness as cage volume over the volume of the input's convex hull (volume has no
meaning for an open mesh).  An input o3dcage refuses gets its one-line error instead.
Times are given beside the time of a pure-Python loop of 1e7 squares run first.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl", ".glb", ".gltf", ".fbx")


def loop_seconds() -> float:
    """Seconds of the reference loop ``s += i * i`` for i < 1e7."""
    start = time.perf_counter()
    total = 0
    for i in range(10**7):
        total += i * i
    return time.perf_counter() - start


def hull_volume(vertices: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    return float(ConvexHull(np.asarray(vertices, dtype=np.float64)).volume)


def cage_row(name: str, vertices: np.ndarray, faces: np.ndarray, source, overrides: list[str]) -> dict:
    """Run the default pipeline on ``source`` (a path or the arrays) and measure the cage."""
    import o3dcage
    from o3dcage.errors import O3dcageError

    start = time.perf_counter()
    try:
        result = o3dcage.generate_cage(source, overrides=overrides)
    except O3dcageError as error:
        return {"name": name, "error": error.message, "status": error.status}
    from o3dcage.geometry.enclosure import enclosure

    v = result.verification
    hull = hull_volume(vertices)
    # the raw input triangles, as read (closed inputs too: the pipeline checked their repaired mesh)
    raw = enclosure(result.cage.vertices, result.cage.faces, vertices, faces)
    proxy = result.input_facts.get("proxy", {})
    return {
        "name": name, "mode": result.input_facts.get("mode"), "ok": v.ok, "watertight": v.watertight,
        "enclosing": v.enclosing, "enclosing_input": v.encloses_input, "self_intersecting": v.self_intersecting,
        "faces": v.faces, "input_faces": int(len(faces)), "cage_over_hull": float(v.cage_volume / hull),
        "proxy_seconds": proxy.get("seconds"), "proxy_faces": proxy.get("faces"),
        "proxy_attempts": proxy.get("attempts"),
        "soup_shrink": result.stats.get("inflation", {}).get("soup_shrink"),
        "raw_input_enclosed": raw.encloses, "raw_input": raw.to_dict(),
        "load_seconds": result.timings.get("load"), "seconds": time.perf_counter() - start,
        "timings": {k: round(float(t), 3) for k, t in result.timings.items()},
    }


def file_rows(paths: list[Path], overrides: list[str]) -> list[dict]:
    from o3dcage.errors import O3dcageError
    from o3dcage.mesh.io import read_mesh

    files = [q for p in paths for q in (sorted(p.iterdir()) if p.is_dir() else [p])
             if q.suffix.lower() in MESH_SUFFIXES]
    rows = []
    for path in files:
        try:
            vertices, faces = read_mesh(path)
        except O3dcageError as error:
            rows.append({"name": path.stem, "error": error.message, "status": error.status})
        else:
            rows.append(cage_row(path.stem, vertices, faces, str(path), overrides))
        print(json.dumps(rows[-1]), file=sys.stderr)
    return rows


def synth_rows(count: int, start: int, overrides: list[str]) -> list[dict]:
    from data_synth.soups import make_soup_case

    rows = []
    for seed in range(start, start + count):
        case = make_soup_case(seed)
        row = cage_row(case.name, case.vertices, case.faces, (case.vertices, case.faces), overrides)
        row["defects"] = list(case.defects)
        rows.append(row)
        print(json.dumps(row), file=sys.stderr)
    return rows


def summary(rows: list[dict]) -> dict:
    run = [r for r in rows if "error" not in r]
    ratios = [r["cage_over_hull"] for r in run]
    return {
        "rows": len(rows), "refused": len(rows) - len(run), "verified": sum(bool(r["ok"]) for r in run),
        "soup": sum(r["mode"] == "soup" for r in run), "max_faces": max((r["faces"] for r in run), default=0),
        "mean_cage_over_hull": float(np.mean(ratios)) if ratios else None,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("paths", type=Path, nargs="*", help="mesh files or folders of them")
    ap.add_argument("--synth", type=int, default=0, help="synthetic soups (data_synth.soups) to run")
    ap.add_argument("--seed-start", type=int, default=0)
    ap.add_argument("--override", action="append", default=[], help="a Hydra override, e.g. input.mode=soup")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    loop = loop_seconds()
    rows = file_rows(args.paths, args.override) + synth_rows(args.synth, args.seed_start, args.override)
    report = {"loop_1e7_seconds": loop, "summary": summary(rows), "rows": rows}
    text = json.dumps(report, indent=1)
    if args.out:
        args.out.write_text(text + "\n")
    print(json.dumps(report["summary"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
