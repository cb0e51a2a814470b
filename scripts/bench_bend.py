"""The bend test of cage-based deformation (issue 26): bend every ground-truth joint.

For each data_synth shape (``make_shape(family, seed)``) and each cage method
(mat = the default pipeline, hull and obb = the ``cage=hull`` / ``cage=obb``
overrides), the mesh vertices are bound to the cage with mean value
coordinates; then for every ground-truth joint the distal cage vertices are
picked by the one rule of :func:`o3dcage.deform.distal_cage_vertices` (distal
points = the joint's skeleton subtree, other points = the rest), rotated by ``--angle`` (45) degrees
about an axis through the joint perpendicular to the bone (the flexion axis
parent bone x bone when the joint is bent, else a fixed perpendicular), and
the deformed mesh is measured (rigidity, leak, angle error; see
:mod:`o3dcage.deform.bend`).

Distal / proximal mesh vertices come from the labels: skeleton edges run
parent -> child (the rig's nodes first, subdivisions after), a mesh part is
distal to joint k when most of its area (faces by their centroids) lies
nearest to a skeleton segment whose child end is below k, and a vertex is
distal (proximal) when all its faces are (seam vertices are in neither set).

Prints a markdown table and one JSON object of the means per family and per
method and the mat / hull ratios; ``--out`` also writes the JSON with every
row. ``--speed`` instead times MVC and Green weights of 50k points against a
160-face cage and one deformation, each beside the seconds of the pure-Python
loop ``sum(i*i for i in range(10**7))`` run just before (the machine is shared).

    .venv/bin/python scripts/bench_bend.py --seeds 10 --jobs 2 --out bend.json
    .venv/bin/python scripts/bench_bend.py --families hand,octopus --seeds 2
    .venv/bin/python scripts/bench_bend.py --speed
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Sequence

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from o3dcage.deform import bend_axis, bind, distal_cage_vertices, measure_bend  # noqa: E402
from o3dcage.deform.bend import Bend  # noqa: E402

FAMILIES = ("humanoid", "hand", "quadruped", "octopus", "chair", "table", "airplane")
METHODS = {"mat": [], "hull": ["cage=hull"], "obb": ["cage=obb"]}
MEASURES = ("rigidity", "leak", "angle_error_deg")
#: the acceptance targets of the mat cage (means), and "at most half the hull cage's value"
TARGETS = {"rigidity": 0.03, "leak": 0.01, "angle_error_deg": 5.0}


@dataclass(frozen=True)
class JointParts:
    """A ground-truth joint's sides. distal, proximal: (n,) bool mesh vertices;
    distal_nodes: (q, 3) float64 skeleton nodes below the joint, other_nodes the rest
    but the joint's; bone: (3,) unit
    distal direction; parent: (3,) unit direction of the bone into the joint, or None."""

    distal: np.ndarray
    proximal: np.ndarray
    distal_nodes: np.ndarray
    other_nodes: np.ndarray
    bone: np.ndarray
    parent: np.ndarray | None


def subtree(edges: np.ndarray, node: int) -> np.ndarray:
    """(q,) int64 nodes strictly below ``node`` in the directed (parent, child) edges (e, 2)."""
    children: dict[int, list[int]] = {}
    for a, b in edges.tolist():
        children.setdefault(a, []).append(b)
    out, stack = [], list(children.get(node, []))
    while stack:
        k = stack.pop()
        out.append(k)
        stack.extend(children.get(k, []))
    return np.array(sorted(out), dtype=np.int64)


def nearest_segment(points: np.ndarray, nodes: np.ndarray, edges: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """(n,) int64 index of the skeleton segment (edge) nearest to each point (n, 3)."""
    a, b = nodes[edges[:, 0]], nodes[edges[:, 1]]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    out = np.empty(len(points), dtype=np.int64)
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk, None, :] - a[None]  # (k, e, 3)
        t = np.clip((p * ab[None]).sum(axis=2) / length2, 0.0, 1.0)
        d2 = ((p - t[..., None] * ab[None]) ** 2).sum(axis=2)
        out[s:s + chunk] = np.argmin(d2, axis=1)
    return out


def face_segments(shape: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(segment (m,) int64 nearest to each face's centroid, area (m,) float64)`` of a SynthShape."""
    tri = shape.vertices[shape.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return nearest_segment(tri.mean(axis=1), shape.skeleton_nodes, shape.skeleton_edges.astype(np.int64)), area


def joint_parts(shape: Any, k: int, segments: tuple[np.ndarray, np.ndarray]) -> JointParts:
    """The sides of ground-truth joint ``k`` of a SynthShape (see the module doc)."""
    edges, nodes = shape.skeleton_edges.astype(np.int64), shape.skeleton_nodes
    node = int(shape.joint_nodes[k])
    below = np.zeros(len(nodes), dtype=bool)
    below[subtree(edges, node)] = True
    segment, area = segments
    n_parts = len(shape.part_names)
    share = np.bincount(shape.face_part, weights=area * below[edges[segment, 1]], minlength=n_parts) / np.maximum(
        np.bincount(shape.face_part, weights=area, minlength=n_parts), 1e-300)
    face_distal = share[shape.face_part] > 0.5
    count = np.bincount(shape.faces.ravel(), minlength=len(shape.vertices))
    hits = np.bincount(shape.faces.ravel(), weights=np.repeat(face_distal, 3).astype(float),
                       minlength=len(shape.vertices))
    kids = edges[edges[:, 0] == node, 1]
    steps = nodes[kids] - nodes[node]
    bone = (steps / np.linalg.norm(steps, axis=1)[:, None]).sum(axis=0)
    up = edges[edges[:, 1] == node, 0]
    parent = None
    if len(up):
        d = nodes[node] - nodes[up[0]]
        parent = d / np.linalg.norm(d)
    return JointParts(distal=(hits == count) & (count > 0), proximal=(hits == 0) & (count > 0),
                      distal_nodes=nodes[below], other_nodes=nodes[~below & (np.arange(len(nodes)) != node)],
                      bone=bone / np.linalg.norm(bone), parent=parent)


def joint_bend(cage_v: np.ndarray, cage_f: np.ndarray, center: np.ndarray, parts: JointParts,
               angle_deg: float) -> Bend:
    """The bend of one joint: the one distal-vertex rule, the flexion axis (or a fixed perpendicular)."""
    hint = None
    if parts.parent is not None and np.linalg.norm(np.cross(parts.parent, parts.bone)) > 0.1:
        hint = np.cross(parts.parent, parts.bone)
    axis = bend_axis(parts.bone, hint)
    mask = distal_cage_vertices(cage_v, cage_f, center, parts.bone, parts.distal_nodes, parts.other_nodes)
    return Bend(joint_center=center, axis=axis, distal=mask, angle_deg=angle_deg)


def bend_rows(shape: Any, cage_v: np.ndarray, cage_f: np.ndarray, angle_deg: float) -> list[dict[str, Any]]:
    """One row per ground-truth joint: the bend's measures with MVC on this cage."""
    binding = bind(cage_v, cage_f, shape.vertices, "mvc")
    segments = face_segments(shape)
    rows = []
    for k in range(len(shape.joints)):
        parts = joint_parts(shape, k, segments)
        row: dict[str, Any] = {"joint": shape.joint_names[k], "type": shape.joint_types[k]}
        if not parts.distal.any():
            rows.append({**row, "error": "no distal vertex"})
            continue
        b = joint_bend(cage_v, cage_f, shape.joints[k], parts, angle_deg)
        deformed = binding.deform(b.apply(cage_v))
        m = measure_bend(shape.vertices, deformed, parts.distal, parts.proximal, shape.joints[k],
                         float(shape.joint_radii[k]), angle_deg)
        rows.append({**row, **asdict(m), "moved_cage_vertices": int(b.distal.sum())})
    return rows


def run_shape(family: str, seed: int, methods: Sequence[str], angle_deg: float) -> list[dict[str, Any]]:
    """Every method's rows for one shape (a method that fails gives one row with ``error``)."""
    import o3dcage
    from data_synth.families import make_shape

    shape = make_shape(family, seed)
    out = []
    for method in methods:
        base = {"family": family, "seed": seed, "method": method}
        try:
            start = time.perf_counter()
            result = o3dcage.generate_cage((shape.vertices, shape.faces), overrides=METHODS[method])
            seconds = time.perf_counter() - start
            info = {"cage_faces": len(result.cage.faces), "cage_ok": bool(result.verification.ok),
                    "cage_seconds": round(seconds, 3)}
            for row in bend_rows(shape, result.cage.vertices, result.cage.faces, angle_deg):
                out.append({**base, **info, **row})
        except Exception as exc:  # noqa: BLE001 - a benchmark records failures and goes on
            out.append({**base, "error": f"{type(exc).__name__}: {exc}", "trace": traceback.format_exc(limit=3)})
    return out


def _quiet_worker() -> None:
    """Process-pool initialiser: one numba thread per worker (the pool is the parallelism)."""
    import numba

    numba.set_num_threads(1)


def run_all(families: Sequence[str], seeds: Sequence[int], methods: Sequence[str], angle_deg: float,
            jobs: int) -> list[dict[str, Any]]:
    """All rows, shapes run in a process pool of ``jobs`` workers (1: in this process)."""
    tasks = [(f, s) for f in families for s in seeds]
    rows: list[dict[str, Any]] = []
    if jobs <= 1:
        for f, s in tasks:
            rows.extend(run_shape(f, s, methods, angle_deg))
            print(f"# {f} {s} done", file=sys.stderr, flush=True)
        return rows
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"), initializer=_quiet_worker) as pool:
        futures = {pool.submit(run_shape, f, s, methods, angle_deg): (f, s) for f, s in tasks}
        for fut, (f, s) in futures.items():
            rows.extend(fut.result())
            print(f"# {f} {s} done", file=sys.stderr, flush=True)
    return rows


def _mean(values: list[float]) -> float | None:
    finite = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.mean(finite)) if finite else None


def summarise(rows: list[dict[str, Any]], families: Sequence[str], methods: Sequence[str]) -> dict[str, Any]:
    """Means per family and method (and over all families), joint and failure counts, mat / hull ratios."""
    groups: dict[str, dict[str, Any]] = {}
    for family in [*families, "all"]:
        groups[family] = {}
        for method in methods:
            sel = [r for r in rows if r["method"] == method and (family == "all" or r["family"] == family)]
            ok = [r for r in sel if "error" not in r]
            entry = {m: _mean([r[m] for r in ok]) for m in MEASURES}
            entry["joints"] = len(ok)
            entry["shapes"] = len({r["seed"] for r in sel}) if family != "all" else len(
                {(r["family"], r["seed"]) for r in sel})
            entry["failed"] = len(sel) - len(ok)
            groups[family][method] = entry
        if "mat" in methods and "hull" in methods:
            mat, hull = groups[family]["mat"], groups[family]["hull"]
            groups[family]["mat/hull"] = {
                m: (mat[m] / hull[m] if mat[m] is not None and hull[m] else None) for m in MEASURES}
    return groups


def verdict(summary: dict[str, Any]) -> dict[str, Any]:
    """The acceptance checks on the means over all families: mat within TARGETS and <= half hull's."""
    out: dict[str, Any] = {}
    mat, ratio = summary["all"].get("mat"), summary["all"].get("mat/hull")
    if mat is None:
        return out
    for m, target in TARGETS.items():
        out[m] = {"mat": mat[m], "target": target, "met": mat[m] is not None and mat[m] <= target,
                  "ratio_mat_hull": None if ratio is None else ratio[m],
                  "half_of_hull": None if ratio is None or ratio[m] is None else ratio[m] <= 0.5}
    return out


def _fmt(value: float | None, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def markdown(summary: dict[str, Any], methods: Sequence[str]) -> str:
    """One table: a row per family, per method the three means, then the mat / hull ratios."""
    cols = [f"{meth} {m}" for meth in methods for m in ("rigidity", "leak", "angle°")]
    ratio = "mat/hull" in summary["all"]
    if ratio:
        cols += ["mat/hull rigidity", "mat/hull leak", "mat/hull angle"]
    lines = ["| family | shapes | joints | " + " | ".join(cols) + " |", "|" + "---|" * (len(cols) + 3)]
    for family, groups in summary.items():
        first = groups[methods[0]]
        cells = [_fmt(groups[meth][m]) for meth in methods for m in MEASURES]
        if ratio:
            cells += [_fmt(groups["mat/hull"][m], 3) for m in MEASURES]
        lines.append(f"| {family} | {first['shapes']} | {first['joints']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _loop_seconds() -> float:
    start = time.perf_counter()
    sum(i * i for i in range(10**7))
    return time.perf_counter() - start


def star_cage(n_vertices: int, rng: np.random.Generator, spread: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """A random star-shaped cage: the hull of n random directions, radii 1 + U(0, spread);
    (n, 3) float64 vertices, (2n - 4, 3) int64 outward faces."""
    from scipy.spatial import ConvexHull

    d = rng.normal(size=(n_vertices, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    faces = ConvexHull(d).simplices.astype(np.int64)
    normal = np.cross(d[faces[:, 1]] - d[faces[:, 0]], d[faces[:, 2]] - d[faces[:, 0]])
    flip = np.einsum("ij,ij->i", normal, d[faces].mean(axis=1)) < 0
    faces[flip] = faces[flip][:, ::-1]
    return d * (1.0 + spread * rng.uniform(size=n_vertices))[:, None], faces


def _timed(label: str, fn: Any) -> tuple[dict[str, float], Any]:
    """({seconds, loop_seconds}, fn()): the loop is timed just before fn."""
    loop = _loop_seconds()
    start = time.perf_counter()
    value = fn()
    seconds = time.perf_counter() - start
    print(f"{label}: {seconds:.4f} s (pure-Python loop just before: {loop:.3f} s)", flush=True)
    return {"seconds": seconds, "loop_seconds": loop}, value


def speed(points: int = 50_000, repeats: int = 2) -> dict[str, Any]:
    """Seconds of MVC weights, Green weights and one deformation each, 50k points x 160 faces."""
    from o3dcage.deform import Binding, cage_hash, green_weights, mvc_weights

    rng = np.random.default_rng(0)
    v, f = star_cage(82, rng)
    d = rng.normal(size=(points, 3))
    p = d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(0.0, 0.9, size=(points, 1))  # inside: radii >= 1
    start = time.perf_counter()
    mvc_weights(v, f, p[:8])
    green_weights(v, f, p[:8])
    out: dict[str, Any] = {"faces": len(f), "vertices": len(v), "points": points,
                           "compile_or_cache_load_seconds": time.perf_counter() - start}
    for r in range(repeats):
        out[f"mvc_weights_{r}"], w = _timed("MVC weights", lambda: mvc_weights(v, f, p))
        out[f"green_weights_{r}"], (phi, psi) = _timed("Green weights", lambda: green_weights(v, f, p))
    digest, moved = cage_hash(v, f), v + 0.05 * rng.normal(size=v.shape)
    mvc_binding = Binding("mvc", w, v, f, digest)
    green_binding = Binding("green", phi, v, f, digest, psi)
    for r in range(repeats):
        out[f"mvc_deform_{r}"], _ = _timed("MVC deformation", lambda: mvc_binding.deform(moved))
        out[f"green_deform_{r}"], _ = _timed("Green deformation", lambda: green_binding.deform(moved))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10, help="shapes per family (default 10)")
    ap.add_argument("--seed-start", type=int, default=0)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--angle", type=float, default=45.0, help="bend angle, degrees")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", type=Path, default=None, help="write the JSON (with every row) here")
    ap.add_argument("--speed", action="store_true", help="time weights and deformation instead")
    args = ap.parse_args(argv)
    if args.speed:
        result = speed()
        print(json.dumps(result, indent=1))
        if args.out:
            args.out.write_text(json.dumps(result, indent=1) + "\n")
        return 0
    families = [f for f in args.families.split(",") if f]
    methods = [m for m in args.methods.split(",") if m]
    unknown = [m for m in methods if m not in METHODS] + [f for f in families if f not in FAMILIES]
    if unknown:
        ap.error(f"unknown method or family: {', '.join(unknown)}")
    start = time.perf_counter()
    rows = run_all(families, range(args.seed_start, args.seed_start + args.seeds), methods, args.angle, args.jobs)
    summary = summarise(rows, families, methods)
    report = {"angle_deg": args.angle, "seeds": args.seeds, "seed_start": args.seed_start, "families": families,
              "methods": methods, "seconds": round(time.perf_counter() - start, 1), "summary": summary,
              "verdict": verdict(summary)}
    print(markdown(summary, methods))
    print(json.dumps(report, indent=1))
    if args.out:
        args.out.write_text(json.dumps({**report, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
