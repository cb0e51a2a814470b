"""What taking a mesh as a soup costs: the same character run closed and run open.

    python scripts/bench_soup_cost.py ../shared/meshes/oded_human_man.obj --repeats 3

The open copy is the mesh with the faces within a ball around its highest vertex removed (a hole
in the head), which ``input.mode=auto`` takes as a soup.  Both are run ``--repeats`` times,
alternately; the report gives the median seconds of the whole run and of the soup's extra steps
(proxy, shrink toward the soup, verification on the input), with the time of a pure-Python loop
of 1e7 squares measured before and after.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np


def loop_seconds() -> float:
    start = time.perf_counter()
    total = 0
    for i in range(10**7):
        total += i * i
    return time.perf_counter() - start


def holed(vertices: np.ndarray, faces: np.ndarray, fraction: float) -> np.ndarray:
    """The faces left when those with a centroid within ``fraction`` of the diagonal of the highest
    vertex (largest y) are removed."""
    top = vertices[int(np.argmax(vertices[:, 1]))]
    radius = fraction * float(np.linalg.norm(np.ptp(vertices, axis=0)))
    keep = np.linalg.norm(vertices[faces].mean(axis=1) - top, axis=1) > radius
    return faces[keep]


def run(source, overrides: list[str]) -> dict:
    import o3dcage

    start = time.perf_counter()
    result = o3dcage.generate_cage(source, overrides=overrides)
    t = result.timings
    return {"total": time.perf_counter() - start, "load": t.get("load", 0.0), "soup_shrink": t.get("soup_shrink", 0.0),
            "verify": t.get("verify", 0.0), "proxy": result.input_facts.get("proxy", {}).get("seconds", 0.0),
            "mode": result.input_facts["mode"], "ok": result.verification.ok, "faces": result.verification.faces}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mesh", type=Path)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--hole", type=float, default=0.03, help="radius of the hole, fraction of the diagonal")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    from o3dcage.mesh.io import read_mesh

    vertices, faces = read_mesh(args.mesh)
    open_faces = holed(vertices, faces, args.hole)
    loop_before = loop_seconds()
    runs: dict[str, list[dict]] = {"closed": [], "soup": []}
    run((vertices, faces), [])  # warm caches (numba, model weights) outside the timing
    for _ in range(args.repeats):
        runs["closed"].append(run((vertices, faces), ["input.mode=closed"]))
        runs["soup"].append(run((vertices, open_faces), []))
    loop_after = loop_seconds()
    median = {k: {key: statistics.median(r[key] for r in rows) for key in ("total", "load", "proxy", "soup_shrink",
                                                                          "verify")} for k, rows in runs.items()}
    report = {
        "mesh": str(args.mesh), "faces": int(len(faces)), "open_faces": int(len(open_faces)),
        "loop_1e7_seconds": {"before": loop_before, "after": loop_after},
        "median": median, "added_total": median["soup"]["total"] - median["closed"]["total"],
        "added_steps": median["soup"]["proxy"] + median["soup"]["soup_shrink"]
        + median["soup"]["verify"] - median["closed"]["verify"],
        "runs": runs,
    }
    text = json.dumps(report, indent=1)
    if args.out:
        args.out.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
