"""Run ``o3dcage`` on every odd and hostile input of :mod:`o3dcage.testing.hostile_inputs` and
print the table of cases and outcomes (the README's robustness table).

    python scripts/check_inputs.py [--cage mat|hull|obb] [--jobs 2] [--timeout 600] [--folder DIR ...]

Each case runs the console script in its own process. A case passes when it gives a verified
cage (exit 0) or exit 2 with one line on stderr and no traceback, as its expectation says; the
files of each ``--folder`` may do either. The script exits 1 when any case does not pass.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from o3dcage.testing.hostile_inputs import write_cases
from o3dcage.testing.input_checks import folder_cases, run_case, table


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cage", default="mat", choices=("mat", "hull", "obb"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=600.0)
    ap.add_argument("--folder", type=Path, action="append", default=[], help="also every file of this folder")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as work:
        root = Path(work)
        cases = write_cases(root / "inputs") + [c for folder in args.folder for c in folder_cases(folder)]
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            outcomes = list(pool.map(lambda ic: run_case(ic[1], args.cage, root / f"out_{ic[0]}", args.timeout),
                                     enumerate(cases)))
    print(table(outcomes))
    failed = [o for o in outcomes if not o.passed]
    print(f"\n{len(outcomes) - len(failed)} of {len(outcomes)} cases as expected", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
