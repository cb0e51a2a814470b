#!/usr/bin/env bash
# Build a wheel from this checkout, install it (non-editable) into a fresh venv,
# and run `o3dcage --help` and a full run from an unrelated directory.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --upgrade pip
"$work/venv/bin/pip" install --quiet torch==2.13.0
"$work/venv/bin/pip" wheel --quiet --no-deps -w "$work/dist" "$repo"
"$work/venv/bin/pip" install --quiet "$work"/dist/o3dcage-*.whl
mkdir -p "$work/elsewhere" && cd "$work/elsewhere"
help=$("$work/venv/bin/o3dcage" --help); echo "$help" | head -n 5
"$work/venv/bin/o3dcage" output.dir=run "${@:-cage=hull}"
"$work/venv/bin/python" - <<'PY'
import json
r = json.load(open("run/report.json"))
print("status", r["status"], "faces", r["cage"]["faces"], "c/v", round(r["verification"]["volume_ratio"], 3))
assert r["status"] == "ok"
PY
echo "wheel check passed in $work"
