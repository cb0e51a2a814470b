"""The stamp of a benchmark run: which code, on which machine, how fast that machine was.

Timings are only comparable between runs on equally fast machines, so every
run records the commit, the versions of the packages that do the work, the CPU
and the *loop figure*: the seconds a pure-Python loop
(``sum(i * i for i in range(10**7))``) takes at the start and at the end of the
run.  A loaded machine shows as a larger figure at either end.
"""
from __future__ import annotations

import os
import platform
import subprocess
import time
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

#: iterations of the loop figure
LOOP_N = 10**7

#: packages whose versions the stamp records: name shown -> distribution names to try
PACKAGES: dict[str, tuple[str, ...]] = {
    "numpy": ("numpy",),
    "numba": ("numba",),
    "open3d": ("open3d", "open3d-cpu"),
    "manifold3d": ("manifold3d",),
    "torch": ("torch",),
    "scipy": ("scipy",),
}

#: paths that a benchmark run writes itself; changes there do not make the checkout "dirty"
GENERATED_PATHS = ("docs/benchmarks.md", "benchmarks")

UNKNOWN = "unknown"


@dataclass(frozen=True, eq=False, slots=True)
class RunStamp:
    """Commit, software and machine of one run (stored as ``results["stamp"]``)."""

    #: full commit hash, or "unknown" outside a git checkout
    commit: str
    #: abbreviated commit hash, or "unknown"
    short_commit: str
    #: the checkout had uncommitted changes to tracked files (outside the generated pages)
    dirty: bool
    #: start of the run, ISO 8601 UTC (``2024-05-01T12:00:00Z``)
    started_utc: str
    python: str
    #: version per package of :data:`PACKAGES` ("not installed" when absent)
    packages: dict[str, str]
    #: model name from /proc/cpuinfo (the platform's processor string elsewhere)
    cpu_model: str
    #: logical cores (``os.cpu_count()``)
    cpu_cores: int
    #: seconds of the loop figure at the start and at the end of the run
    loop_s_start: float
    loop_s_end: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def loop_seconds() -> float:
    """Seconds of ``sum(i * i for i in range(10**7))`` on this machine, now."""
    start = time.perf_counter()
    sum(i * i for i in range(LOOP_N))
    return time.perf_counter() - start


def checkout_root() -> Path | None:
    """The repository this package is imported from, when it runs from a checkout (editable install)."""
    root = Path(__file__).resolve().parents[2]
    if (root / ".git").exists() and (root / "pyproject.toml").is_file():
        return root
    return None


def _git(root: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def git_commit(root: Path | None) -> tuple[str, str, bool]:
    """(full hash, short hash, dirty) of the checkout at ``root``; ("unknown", "unknown", False) without one."""
    if root is None:
        return UNKNOWN, UNKNOWN, False
    full = _git(root, "rev-parse", "HEAD")
    short = _git(root, "rev-parse", "--short", "HEAD")
    if not full or not short:
        return UNKNOWN, UNKNOWN, False
    excluded = [f":(exclude){p}" for p in GENERATED_PATHS]
    status = _git(root, "status", "--porcelain", "--untracked-files=no", "--", ".", *excluded)
    return full, short, bool(status)


def package_versions() -> dict[str, str]:
    """Installed version of each package of :data:`PACKAGES`, without importing them."""
    versions = {}
    for name, distributions in PACKAGES.items():
        versions[name] = "not installed"
        for distribution in distributions:
            try:
                versions[name] = metadata.version(distribution)
                break
            except metadata.PackageNotFoundError:
                continue
    return versions


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The first ``model name`` of ``cpuinfo``; the platform's processor string when there is none."""
    try:
        for line in cpuinfo.read_text(errors="replace").splitlines():
            key, sep, value = line.partition(":")
            if sep and key.strip() == "model name":
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or UNKNOWN


def utc_now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def make_stamp(started_utc: str, loop_s_start: float, root: Path | None) -> RunStamp:
    """The stamp of a run that started at ``started_utc`` (its loop figure then: ``loop_s_start``).

    Measures the end-of-run loop figure now, so call it when the runs are done.
    """
    commit, short, dirty = git_commit(root)
    return RunStamp(
        commit=commit,
        short_commit=short,
        dirty=dirty,
        started_utc=started_utc,
        python=platform.python_version(),
        packages=package_versions(),
        cpu_model=cpu_model(),
        cpu_cores=int(os.cpu_count() or 0),
        loop_s_start=float(loop_s_start),
        loop_s_end=loop_seconds(),
    )
