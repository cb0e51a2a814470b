"""Where the rings die: the ring fraction of the cage at every stage of the inflation.

    python scripts/ring_stages.py --meshes ../shared/meshes [--only a,b] [--cache DIR] [override ...]

Per mesh: the coarse cage, the coarse cage after its clean-up, the winning
method's cage as built, then the decimation ladder of that cage round by
round (the cage each decimation leaves, the cage each shrink leaves) and the
cage the inflation returns — each with its ringed sections, vertices and
faces.  The plan up to the coarse cage is cached in ``--cache`` (pickles).
One JSON line per mesh, then the mean ring fraction per stage kind.
"""
from __future__ import annotations

import argparse
import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from o3dcage.verify.rings import check_rings


class Recorder:
    """The stages a cage went through, as (label, ringed, count, vertices, faces) rows."""

    def __init__(self, sections) -> None:
        self.sections = sections
        self.rows: list[dict[str, Any]] = []

    def add(self, label: str, v: np.ndarray, f: np.ndarray) -> None:
        check = check_rings(v, self.sections)
        self.rows.append({"stage": label, "ringed": check.ringed_count, "fraction": round(check.fraction, 3),
                          "vertices": int(len(np.unique(f))), "faces": int(len(f))})


def recording_check(volume: float, recorder: Recorder):
    from o3dcage.inflate.refine import PresumedCheck

    inner = PresumedCheck(volume)

    class _Check:
        manifold = None

        def __call__(self, v, f):
            recorder.add("checked", v, f)
            return inner(v, f)

    return _Check()


def recording_shrink(recorder: Recorder):
    from o3dcage.inflate.shrink import shrink_cage

    def shrink(v, f, *args, **kwargs):
        recorder.add("decimated", v, f)
        out = shrink_cage(v, f, *args, **kwargs)
        recorder.add("shrunk", out.vertices, f)
        return out

    return shrink


def load_plan(path: Path, config, cache: Path | None):
    from o3dcage.mesh.shape import load_shape
    from o3dcage.pipeline import StageTimer, plan_mat

    stored = cache / f"{path.stem}.pkl" if cache else None
    if stored is not None and stored.exists():
        return pickle.loads(stored.read_bytes())
    shape = load_shape(path, config.input)
    plan = plan_mat(shape, config, StageTimer()).plan
    if stored is not None:
        stored.write_bytes(pickle.dumps((shape, plan)))
    return shape, plan


def stages_of(path: Path, config, cache: Path | None) -> dict[str, Any]:
    from o3dcage.inflate.driver import inflate_cage, prepare_inputs
    from o3dcage.inflate.methods import BUILDERS
    from o3dcage.inflate.refine import decimation_ladder
    from o3dcage.inflate.section_cuts import cut_at_sections

    shape, plan = load_plan(path, config, cache)
    rec = Recorder(plan.sections)
    rec.add("coarse", plan.coarse.cage.vertices, plan.coarse.cage.faces)
    inputs, _ = prepare_inputs(shape, plan.coarse, config.inflate, plan.sections)
    rec.add("coarse_clean", inputs.coarse.cage.vertices, inputs.coarse.cage.faces)
    result = inflate_cage(shape, plan.coarse, config.inflate, config.verify, sections=plan.sections)
    method = result.method
    built = BUILDERS[method](inputs, config.inflate).cage
    rec.add(f"built_{method.value}", built.vertices, built.faces)
    if len(inputs.guard):
        built = cut_at_sections(built, inputs.guard)
        rec.add("cut", built.vertices, built.faces)
    decimation_ladder(built, shape, inputs.probe, config.inflate, recording_check(shape.volume, rec),
                      recording_shrink(rec), inputs.guard)
    rec.add("final", result.cage.vertices, result.cage.faces)
    return {"name": path.stem, "method": method.value, "sections": len(plan.sections),
            "volume_ratio": result.verification.volume_ratio, "stages": rec.rows}


def final_of(path: Path, config, cache: Path | None) -> dict[str, Any]:
    """Only the cage the inflation returns: rings over the sections it keeps, c/v, faces, seconds."""
    import time

    from o3dcage.inflate.driver import inflate_cage

    shape, plan = load_plan(path, config, cache)
    t = time.perf_counter()
    result = inflate_cage(shape, plan.coarse, config.inflate, config.verify, sections=plan.sections)
    seconds = time.perf_counter() - t
    gone = {d.index for d in result.dropped}
    kept = [sec for k, sec in enumerate(plan.sections) if k not in gone]
    check = check_rings(result.cage.vertices, kept)
    ver = result.verification
    return {"name": path.stem, "method": result.method.value, "planned": len(plan.sections), "kept": len(kept),
            "ringed": check.ringed_count, "fraction": round(check.fraction, 3), "ok": ver.ok,
            "volume_ratio": round(ver.volume_ratio, 4), "faces": ver.faces, "inflate_seconds": round(seconds, 2),
            "stages": []}


def main() -> None:
    from o3dcage.config import compose, to_object

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", type=Path, required=True)
    parser.add_argument("--only", default="")
    parser.add_argument("--cache", type=Path)
    parser.add_argument("--final", action="store_true", help="only the returned cage (no stage by stage)")
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    config = to_object(compose(list(args.overrides)))
    if args.cache:
        args.cache.mkdir(parents=True, exist_ok=True)
    only = {s for s in args.only.split(",") if s}
    by_kind: dict[str, list[float]] = {}
    for path in sorted(args.meshes.iterdir()):
        if path.suffix.lower() not in (".obj", ".off", ".ply", ".stl") or (only and path.stem not in only):
            continue
        row = (final_of if args.final else stages_of)(path, config, args.cache)
        print(json.dumps(row), flush=True)
        for stage in row["stages"]:
            kind = "built" if stage["stage"].startswith("built") else stage["stage"]
            by_kind.setdefault(kind, []).append(stage["fraction"])
        if args.final:
            for key in ("fraction", "volume_ratio", "inflate_seconds", "kept"):
                by_kind.setdefault(key, []).append(row[key])
    print(json.dumps({k: round(float(np.mean(x)), 3) for k, x in by_kind.items()}))


if __name__ == "__main__":
    main()
