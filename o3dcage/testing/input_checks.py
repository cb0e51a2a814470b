"""Run ``o3dcage`` on input cases in their own processes and judge each outcome: a verified cage
(exit 0) or exit 2 with one line on stderr and no traceback, as the case expects."""
from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from o3dcage.testing.hostile_inputs import InputCase

CLI = "import sys; from o3dcage.apps.cli import main; sys.argv[0] = 'o3dcage'; main()"


@dataclass(frozen=True, slots=True)
class Outcome:
    """case: the input; code: the exit code (None: timed out); line: the one stderr line or the
    run's summary line; passed: the outcome is what the case expects."""

    case: InputCase
    code: int | None
    line: str
    passed: bool


def run_case(case: InputCase, cage: str, out: Path, timeout: float) -> Outcome:
    """Run ``o3dcage input=<case> cage=<cage>`` into ``out`` and judge the outcome."""
    try:
        r = subprocess.run([sys.executable, "-c", CLI, f"input={case.path}", f"cage={cage}", f"output.dir={out}",
                            "output.html=false"], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return Outcome(case, None, f"no result after {timeout:g} s", False)
    errors = r.stderr.strip().splitlines()
    clean = "Traceback" not in r.stderr
    if r.returncode == 0:
        line = _cage_line(out / "report.json")
        passed = clean and case.expect in ("cage", "either")
    else:
        line = errors[-1] if errors else ""
        passed = clean and r.returncode == 2 and len(errors) == 1 and case.expect in ("refuse", "either")
    return Outcome(case, r.returncode, line.replace(str(case.path.parent) + "/", ""), passed)


def _cage_line(report_path: Path) -> str:
    """``verified cage: <f> faces, c/v <x>`` from a run's report.json."""
    facts = json.loads(report_path.read_text())["verification"]
    state = "verified cage" if facts["watertight"] and facts["enclosing"] and not facts["self_intersecting"] else "cage"
    return f"{state}: {facts['faces']} faces, c/v {facts['volume_ratio']:.3f}"


def table(outcomes: list[Outcome]) -> str:
    """The Markdown table of the outcomes."""
    rows = ["| group | case | expected | exit | outcome |", "| --- | --- | --- | --- | --- |"]
    for o in outcomes:
        text = o.line.replace("|", "\\|")
        verdict = "" if o.passed else " **(unexpected)**"
        rows.append(f"| {o.case.group} | {o.case.name} | {o.case.expect} | {o.code} | {text}{verdict} |")
    return "\n".join(rows)


def folder_cases(folder: Path) -> list[InputCase]:
    """Every file of ``folder`` as a case that may be built or refused (``either``)."""
    return [InputCase(path.name, f"files of {folder.name}/", path, "either")
            for path in sorted(folder.iterdir()) if path.is_file()]
