"""Run the `o3dcage` CLI over a folder of meshes (and its bad/ subfolder) and tabulate.

For every top-level mesh: `cage=hull` and `cage=obb` (exit code, f, c/v, time,
verification). For every file in bad/: exit code, the one stderr line or the
repairs listed in report.json, and whether any output besides report.json/md
was left behind. Prints JSON and a markdown table.

    python scripts/check_inputs.py [--meshes ../shared/meshes] [--methods hull obb]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SUFFIXES = {".obj", ".off", ".ply", ".stl", ".glb", ".gltf"}


def run_cli(mesh: Path, out: Path, extra: list[str]) -> dict:
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "o3dcage.apps.cli", f"input={mesh}", f"output.dir={out}", *extra],
        capture_output=True, text=True,
    )
    seconds = time.perf_counter() - start
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").exists() else {}
    return {
        "exit": proc.returncode,
        "seconds": round(seconds, 2),
        "stderr": proc.stderr.strip().splitlines(),
        "traceback": "Traceback" in proc.stderr,
        "files": sorted(p.name for p in out.iterdir()) if out.exists() else [],
        "report": report,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    default = Path(__file__).resolve().parents[2] / "shared" / "meshes"
    parser.add_argument("--meshes", type=Path, default=default)
    parser.add_argument("--methods", nargs="+", default=["hull", "obb"])
    args = parser.parse_args()
    meshes = sorted(p for p in args.meshes.iterdir() if p.suffix.lower() in SUFFIXES)
    bad = sorted((args.meshes / "bad").iterdir()) if (args.meshes / "bad").is_dir() else []
    rows, bad_rows = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for mesh in meshes:
            for method in args.methods:
                r = run_cli(mesh, Path(tmp) / f"{mesh.stem}_{method}", [f"cage={method}"])
                ver = r["report"].get("verification", {})
                rows.append({
                    "mesh": mesh.name, "method": method, "exit": r["exit"], "status": r["report"].get("status"),
                    "f": ver.get("faces"), "c/v": ver.get("volume_ratio"),
                    "watertight": ver.get("watertight"), "enclosing": ver.get("enclosing"),
                    "self_intersecting": ver.get("self_intersecting"),
                    "pipeline_s": r["report"].get("timings", {}).get("total"), "cli_s": r["seconds"],
                })
        for mesh in bad:
            out = Path(tmp) / f"bad_{mesh.name}"
            r = run_cli(mesh, out, ["cage=hull"])
            rep = r["report"]
            bad_rows.append({
                "file": mesh.name, "exit": r["exit"], "status": rep.get("status"),
                "message": r["stderr"][0] if r["exit"] == 2 and r["stderr"] else None,
                "stderr_lines": len(r["stderr"]) if r["exit"] == 2 else None,
                "traceback": r["traceback"],
                "repairs": rep.get("input", {}).get("repairs"),
                "verified": rep.get("verification", {}).get("ok"),
                "files": r["files"],
            })
    print(json.dumps({"meshes": rows, "bad": bad_rows}, indent=1))
    print("\n| mesh | method | exit | f | c/v | watertight | enclosing | self-int. | pipeline s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        cv = f"{r['c/v']:.2f}" if r["c/v"] is not None else "-"
        t = f"{r['pipeline_s']:.2f}" if r["pipeline_s"] is not None else "-"
        print(f"| {r['mesh']} | {r['method']} | {r['exit']} | {r['f']} | {cv} | {r['watertight']} | "
              f"{r['enclosing']} | {r['self_intersecting']} | {t} |")
    for method in args.methods:
        sel = [r for r in rows if r["method"] == method and r["c/v"] is not None]
        if sel:
            ok = sum(1 for r in sel if r["status"] == "ok")
            print(f"\n{method}: {ok}/{len(sel)} verified; mean f {sum(r['f'] for r in sel) / len(sel):.1f}; "
                  f"mean c/v {sum(r['c/v'] for r in sel) / len(sel):.3f}")
    print("\n| bad file | exit | outcome | files left |")
    print("| --- | --- | --- | --- |")
    for r in bad_rows:
        outcome = r["message"] if r["exit"] == 2 else f"repaired: {'; '.join(r['repairs'] or [])}; verified={r['verified']}"
        print(f"| {r['file']} | {r['exit']} | {outcome} | {', '.join(r['files'])} |")


if __name__ == "__main__":
    main()
