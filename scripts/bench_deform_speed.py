"""Speed of cage-based deformation: coordinates of 50,000 points against a 160-face cage, one deformation.

Times, on a random star-shaped cage of 82 vertices and 160 faces
(:func:`o3dcage.testing.cages.star_cage`) with 50,000 points inside it:

* mean value coordinates (``mvc_weights``; target <= 1 s),
* Green coordinates (``green_weights``; target <= 2 s),
* one deformation of a bound mesh (``Binding.deform``, MVC and Green; target <= 20 ms).

Each figure is the best and the median of ``--repeats`` runs, printed beside
the seconds of the pure-Python loop ``s += i * i`` over ``range(10**7)`` run
just before it (the machine may be shared: the loop says how fast it was at
that moment). The first call of each kernel (numba's compile or cache load)
is timed apart. ``--out`` writes the JSON.

    .venv/bin/python scripts/bench_deform_speed.py --out speed.json
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from o3dcage.deform import bind, green_weights, mvc_weights  # noqa: E402
from o3dcage.testing.cages import star_cage, star_cage_points  # noqa: E402

TARGETS = {"mvc_weights": 1.0, "green_weights": 2.0, "mvc_deform": 0.020, "green_deform": 0.020}


def loop_seconds() -> float:
    """Seconds of the pure-Python loop of 1e7 squares, now."""
    start = time.perf_counter()
    s = 0
    for i in range(10**7):
        s += i * i
    return time.perf_counter() - start


def timed(fn: Callable[[], Any], repeats: int) -> dict[str, Any]:
    """Best and median seconds of ``repeats`` calls of ``fn``, the loop timed just before them."""
    loop = loop_seconds()
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        seconds.append(time.perf_counter() - start)
    return {"best_s": min(seconds), "median_s": statistics.median(seconds), "runs": repeats, "loop_s": loop}


def run(points: int, repeats: int, deform_repeats: int) -> dict[str, Any]:
    rng = np.random.default_rng(0)
    v, f = star_cage(82, rng, spread=0.4)
    p = star_cage_points(v, f, points, rng)
    start = time.perf_counter()
    mvc_weights(v, f, p[:64])
    green_weights(v, f, p[:64])
    out: dict[str, Any] = {"cage_vertices": len(v), "cage_faces": len(f), "points": points,
                           "first_call_s": time.perf_counter() - start}
    out["mvc_weights"] = timed(lambda: mvc_weights(v, f, p), repeats)
    out["green_weights"] = timed(lambda: green_weights(v, f, p), repeats)
    moved = v + 0.05 * rng.normal(size=v.shape)
    for method in ("mvc", "green"):
        binding = bind(v, f, p, method)
        binding.deform(moved)
        out[f"{method}_deform"] = timed(lambda: binding.deform(moved), deform_repeats)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=50_000)
    ap.add_argument("--repeats", type=int, default=3, help="runs of each coordinate computation")
    ap.add_argument("--deform-repeats", type=int, default=30, help="runs of each deformation")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    result = run(args.points, args.repeats, args.deform_repeats)
    print(f"{result['points']} points, cage of {result['cage_vertices']} vertices / {result['cage_faces']} faces; "
          f"first calls (compile or cache load) {result['first_call_s']:.2f} s")
    for key, target in TARGETS.items():
        t = result[key]
        verdict = "met" if t["best_s"] <= target else "missed"
        print(f"{key}: best {t['best_s'] * 1e3:.1f} ms, median {t['median_s'] * 1e3:.1f} ms of {t['runs']} "
              f"(target {target * 1e3:g} ms: {verdict}); pure-Python 1e7 loop just before {t['loop_s']:.3f} s")
    if args.out:
        args.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
